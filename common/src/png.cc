#include "gonio/common/png.h"

#include <zlib.h>

#include <cstring>

namespace gonio {
namespace {

void put32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out->push_back(static_cast<std::uint8_t>((v >> shift) & 0xffU));
}

void put_chunk(std::vector<std::uint8_t>* out, const char* type,
               const std::vector<std::uint8_t>& data) {
  put32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t start = out->size();
  out->insert(out->end(), type, type + 4);
  out->insert(out->end(), data.begin(), data.end());
  const uLong crc = crc32(0L, out->data() + start, static_cast<uInt>(out->size() - start));
  put32(out, static_cast<std::uint32_t>(crc));
}

// The scanlines, each after its filter type byte 0, 16-bit samples big-endian.
std::vector<std::uint8_t> scanlines(const PngImage& im) {
  const std::size_t samples =
      static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.channels);
  const std::size_t row_bytes = samples * static_cast<std::size_t>(im.bit_depth / 8);
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(im.height) * (row_bytes + 1));
  std::uint8_t* out = raw.data();
  for (int y = 0; y < im.height; ++y) {
    *out++ = 0;
    const void* row = im.row(y);
    if (im.bit_depth == 8) {
      std::memcpy(out, row, row_bytes);
      out += row_bytes;
      continue;
    }
    const auto* p = static_cast<const std::uint16_t*>(row);
    for (std::size_t k = 0; k < samples; ++k) {
      *out++ = static_cast<std::uint8_t>(p[k] >> 8);
      *out++ = static_cast<std::uint8_t>(p[k] & 0xffU);
    }
  }
  return raw;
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
  const std::vector<std::uint8_t> raw = scanlines(im);
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::vector<std::uint8_t> packed(packed_size);
  if (compress2(packed.data(), &packed_size, raw.data(), static_cast<uLong>(raw.size()),
                o.zlib_level) != Z_OK)
    return make_error(ErrorCode::kInternal, "PNG: zlib could not compress {} bytes", raw.size());
  packed.resize(packed_size);

  std::vector<std::uint8_t> header;
  put32(&header, static_cast<std::uint32_t>(im.width));
  put32(&header, static_cast<std::uint32_t>(im.height));
  const std::uint8_t colour = im.channels == 1 ? 0 : im.channels == 3 ? 2 : 6;
  header.insert(header.end(), {static_cast<std::uint8_t>(im.bit_depth), colour, 0, 0, 0});
  std::vector<std::uint8_t> file = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  put_chunk(&file, "IHDR", header);
  if (!o.text_keyword.empty()) {
    std::vector<std::uint8_t> text(o.text_keyword.begin(), o.text_keyword.end());
    text.push_back(0);
    text.insert(text.end(), o.text.begin(), o.text.end());
    put_chunk(&file, "tEXt", text);
  }
  put_chunk(&file, "IDAT", packed);
  put_chunk(&file, "IEND", {});
  return file;
}

}  // namespace gonio
