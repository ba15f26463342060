gonio_add_library(common
  SOURCES src/error.cc src/image.cc src/logfmt.cc src/png.cc src/sha256.cc src/text.cc
          src/toml_reader.cc
  PUBLIC_DEPS fmt::fmt tl::expected tomlplusplus::tomlplusplus Threads::Threads
  PRIVATE_DEPS PNG::PNG PkgConfig::NETTLE)
