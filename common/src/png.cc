#include "gonio/common/png.h"

#include <png.h>

#include <bit>
#include <new>
#include <string>

namespace gonio {
namespace {

// libpng's reports (png_create_write_struct's error and warning functions): an error ends the
// write through png_longjmp to encode_with_libpng's setjmp; a warning (a keyword libpng
// refuses, say) is kept and fails the write too, as nothing may be left out silently.
struct Report {
  std::string message;
  bool failed = false;
};

void on_error(png_structp png, png_const_charp message) {
  auto* r = static_cast<Report*>(png_get_error_ptr(png));
  r->message = message;
  r->failed = true;
  png_longjmp(png, 1);
}

void on_warning(png_structp png, png_const_charp message) {
  auto* r = static_cast<Report*>(png_get_error_ptr(png));
  if (!r->failed) r->message = message;
  r->failed = true;
}

void on_write(png_structp png, png_bytep data, png_size_t size) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  // No exception may cross libpng's C frames, and png_error's longjmp may not leave a handler.
  bool stored = true;
  try {
    out->insert(out->end(), data, data + size);
  } catch (const std::bad_alloc&) {
    stored = false;
  }
  if (!stored) png_error(png, "out of memory");
}

void on_flush(png_structp /*png*/) {}

// The file into *out through libpng; false with *report's message when libpng failed. Its
// errors come back by longjmp to the setjmp below, so nothing with a destructor lives in this
// function across the calls that may jump (the vector and the report are the caller's).
bool encode_with_libpng(const PngImage& im, const PngOptions& o, std::vector<std::uint8_t>* out,
                        Report* report) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, report, on_error, on_warning);
  if (png == nullptr) {
    report->message = "libpng could not start a write";
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    report->message = "libpng could not start a write";
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, out, on_write, on_flush);
  png_set_compression_level(png, o.zlib_level);
  // Filter 0 (none) on every row: the frames are sensor noise, which the filters do not
  // compress better, and the sweep waits for their writing.
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_NONE);
  const int colour = im.channels == 1   ? PNG_COLOR_TYPE_GRAY
                     : im.channels == 3 ? PNG_COLOR_TYPE_RGB
                                        : PNG_COLOR_TYPE_RGB_ALPHA;
  png_set_IHDR(png, info, static_cast<png_uint_32>(im.width), static_cast<png_uint_32>(im.height),
               im.bit_depth, colour, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_BASE,
               PNG_FILTER_TYPE_BASE);
  png_text text{};
  if (!o.text_keyword.empty()) {
    text.compression = PNG_TEXT_COMPRESSION_NONE;
    text.key = const_cast<char*>(o.text_keyword.c_str());
    text.text = const_cast<char*>(o.text.c_str());
    text.text_length = o.text.size();
    png_set_text(png, info, &text, 1);
  }
  png_write_info(png, info);
  if (im.bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  for (int y = 0; y < im.height; ++y)
    png_write_row(png, static_cast<png_const_bytep>(im.row(y)));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return !report->failed;
}

Result<void> check(const PngImage& im, const PngOptions& o) {
  if (im.width < 1 || im.height < 1)
    return make_error(ErrorCode::kInvalidArgument, "PNG: an image of {} × {} pixels", im.width,
                      im.height);
  if (im.channels != 1 && im.channels != 3 && im.channels != 4)
    return make_error(ErrorCode::kInvalidArgument, "PNG: {} channels (1, 3 or 4)", im.channels);
  if (im.bit_depth != 8 && im.bit_depth != 16)
    return make_error(ErrorCode::kInvalidArgument, "PNG: bit depth {} (8 or 16)", im.bit_depth);
  if (!im.row) return make_error(ErrorCode::kInvalidArgument, "PNG: no rows");
  if (o.zlib_level < 0 || o.zlib_level > 9)
    return make_error(ErrorCode::kInvalidArgument, "PNG: zlib level {} (0 to 9)", o.zlib_level);
  if (o.text_keyword.size() > 79 || o.text_keyword.find('\0') != std::string::npos)
    return make_error(ErrorCode::kInvalidArgument, "PNG: tEXt keyword '{}' (1 to 79 characters)",
                      o.text_keyword);
  return {};
}

}  // namespace

Result<std::vector<std::uint8_t>> encode_png(const PngImage& im, const PngOptions& o) {
  GONIO_TRY(check(im, o));
  std::vector<std::uint8_t> file;
  Report report;
  if (!encode_with_libpng(im, o, &file, &report))
    return make_error(ErrorCode::kInternal, "PNG: libpng: {}", report.message);
  return file;
}

}  // namespace gonio
