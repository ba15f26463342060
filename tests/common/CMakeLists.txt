gonio_add_test(common_toml_reader_test SOURCES toml_reader_test.cc LABEL unit DEPS gonio::common)
gonio_add_test(common_sha256_test SOURCES sha256_test.cc LABEL unit DEPS gonio::common)
gonio_add_test(common_logfmt_test SOURCES logfmt_test.cc LABEL unit DEPS gonio::common)
# PNG encoding (libpng), read back by the test's own reader of the specification (zlib) and
# by OpenCV's imgcodecs.
gonio_add_test(common_png_test SOURCES png_test.cc LABEL unit
               DEPS gonio::common OpenCV::imgcodecs ZLIB::ZLIB)
# The region rules of a camera (RoiLimits) against a brute force over every allowed region.
gonio_add_test(common_image_test SOURCES image_test.cc LABEL unit DEPS gonio::common)
