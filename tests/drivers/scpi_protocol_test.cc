// The SCPI line-protocol functions of the light source, on strings only.
#include "gonio/drivers/scpi_protocol.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace gonio::drivers::scpi {
namespace {

using ::testing::HasSubstr;

TEST(ScpiProtocol, FormatsCommands) { EXPECT_EQ(format_command("SOUR:POW 50"), "SOUR:POW 50\n"); }

TEST(ScpiProtocol, ParsesIdentity) {
  auto id = parse_identity("gonio,sim-lamp,0001,1.0\n");
  ASSERT_TRUE(id) << id.error().message;
  EXPECT_EQ(id->maker, "gonio");
  EXPECT_EQ(id->model, "sim-lamp");
  EXPECT_EQ(id->serial, "0001");
  EXPECT_EQ(id->version, "1.0");
  EXPECT_FALSE(parse_identity("gonio,sim-lamp"));
  EXPECT_FALSE(parse_identity(",a,b,c"));
}

TEST(ScpiProtocol, ParsesStatesAndNumbers) {
  EXPECT_EQ(parse_bool("1\n").value(), true);
  EXPECT_EQ(parse_bool("0").value(), false);
  EXPECT_FALSE(parse_bool("2"));
  EXPECT_EQ(parse_shutter_open("OPEN\r\n").value(), true);
  EXPECT_EQ(parse_shutter_open("CLOSED").value(), false);
  EXPECT_FALSE(parse_shutter_open("AJAR"));
  EXPECT_DOUBLE_EQ(parse_number("4.97e-04\n").value(), 4.97e-4);
  EXPECT_DOUBLE_EQ(parse_number("50").value(), 50);
  EXPECT_FALSE(parse_number("50 %"));
  EXPECT_FALSE(parse_number(""));
  EXPECT_FALSE(parse_number("nan"));
}

TEST(ScpiProtocol, ParsesErrorEntries) {
  auto e = parse_error_entry("-113,\"Undefined header\"\n");
  ASSERT_TRUE(e) << e.error().message;
  EXPECT_EQ(e->code, kUndefinedHeader);
  EXPECT_EQ(e->text, "Undefined header");
  auto none = parse_error_entry("0,\"No error\"");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->code, kNoError);
  EXPECT_EQ(format_error_entry({-224, "Illegal parameter value"}), "-224,\"Illegal parameter value\"");
  EXPECT_FALSE(parse_error_entry("-113 Undefined header"));
  EXPECT_FALSE(parse_error_entry("x,\"y\""));
  EXPECT_FALSE(parse_error_entry("-113,Undefined"));
  // NR1: a sign and digits within an int; a code past it is a garbled reply, not wrapped.
  EXPECT_EQ(parse_error_entry("+5,\"x\"")->code, 5);
  EXPECT_EQ(parse_error_entry("-2147483648,\"x\"")->code, -2147483647 - 1);
  EXPECT_FALSE(parse_error_entry("4294967183,\"x\""));
  EXPECT_FALSE(parse_error_entry("99999999999999999999,\"x\""));
  EXPECT_FALSE(parse_error_entry("--113,\"x\""));
  EXPECT_FALSE(parse_error_entry("+-5,\"x\""));
}

TEST(ScpiProtocol, RejectsGarbledRepliesQuotingThem) {
  auto r = parse_bool("\x7f\x11");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kProtocol);
  EXPECT_THAT(r.error().message, HasSubstr("malformed SCPI reply \"\\x7f\\x11\""));
  EXPECT_FALSE(parse_identity("\x7fGONIO\x0cSIM"));
}

TEST(ScpiProtocol, MatchesShortAndLongHeaders) {
  EXPECT_TRUE(keyword_matches("OUTP", "OUTPut"));
  EXPECT_TRUE(keyword_matches("output", "OUTPut"));
  EXPECT_FALSE(keyword_matches("OUT", "OUTPut"));
  EXPECT_FALSE(keyword_matches("OUTPU", "OUTPut"));
  EXPECT_TRUE(header_matches("SOUR:POW", "SOURce:POWer"));
  EXPECT_TRUE(header_matches("source:power?", "SOURce:POWer?"));
  EXPECT_TRUE(header_matches(":SYST:ERR?", "SYSTem:ERRor?"));
  EXPECT_FALSE(header_matches("SOUR:POW?", "SOURce:POWer"));
  EXPECT_FALSE(header_matches("SOUR", "SOURce:POWer"));
  EXPECT_TRUE(header_matches("*idn?", "*IDN?"));
}

TEST(ScpiProtocol, SplitsCommands) {
  const CommandLine c = split_command("SOUR:POW   42.5 \r");
  EXPECT_EQ(c.header, "SOUR:POW");
  EXPECT_EQ(c.parameter, "42.5");
  EXPECT_EQ(split_command("*RST").parameter, "");
  // A tab is white space around the line too, not an empty header.
  const CommandLine t = split_command("\tSOUR:POW\t7 ");
  EXPECT_EQ(t.header, "SOUR:POW");
  EXPECT_EQ(t.parameter, "7");
}

}  // namespace
}  // namespace gonio::drivers::scpi
