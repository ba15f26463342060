// common/image.h's region rules (RoiLimits): enclosing() against a brute force over every
// region a small camera allows (on hundreds of random rule sets, with minimum sizes and offsets,
// increments that do not divide the sensor, boxes at and past the sensor's edges), check()'s
// messages, and validate() on rules no camera could follow.
#include "gonio/common/image.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <random>

namespace gonio {
namespace {

using ::testing::HasSubstr;

// Every region of one direction the rules allow: (offset, size) pairs.
std::vector<std::pair<int, int>> allowed(const RoiSpan& s) {
  std::vector<std::pair<int, int>> out;
  for (int o = s.offset_min; o < s.extent; o += s.offset_inc)
    for (int n = s.size_min; o + n <= s.extent; n += s.size_inc)
      out.emplace_back(o, n);
  return out;
}

TEST(RoiLimits, EnclosingIsTheSmallestAllowedRegionThatHoldsTheBox) {
  std::mt19937 rng(20261225);
  const auto pick = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  int checked = 0, unreachable = 0;
  for (int trial = 0; trial < 400; ++trial) {
    RoiSpan s;
    s.extent = pick(1, 90);
    s.size_inc = pick(1, 12);
    s.offset_inc = pick(1, 12);
    s.size_min = pick(1, std::min(s.extent, 20));
    s.offset_min = pick(0, std::min(3, s.extent - s.size_min));
    RoiLimits limits;
    limits.x = s;
    limits.y.extent = 1;
    ASSERT_TRUE(limits.validate());
    const std::vector<std::pair<int, int>> regions = allowed(s);
    ASSERT_FALSE(regions.empty());
    for (int box = 0; box < 40; ++box) {
      // Boxes inside, across the edges and past them, with fractional ends.
      const double a = pick(-10, s.extent + 5) + pick(0, 3) * 0.25;
      const double b = a + pick(0, s.extent + 10) + pick(0, 3) * 0.25;
      const Roi r = limits.enclosing(a, 0, b, 1);
      ASSERT_TRUE(limits.check(r)) << limits.check(r).error().message;
      // The pixels the box covers, clipped to the sensor (at least one).
      int lo = std::clamp(int(std::floor(a)), 0, s.extent);
      int hi = std::clamp(int(std::ceil(b)), 0, s.extent);
      if (hi <= lo) lo = std::min(lo, s.extent - 1), hi = lo + 1;
      std::optional<int> smallest;
      for (const auto& [o, n] : regions)
        if (o <= lo && o + n >= hi) smallest = std::min(smallest.value_or(n), n);
      if (!smallest) {
        ++unreachable;  // a minimum offset past the box: any allowed region will do
        continue;
      }
      EXPECT_LE(r.x, lo) << limits.describe() << ", box " << a << " … " << b;
      EXPECT_GE(r.x + r.width, hi) << limits.describe() << ", box " << a << " … " << b;
      EXPECT_EQ(r.width, *smallest) << limits.describe() << ", box " << a << " … " << b;
      ++checked;
    }
  }
  EXPECT_GT(checked, 8000);  // of 16 000 boxes
  EXPECT_GT(unreachable, 0);
}

TEST(RoiLimits, ACameraWithIncrementsOf32And4) {
  RoiLimits l;
  l.x = {1280, 32, 32, 0, 8};
  l.y = {1024, 4, 4, 0, 4};
  ASSERT_TRUE(l.validate());
  // A box at (101.5, 50.2) … (203.1, 77.9): OffsetX 96 (steps of 8), Width 128 (32 + 3·32)
  // to reach 204; OffsetY 48, Height 32 to reach 78 (80 − 48).
  EXPECT_EQ(l.enclosing(101.5, 50.2, 203.1, 77.9), (Roi{96, 48, 128, 32}));
  // At the sensor's far corner the region moves back rather than pass the edge.
  EXPECT_EQ(l.enclosing(1270, 1020, 1290, 1030), (Roi{1248, 1020, 32, 4}));
  // The whole sensor and more: the whole sensor.
  EXPECT_EQ(l.enclosing(-50, -50, 5000, 5000), (Roi{0, 0, 1280, 1024}));
  EXPECT_EQ(l.x.size_max(), 1280);
}

TEST(RoiLimits, CheckNamesTheFeatureAndTheRule) {
  RoiLimits l;
  l.x = {1280, 32, 32, 0, 8};
  l.y = {1024, 4, 4, 0, 4};
  EXPECT_TRUE(l.check({96, 48, 128, 32}));
  const auto message = [&](Roi r) {
    auto ok = l.check(r);
    return ok ? std::string("(accepted)") : ok.error().message;
  };
  EXPECT_THAT(message({96, 48, 112, 32}), HasSubstr("Width 112 is not 32 + k·32"));
  EXPECT_THAT(message({100, 48, 128, 32}), HasSubstr("OffsetX 100 is not 0 + k·8"));
  EXPECT_THAT(message({96, 48, 128, 30}), HasSubstr("Height 30 is not 4 + k·4"));
  EXPECT_THAT(message({96, 2, 128, 32}), HasSubstr("OffsetY 2 is not 0 + k·4"));
  EXPECT_THAT(message({1248, 0, 64, 4}),
              HasSubstr("OffsetX 1248 + Width 64 passes the sensor's 1280"));
  EXPECT_THAT(message({0, 0, 0, 4}), HasSubstr("Width 0 is not 32 + k·32"));
  EXPECT_THAT(message({0, 0, 32, 4}), HasSubstr("(accepted)"));
}

TEST(RoiLimits, RulesNoCameraCouldFollowAreRefused) {
  RoiLimits l = RoiLimits::any(1280, 1024);
  EXPECT_TRUE(l.validate());
  EXPECT_EQ(l.enclosing(10.5, 20.5, 11, 21), (Roi{10, 20, 1, 1}));
  l.x.size_inc = 0;
  ASSERT_FALSE(l.validate());
  EXPECT_THAT(l.validate().error().message, HasSubstr("increments of Width (0)"));
  l.x.size_inc = 16;
  l.y.size_min = 2000;
  ASSERT_FALSE(l.validate());
  EXPECT_THAT(l.validate().error().message,
              HasSubstr("a Height of at least 2000 at an OffsetY of at least 0 does not fit the "
                        "sensor's 1024 pixels"));
  l.y.size_min = 2;
  l.y.extent = 0;
  EXPECT_FALSE(l.validate());
}

}  // namespace
}  // namespace gonio
