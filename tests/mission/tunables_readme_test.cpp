#include <limits>

#include "aeroasis/mission/mission.hpp"
#include "aeroasis/mission/onboard_science.hpp"
#include "common/readme_tunables.hpp"

namespace aeroasis {
namespace {

TEST(Readme, ListsTheMissionsDeclaredTunables) {
  std::vector<ParameterInfo> all = MissionOptions::Parameters().List("mission");
  AppendParameters(all, OnboardScienceOptions::Parameters().List("mission.science"));
  testing::ExpectReadmeListsTunables("mission", all);
}

TEST(MissionOptions, AValueOutOfRangeIsRefusedNamingItsPath) {
  MissionOptions o;
  EXPECT_TRUE(o.Validate());
  o.camera_failure_s = std::numeric_limits<double>::infinity();  // for good
  EXPECT_TRUE(o.Validate());
  o.onboard_min_tolerance_m = 200;  // above the largest
  EXPECT_FALSE(o.Validate());
  o = {};
  o.science.jpeg_quality = 0;
  Status s = o.Validate();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "mission.science.jpeg_quality: expected [1, 100], got 0");
  o = {};
  o.executive.state_report_interval_s = 0;
  s = o.Validate();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "mission.executive.state_report_interval_s: expected > 0 s, got 0");
}

TEST(MissionOptions, TheEffectiveOptionsNameEveryDeclaredTunableOfTheMissionAndItsParts) {
  auto scenario = LoadScenario("field-demo");
  ASSERT_TRUE(scenario) << scenario.error().message;
  const std::string text = DescribeMissionOptions(*scenario, MissionOptions{});
  for (const char* expected :
       {"mission: ", "onboard_priority_per_value=6", "executive: tick_rate_hz=10",
        "science: same_site_m=600", "site_selection: min_match_score=0.8",
        "planner: ", "energy_reserve_fraction=0.15", "time_budget_s=30"}) {
    EXPECT_NE(text.find(expected), std::string::npos) << expected << " in:\n" << text;
  }
}

}  // namespace
}  // namespace aeroasis
