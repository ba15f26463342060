// PNG encoding through libpng (Debian's libpng-dev), for the store's raw frames (16-bit grey),
// the fit plots (8-bit RGB) and the engine's frame previews. Not through OpenCV's imgcodecs:
// in Debian it loads GDAL, GDCM, Poppler, HDF5 and some 120 more shared libraries into every
// program that links it (a tenth of a second of each gonio-fit start on the project's machine).
//
// The file (W3C, Portable Network Graphics, 2nd ed., 2003): IHDR (bit depth 8 or 16, colour
// type 0 grey, 2 RGB or 6 RGBA, no interlace), an optional tEXt chunk (png_set_text), the
// IDAT chunks of the zlib stream of the rows, each with filter type 0 (none: the frames are
// sensor noise, which the filters do not compress better), and IEND. libpng's warnings (a
// keyword it refuses) fail the encoding like its errors: nothing is left out silently.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "gonio/common/error.h"

namespace gonio {

struct PngImage {
  int width = 0, height = 0;
  int channels = 1;   // 1 grey, 3 RGB, 4 RGBA, in PNG's channel order
  int bit_depth = 8;  // 8 (bytes) or 16 (std::uint16_t in host order)
  // Row y: width × channels samples.
  std::function<const void*(int y)> row;
};

struct PngOptions {
  int zlib_level = 6;        // 0 … 9
  std::string text_keyword;  // a tEXt chunk when not empty (1 to 79 Latin-1 characters)
  std::string text;
};

// The PNG file's bytes; the error says what of the image or the options is out of range.
Result<std::vector<std::uint8_t>> encode_png(const PngImage& image, const PngOptions& options = {});

}  // namespace gonio
