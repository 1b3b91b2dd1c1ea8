#include "aeroasis/planning/continuous_planner.hpp"
#include "aeroasis/planning/route_optimizer.hpp"
#include "common/readme_tunables.hpp"

namespace aeroasis {
namespace {

TEST(Readme, ListsThePlannersAndTheOptimizersDeclaredTunables) {
  std::vector<ParameterInfo> all = PlannerOptions::Parameters().List("planner");
  AppendParameters(all, RouteOptimizerOptions::Parameters().List("route_optimizer"));
  testing::ExpectReadmeListsTunables("planning", all);
}

TEST(PlannerOptions, AValueOutOfRangeIsRefusedNamingSourceFieldRangeUnitAndValue) {
  PlannerOptions o;
  EXPECT_TRUE(o.Validate());
  o.home_tolerance_m = 0;
  Status s = o.Validate("field-demo.yaml: planner");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message,
            "field-demo.yaml: planner.home_tolerance_m: expected (0, 100000] m, got 0");
  o = {};
  o.downlink_windows = {{100, 50, 1}};
  s = o.Validate();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message.rfind("planner.downlink_windows[0]:", 0), 0u) << s.error().message;
  RouteOptimizerOptions r;
  r.max_removal_fraction = 0;
  s = r.Validate();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "route_optimizer.max_removal_fraction: expected (0, 1], got 0");
}

}  // namespace
}  // namespace aeroasis
