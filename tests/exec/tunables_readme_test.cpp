#include "aeroasis/exec/executive.hpp"
#include "common/readme_tunables.hpp"

namespace aeroasis {
namespace {

TEST(Readme, ListsTheExecutivesDeclaredTunables) {
  testing::ExpectReadmeListsTunables("exec", ExecutiveOptions::Parameters().List("executive"));
}

TEST(ExecutiveOptions, AValueOutOfRangeIsRefusedNamingSourceFieldRangeAndValue) {
  ExecutiveOptions o;
  EXPECT_TRUE(o.Validate());
  o.tick_rate_hz = 0;
  const Status s = o.Validate("mission.executive");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "mission.executive.tick_rate_hz: expected (0, 1000] Hz, got 0");
  o = {};
  o.fire_fraction = 1.5;
  EXPECT_FALSE(o.Validate());
}

}  // namespace
}  // namespace aeroasis
