// common/png.h against an independent decoder (OpenCV's imgcodecs, that is libpng): every
// colour type and bit depth gonio writes comes back pixel for pixel, the tEXt chunk is where
// the specification puts it with its CRC, and bad images are refused by what is wrong.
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

TEST(Png, SixteenBitGreyComesBackExactly) {
  const int w = 37, h = 11;  // odd sizes: no row padding to hide behind
  const std::vector<std::uint16_t> px = noise<std::uint16_t>(w * h, 1);
  PngImage im{w, h, 1, 16, [&](int y) { return static_cast<const void*>(px.data() + y * w); }};
  auto png = encode_png(im, {1, "", ""});
  ASSERT_TRUE(png) << png.error().message;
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
