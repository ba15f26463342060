// The ABRM and SBRM register images (u3v/bootstrap.h) against the layout of GenCP 1.2 and
// USB3 Vision 1.0.1 (u3v/registers.h), written here byte by byte: each field at its offset,
// little-endian; strings NUL-terminated when shorter than their 64 bytes and filling them when
// as long (GenCP allows both), read back whole; images shorter than the map refused.
#include "gonio/u3v/bootstrap.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

namespace gonio::u3v {
namespace {

using ::testing::HasSubstr;

TEST(Bootstrap, AbrmFieldsSitWhereGenCpPutsThem) {
  DeviceInfo d;
  d.gencp_version = 0x00010002;
  d.manufacturer = "gonio";
  d.serial_number = std::string(64, 'S');  // fills its field: no NUL
  d.model = std::string(70, 'M');          // longer than the field: cut to 64
  d.sbrm_address = 0x0000000100002000;
  d.implementation_endianness = 0xFFFFFFFF;
  const std::vector<std::uint8_t> image = encode_abrm(d);
  ASSERT_EQ(image.size(), 0x210u);
  EXPECT_EQ(image[0x0000], 0x02);  // GenCP version, little-endian: minor 2, major 1
  EXPECT_EQ(image[0x0002], 0x01);
  EXPECT_EQ(std::string(image.begin() + 0x0004, image.begin() + 0x0009), "gonio");
  EXPECT_EQ(image[0x0009], 0);  // a shorter string is terminated
  for (std::size_t i = 0; i < 64; ++i)
    ASSERT_EQ(image[0x0144 + i], 'S') << i;
  EXPECT_EQ(image[0x01D8], 0x00);  // SBRM address, 8 bytes little-endian
  EXPECT_EQ(image[0x01D9], 0x20);
  EXPECT_EQ(image[0x01DC], 0x01);
  EXPECT_EQ(image[0x020C], 0xFF);

  auto back = decode_abrm(image);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->gencp_version, 0x00010002u);
  EXPECT_EQ(back->manufacturer, "gonio");
  EXPECT_EQ(back->serial_number, std::string(64, 'S'));
  EXPECT_EQ(back->model, std::string(64, 'M'));
  EXPECT_EQ(back->sbrm_address, 0x0000000100002000u);
  const std::vector<std::uint8_t> short_image(image.begin(), image.end() - 1);
  auto refused = decode_abrm(short_image);
  ASSERT_FALSE(refused);
  EXPECT_THAT(refused.error().message, HasSubstr("ABRM image of 527 bytes, needs 528"));
}

TEST(Bootstrap, SbrmFieldsSitWhereUsb3VisionPutsThem) {
  StreamBootstrap s;
  s.u3v_version = 0x00010000;
  s.max_command_transfer = 1024;
  s.sirm_address = 0x20000;
  s.current_speed = 4;
  const std::vector<std::uint8_t> image = encode_sbrm(s);
  ASSERT_EQ(image.size(), 0x44u);
  EXPECT_EQ(image[0x0002], 0x01);
  EXPECT_EQ(image[0x0014], 0x00);  // 1024 = 0x400
  EXPECT_EQ(image[0x0015], 0x04);
  EXPECT_EQ(image[0x0022], 0x02);  // 0x20000
  EXPECT_EQ(image[0x0040], 0x04);
  auto back = decode_sbrm(image);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->max_command_transfer, 1024u);
  EXPECT_EQ(back->sirm_address, 0x20000u);
  EXPECT_FALSE(decode_sbrm(std::vector<std::uint8_t>(0x43, 0)));
}

}  // namespace
}  // namespace gonio::u3v
