#include "gonio/common/toml_reader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace gonio {
namespace {

using ::testing::HasSubstr;

TEST(TomlReader, ReportsParseErrorsWithLineAndColumn) {
  auto parsed = TomlTable::parse_string("a = 1\nb = = 2\n", "inline.toml");
  ASSERT_FALSE(parsed);
  EXPECT_THAT(parsed.error().message, HasSubstr("inline.toml:2:"));
}

TEST(TomlReader, NamesKeyPathLineValueAndBound) {
  auto doc = TomlTable::parse_string("[axis.light]\nvelocity = -3\n", "cfg.toml");
  ASSERT_TRUE(doc) << doc.error().message;
  auto axis = doc->table("axis").and_then([](const TomlTable& t) { return t.table("light"); });
  ASSERT_TRUE(axis);
  auto v = axis->number_in("velocity", 1.0, 0.0, 20.0);
  ASSERT_FALSE(v);
  EXPECT_EQ(v.error().message, "cfg.toml:2: axis.light.velocity = -3: must be in [0, 20]");
}

TEST(TomlReader, RejectsWrongTypesAndUnknownKeys) {
  auto doc = TomlTable::parse_string("speed = \"fast\"\nsped = 3\n", "t.toml");
  ASSERT_TRUE(doc);
  auto speed = doc->number("speed");
  ASSERT_FALSE(speed);
  EXPECT_THAT(speed.error().message, HasSubstr("speed = \"fast\": must be a number"));
  auto only = doc->expect_only({"speed"});
  ASSERT_FALSE(only);
  EXPECT_THAT(only.error().message, HasSubstr("t.toml:2: sped: unknown key"));
}

TEST(TomlReader, DefaultsApplyOnlyWhenAbsent) {
  auto doc = TomlTable::parse_string("n = 4\nflag = true\n", "t.toml");
  ASSERT_TRUE(doc);
  EXPECT_EQ(*doc->integer_in("n", 1, 0, 10), 4);
  EXPECT_EQ(*doc->integer_in("m", 7, 0, 10), 7);
  EXPECT_TRUE(*doc->boolean_or("flag", false));
  EXPECT_DOUBLE_EQ(*doc->number_or("x", 2.5), 2.5);
  EXPECT_DOUBLE_EQ(*doc->number("n"), 4.0);  // an integer reads as a number
  auto missing = doc->string("name");
  ASSERT_FALSE(missing);
  EXPECT_THAT(missing.error().message, HasSubstr("name: required string is missing"));
}

TEST(TomlReader, ArraysOfStrings) {
  auto doc = TomlTable::parse_string(
      "names = [\"lab-gonio\", \"lab-gonio.example.org\"]\nnone = []\nmixed = [\"a\", 2]\n"
      "one = \"a\"\n",
      "t.toml");
  ASSERT_TRUE(doc) << doc.error().message;
  EXPECT_EQ(*doc->strings_or("names", {}),
            (std::vector<std::string>{"lab-gonio", "lab-gonio.example.org"}));
  EXPECT_TRUE(doc->strings_or("none", {"x"})->empty());
  EXPECT_EQ(*doc->strings_or("absent", {"x"}), std::vector<std::string>{"x"});
  auto mixed = doc->strings_or("mixed", {});
  ASSERT_FALSE(mixed);
  EXPECT_THAT(mixed.error().message, HasSubstr("t.toml:3: mixed[1] = 2: must be a string"));
  auto one = doc->strings_or("one", {});
  ASSERT_FALSE(one);
  EXPECT_THAT(one.error().message, HasSubstr("one = \"a\": must be an array of strings"));
}

}  // namespace
}  // namespace gonio
