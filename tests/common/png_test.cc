// common/png.h, which libpng writes, against a reader written here from the PNG
// specification (W3C PNG 2nd ed.: chunks with their CRC-32, IHDR, IDAT's zlib stream, filter
// type 0 rows), and against OpenCV's imgcodecs as a reader in use: every colour type and bit
// depth gonio writes comes back sample for sample, the tEXt chunk is where the specification
// puts it with its CRC, and bad images are refused by what is wrong.
#include "gonio/common/png.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

namespace gonio {
namespace {

using ::testing::HasSubstr;

template <typename T>
std::vector<T> noise(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<T> v(n);
  for (T& x : v)
    x = static_cast<T>(rng());
  return v;
}

cv::Mat decode(const std::vector<std::uint8_t>& png) {
  return cv::imdecode(png, cv::IMREAD_UNCHANGED);
}

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

// What the specification's reader finds in a file without interlace whose rows all have
// filter type 0 (as encode_png writes them): the chunk types in order, IHDR's fields, and the
// samples' bytes row after row without the filter bytes (16-bit ones big-endian).
struct SpecRead {
  std::string error;  // empty: read
  std::vector<std::string> chunks;
  int width = 0, height = 0, bit_depth = 0, colour = -1, channels = 0;
  std::vector<std::uint8_t> bytes;
};

SpecRead failed(std::string error) {
  SpecRead r;
  r.error = std::move(error);
  return r;
}

SpecRead read_by_the_spec(const std::vector<std::uint8_t>& f) {
  SpecRead r;
  const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (f.size() < 8 || !std::equal(sig, sig + 8, f.begin())) return failed("no PNG signature");
  std::vector<std::uint8_t> idat;
  for (std::size_t at = 8; at < f.size();) {
    if (f.size() - at < 12) return failed("a chunk cut short");
    const std::uint32_t len = be32(&f[at]);
    if (f.size() - at - 12 < len) return failed("a chunk longer than the file");
    const std::string type(f.begin() + static_cast<long>(at) + 4,
                           f.begin() + static_cast<long>(at) + 8);
    const std::uint8_t* data = &f[at + 8];
    const uLong crc = crc32(0L, &f[at + 4], static_cast<uInt>(len + 4));
    if (be32(data + len) != static_cast<std::uint32_t>(crc)) return failed(type + ": bad CRC");
    r.chunks.push_back(type);
    if (type == "IHDR") {
      r.width = static_cast<int>(be32(data));
      r.height = static_cast<int>(be32(data + 4));
      r.bit_depth = data[8];
      r.colour = data[9];
      if (data[10] != 0 || data[11] != 0 || data[12] != 0)
        return failed("IHDR: not deflate, filter 0, no interlace");
    } else if (type == "IDAT") {
      idat.insert(idat.end(), data, data + len);
    }
    at += 12 + len;
  }
  r.channels = r.colour == 0 ? 1 : r.colour == 2 ? 3 : r.colour == 6 ? 4 : 0;
  const std::size_t row = static_cast<std::size_t>(r.width) * static_cast<std::size_t>(r.channels) *
                          static_cast<std::size_t>(r.bit_depth / 8);
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(r.height) * (row + 1));
  uLongf size = static_cast<uLongf>(raw.size());
  if (uncompress(raw.data(), &size, idat.data(), static_cast<uLong>(idat.size())) != Z_OK ||
      size != raw.size())
    return failed("IDAT: not a zlib stream of the image's size");
  for (int y = 0; y < r.height; ++y) {
    const std::uint8_t* line = &raw[static_cast<std::size_t>(y) * (row + 1)];
    if (line[0] != 0) return failed("a row with filter type " + std::to_string(line[0]));
    r.bytes.insert(r.bytes.end(), line + 1, line + 1 + row);
  }
  return r;
}

TEST(Png, SixteenBitGreyComesBackExactly) {
  const int w = 37, h = 11;  // odd sizes: no row padding to hide behind
  const std::vector<std::uint16_t> px = noise<std::uint16_t>(w * h, 1);
  PngImage im{w, h, 1, 16, [&](int y) { return static_cast<const void*>(px.data() + y * w); }};
  auto png = encode_png(im, {1, "", ""});
  ASSERT_TRUE(png) << png.error().message;
  const SpecRead r = read_by_the_spec(*png);
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(r.chunks, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));
  ASSERT_EQ(r.width, w);
  ASSERT_EQ(r.height, h);
  ASSERT_EQ(r.bit_depth, 16);
  ASSERT_EQ(r.colour, 0);
  for (int k = 0; k < w * h; ++k)
    ASSERT_EQ((r.bytes[2 * k] << 8) | r.bytes[2 * k + 1], px[k]) << k;  // big-endian
  const cv::Mat m = decode(*png);
  ASSERT_EQ(m.type(), CV_16UC1);
  ASSERT_EQ(m.cols, w);
  ASSERT_EQ(m.rows, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      ASSERT_EQ(m.at<std::uint16_t>(y, x), px[y * w + x]) << x << "," << y;
}

TEST(Png, EightBitGreyRgbAndRgbaComeBackExactly) {
  const int w = 5, h = 4;
  for (int channels : {1, 3, 4}) {
    const std::vector<std::uint8_t> px = noise<std::uint8_t>(w * h * channels, 2);
    PngImage im{w, h, channels, 8,
                [&](int y) { return static_cast<const void*>(px.data() + y * w * channels); }};
    auto png = encode_png(im);
    ASSERT_TRUE(png) << png.error().message;
    const SpecRead r = read_by_the_spec(*png);
    ASSERT_EQ(r.error, "");
    ASSERT_EQ(r.channels, channels);
    ASSERT_EQ(r.bit_depth, 8);
    EXPECT_EQ(r.bytes, px);  // PNG's channel order, as given
    const cv::Mat m = decode(*png);
    ASSERT_EQ(m.channels(), channels);
    ASSERT_EQ(m.depth(), CV_8U);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < channels; ++c) {
          // OpenCV hands colour back as BGR(A): PNG's R is its channel 2.
          const int cv_c = channels == 1 ? 0 : (c == 3 ? 3 : 2 - c);
          ASSERT_EQ(m.ptr<std::uint8_t>(y)[x * channels + cv_c], px[(y * w + x) * channels + c])
              << channels << " channels at " << x << "," << y << "," << c;
        }
  }
}

TEST(Png, TheTextChunkFollowsTheHeaderWithItsCrc) {
  const std::uint16_t px[4] = {1, 2, 3, 4};
  PngImage im{2, 2, 1, 16, [&](int y) { return static_cast<const void*>(px + 2 * y); }};
  auto png = encode_png(im, {1, "gonio", "exposure 3"});
  ASSERT_TRUE(png) << png.error().message;
  const std::vector<std::uint8_t>& b = *png;
  // After the signature (8) and IHDR (4 + 4 + 13 + 4 = 25): length, "tEXt", data, CRC.
  ASSERT_GT(b.size(), 33u + 12u);
  const std::string text = "gonio" + std::string(1, '\0') + "exposure 3";
  const auto len = (std::uint32_t{b[33]} << 24) | (std::uint32_t{b[34]} << 16) |
                   (std::uint32_t{b[35]} << 8) | std::uint32_t{b[36]};
  EXPECT_EQ(len, text.size());
  EXPECT_EQ(std::string(b.begin() + 37, b.begin() + 41), "tEXt");
  EXPECT_EQ(std::string(b.begin() + 41, b.begin() + 41 + static_cast<long>(text.size())), text);
  const uLong crc = crc32(0L, b.data() + 37, static_cast<uInt>(4 + text.size()));
  const std::size_t at = 41 + text.size();
  const auto stored = (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) |
                      (std::uint32_t{b[at + 2]} << 8) | std::uint32_t{b[at + 3]};
  EXPECT_EQ(stored, static_cast<std::uint32_t>(crc));
  const SpecRead r = read_by_the_spec(b);
  ASSERT_EQ(r.error, "");
  EXPECT_EQ(r.chunks, (std::vector<std::string>{"IHDR", "tEXt", "IDAT", "IEND"}));
  EXPECT_FALSE(decode(b).empty());
}

TEST(Png, RefusesBadImagesByWhatIsWrong) {
  const std::uint8_t px[4] = {};
  const auto row = [&](int) { return static_cast<const void*>(px); };
  EXPECT_THAT(encode_png({0, 1, 1, 8, row}).error().message, HasSubstr("0 × 1 pixels"));
  EXPECT_THAT(encode_png({1, 1, 2, 8, row}).error().message, HasSubstr("2 channels"));
  EXPECT_THAT(encode_png({1, 1, 1, 12, row}).error().message, HasSubstr("bit depth 12"));
  EXPECT_THAT(encode_png({1, 1, 1, 8, {}}).error().message, HasSubstr("no rows"));
  EXPECT_THAT(encode_png({1, 1, 1, 8, row}, {10, "", ""}).error().message,
              HasSubstr("zlib level 10"));
  EXPECT_THAT(encode_png({1, 1, 1, 8, row}, {1, std::string(80, 'k'), ""}).error().message,
              HasSubstr("tEXt keyword"));
}

}  // namespace
}  // namespace gonio
