#include <gtest/gtest.h>

#include "aeroasis/core/random.hpp"
#include "aeroasis/core/time_format.hpp"

namespace aeroasis {
namespace {

TEST(Rng, SameSeedGivesSameSequence) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const double x = a.Normal(0, 1);
    EXPECT_EQ(x, b.Normal(0, 1));
    EXPECT_NE(x, c.Normal(0, 1));
  }
}

TEST(Rng, ForkedStreamsAreIndependentOfParentDraws) {
  Rng a(7), b(7);
  for (int i = 0; i < 10; ++i) a.Uniform(0, 1);
  Rng fa = a.Fork("wind"), fb = b.Fork("wind"), fc = b.Fork("gps");
  const double x = fa.Uniform(0, 1);
  EXPECT_EQ(x, fb.Uniform(0, 1));
  EXPECT_NE(x, fc.Uniform(0, 1));
}

TEST(Iso8601, ParsesUtcAndLocalStamps) {
  auto utc = ParseIso8601("2013-06-04T17:41:03Z");
  ASSERT_TRUE(utc) << utc.error().message;
  EXPECT_TRUE(utc->is_utc);
  EXPECT_DOUBLE_EQ(utc->seconds, 1370367663.0);
  auto local = ParseIso8601("2016-06-23T16:31:59");
  ASSERT_TRUE(local);
  EXPECT_FALSE(local->is_utc);
  auto frac = ParseIso8601("2016-06-23 16:31:59.250");
  ASSERT_TRUE(frac);
  EXPECT_DOUBLE_EQ(frac->seconds - local->seconds, 0.25);
}

TEST(Iso8601, RejectsMalformedStampsSayingWhatWasExpected) {
  for (const char* bad : {"", "2013-06-04", "2013-13-04T00:00:00Z", "2013-06-04T17:41:03Zx",
                          "yesterday", "2013-02-30T00:00:00"}) {
    auto r = ParseIso8601(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.error().message.find("ISO-8601"), std::string::npos);
  }
}

TEST(Iso8601, FormatRoundTrips) {
  const double t = 1226772000.125;
  EXPECT_EQ(FormatIso8601Utc(t), "2008-11-15T18:00:00.125Z");
  auto back = ParseIso8601(FormatIso8601Utc(t));
  ASSERT_TRUE(back);
  EXPECT_NEAR(back->seconds, t, 1e-6);
}

}  // namespace
}  // namespace aeroasis
