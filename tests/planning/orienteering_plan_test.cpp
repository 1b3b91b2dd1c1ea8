// An orienteering instance solved as `aeroasis plan` reports it (planning/orienteering_plan.hpp).
#include "aeroasis/planning/orienteering_plan.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <vector>

namespace aeroasis {
namespace {

// An OP instance: travel budget 10; start and end at the origin; two points within reach (values
// 5 and 3) and one 28 away, out of reach.
constexpr const char* kSmallOp =
    "10 1\n"
    "0 0 0\n"
    "0 0 0\n"
    "1 0 5\n"
    "0 1 3\n"
    "20 20 100\n";

TEST(OrienteeringPlan, TheJsonNamesTheFilesPointsAndScoresEveryPointWithinReach) {
  auto instance = ParseOrienteeringInstance(kSmallOp, "small.txt");
  ASSERT_TRUE(instance) << instance.error().message;
  RouteOptimizerOptions options;
  options.max_iterations = 200;
  auto plan = SolveOrienteeringInstance(*instance, options);
  ASSERT_TRUE(plan) << plan.error().message;
  EXPECT_DOUBLE_EQ(plan->score, 8);
  const nlohmann::json json = nlohmann::json::parse(OrienteeringPlanJson(*instance, *plan));
  EXPECT_DOUBLE_EQ(json["score"].get<double>(), 8);
  std::vector<int> route = json["route"].get<std::vector<int>>();
  std::sort(route.begin(), route.end());
  EXPECT_EQ(route, (std::vector<int>{2, 3})) << "the file's 0-based point positions";
  EXPECT_EQ(json["start_times"].size(), 2u);
  EXPECT_LE(plan->checked.end_time_s, 10);
}

}  // namespace
}  // namespace aeroasis
