# gonio::plot: pictures of a fit (plane-of-incidence slices against the samples, rendered
# spheres), drawn with OpenCV's imgproc and written as PNG by common/png.h (which says why
# not with imgcodecs).
gonio_add_library(plot
  SOURCES src/axes.cc src/slices.cc src/sphere.cc src/fit_plots.cc
  PUBLIC_DEPS gonio::fit OpenCV::core
  PRIVATE_DEPS OpenCV::imgproc)
