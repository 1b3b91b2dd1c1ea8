#include "aeroasis/planning/orienteering_instance.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "aeroasis/planning/route_optimizer.hpp"
#include "aeroasis/planning/route_problem.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

const std::string kDataDir = std::string(AEROASIS_SHARED_DATA_DIR) + "/orienteering/";

// Skips without the shared data; fails instead in CI, like every shared-data test.
#define SKIP_WITHOUT_DATA() AEROASIS_REQUIRE_SHARED_DATA("orienteering")

// Node index of the OPTW vertex `id` (vertices 1..N follow the two depot nodes).
int OptwNode(int id) { return id + 1; }

TEST(OrienteeringInstance, ReadsSolomonOptwWithTheDepotAsStartAndEnd) {
  SKIP_WITHOUT_DATA();
  const auto inst = ReadOrienteeringInstance(kDataDir + "optw/c101.txt");
  ASSERT_TRUE(inst) << inst.error().message;
  EXPECT_EQ(inst->format, OrienteeringFormat::kOptw);
  EXPECT_EQ(inst->name, "c101");
  const RouteProblem& p = inst->problem;
  ASSERT_EQ(p.size(), 102);  // depot twice + 100 customers
  EXPECT_EQ(inst->point_ids[0], 0);
  EXPECT_EQ(inst->point_ids[1], 0);
  EXPECT_EQ(inst->point_ids[2], 1);
  EXPECT_EQ(inst->point_ids[101], 100);
  EXPECT_DOUBLE_EQ(p.start_time_s, 0);
  EXPECT_DOUBLE_EQ(p.deadline_s(), 1236);
  // Customer 1 at (45, 68) from the depot at (40, 50): sqrt(349) = 18.68..., floored to 18.6.
  EXPECT_NEAR(p.TravelS(kRouteStartNode, OptwNode(1)), 18.6, 1e-12);
  EXPECT_DOUBLE_EQ(p.TravelS(kRouteStartNode, kRouteEndNode), 0);
  const RouteNode& c1 = p.nodes[static_cast<std::size_t>(OptwNode(1))];
  EXPECT_DOUBLE_EQ(c1.value, 10);
  EXPECT_DOUBLE_EQ(c1.service_s, 90);
  EXPECT_DOUBLE_EQ(c1.window_open_s, 912);
  EXPECT_DOUBLE_EQ(c1.window_close_s, 967);
}

TEST(OrienteeringInstance, TravelRoundingIsAParameter) {
  SKIP_WITHOUT_DATA();
  OrienteeringReadOptions two;
  two.optw_travel_decimals = 2;
  const auto inst = ReadOrienteeringInstance(kDataDir + "optw/c101.txt", two);
  ASSERT_TRUE(inst) << inst.error().message;
  EXPECT_NEAR(inst->problem.TravelS(kRouteStartNode, OptwNode(1)), 18.68, 1e-12);
  two.optw_travel_decimals = -1;
  EXPECT_FALSE(ReadOrienteeringInstance(kDataDir + "optw/c101.txt", two));
}

// A route built by hand on c101, the first customers north of the depot in window order, and its
// times worked out on paper (travel = distance floored to 0.1, service 90 each):
//   depot (40,50) -> 5 (42,65): sqrt(229) = 15.13 -> 15.1; window [15, 67]: start 15.1
//   5 -> 3 (42,66): 1.0, arrive 106.1; window [65, 146]: start 106.1
//   3 -> 7 (40,66): 2.0, arrive 198.1; window [170, 225]: start 198.1
//   7 -> 8 (38,68): sqrt(8) = 2.83 -> 2.8, arrive 290.9; window [255, 324]: start 290.9
//   8 -> 10 (35,66): sqrt(13) = 3.61 -> 3.6, arrive 384.5; window [357, 410]: start 384.5
//   10 -> depot: sqrt(281) = 16.76 -> 16.7, back at 474.5 + 16.7 = 491.2 <= 1236
// Score 10 + 10 + 20 + 20 + 10 = 70.
TEST(OrienteeringInstance, OptwAdapterReproducesAHandComputedRoute) {
  SKIP_WITHOUT_DATA();
  const auto inst = ReadOrienteeringInstance(kDataDir + "optw/c101.txt");
  ASSERT_TRUE(inst) << inst.error().message;
  std::vector<int> route;
  for (int id : {5, 3, 7, 8, 10}) route.push_back(OptwNode(id));
  const auto r = EvaluateRoute(inst->problem, route);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_DOUBLE_EQ(r->value + inst->depot_score, 70);
  const std::vector<double> expected = {15.1, 106.1, 198.1, 290.9, 384.5};
  ASSERT_EQ(r->service_start_s.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    EXPECT_NEAR(r->service_start_s[k], expected[k], 1e-9) << "visit " << k;
  }
  EXPECT_NEAR(r->end_time_s, 491.2, 1e-9);

  // Customer 3 first: service there starts at 65 and ends at 155, long after 5 closes at 67.
  const auto late = EvaluateRoute(inst->problem, {OptwNode(3), OptwNode(5)});
  ASSERT_FALSE(late);
  EXPECT_NE(late.error().message.find("id '5'"), std::string::npos) << late.error().message;
  EXPECT_NE(late.error().message.find("time window"), std::string::npos);
}

TEST(OrienteeringInstance, ReadsTsiligiridesOpWithFileOrderIds) {
  SKIP_WITHOUT_DATA();
  const auto inst =
      ReadOrienteeringInstance(kDataDir + "Tsiligirides_2/tsiligirides_problem_2_budget_15.txt");
  ASSERT_TRUE(inst) << inst.error().message;
  EXPECT_EQ(inst->format, OrienteeringFormat::kOp);
  const RouteProblem& p = inst->problem;
  EXPECT_EQ(p.size(), 21);  // the file's 21 points; the first two are start and end
  for (int k = 0; k < p.size(); ++k) EXPECT_EQ(inst->point_ids[static_cast<std::size_t>(k)], k);
  EXPECT_DOUBLE_EQ(p.deadline_s(), 15);
  EXPECT_DOUBLE_EQ(p.start_time_s, 0);
  for (const RouteNode& n : p.nodes) EXPECT_DOUBLE_EQ(n.service_s, 0);
}

TEST(OrienteeringInstance, OptimizerReachesTheProvenOptimumOfASmallOpInstance) {
  SKIP_WITHOUT_DATA();
  // reference_scores.csv: Tsiligirides_2 budget 15 -> 120, kind optimum.
  const auto inst =
      ReadOrienteeringInstance(kDataDir + "Tsiligirides_2/tsiligirides_problem_2_budget_15.txt");
  ASSERT_TRUE(inst) << inst.error().message;
  RouteOptimizerOptions o;
  o.max_iterations = 3000;
  o.time_limit_s = 60;  // the iterations, not the clock, end the run: the same result anywhere
  const RouteOptimizerSummary s = OptimizeRoute(inst->problem, o);
  EXPECT_EQ(s.termination_type, RouteTermination::kIterationLimit) << s.termination;
  const auto checked = EvaluateRoute(inst->problem, s.best.visits);
  ASSERT_TRUE(checked) << checked.error().message;
  EXPECT_DOUBLE_EQ(checked->value + inst->depot_score, 120);
}

class MalformedInstance : public ::testing::Test {
 protected:
  // Writes `text` to a file and reads it; expects an error naming the file and `line`.
  void ExpectError(const std::string& text, int line, const std::string& what) {
    const std::string path = (dir_ / "instance.txt").string();
    std::ofstream(path) << text;
    const auto inst = ReadOrienteeringInstance(path);
    ASSERT_FALSE(inst) << "accepted:\n" << text;
    const std::string& msg = inst.error().message;
    EXPECT_NE(msg.find(path + ":" + std::to_string(line) + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }

  testing::UniqueTempDir temp_{"orienteering_test"};
  fs::path dir_ = temp_.path();
};

const char* const kGoodOptw =
    "1 1 2 1\n"
    "0 200\n"
    "0 0 0 0 0 0 0 0 100\n"
    "1 3 4 5 10 1 1 1 0 50\n"
    "2 6 8 5 20 1 1 1 10 60\n";

TEST_F(MalformedInstance, AWellFormedTinyOptwFileReads) {
  const std::string path = (dir_ / "tiny.txt").string();
  std::ofstream(path) << kGoodOptw;
  const auto inst = ReadOrienteeringInstance(path);
  ASSERT_TRUE(inst) << inst.error().message;
  EXPECT_EQ(inst->problem.size(), 4);
  EXPECT_DOUBLE_EQ(inst->problem.TravelS(kRouteStartNode, 2), 5.0);  // (0,0) -> (3,4)
  EXPECT_TRUE(EvaluateRoute(inst->problem, {2, 3}));
}

TEST_F(MalformedInstance, UnknownHeaderNamesLineOne) { ExpectError("1 2 3\n0 0 0\n", 1, "header"); }

TEST_F(MalformedInstance, OpPointWithAMissingFieldNamesItsLine) {
  ExpectError("10 1\n0 0 0\n1 1 0\n2 2\n", 4, "expected 3 fields");
}

TEST_F(MalformedInstance, NonNumberNamesLineAndField) {
  ExpectError("10 1\n0 0 0\n1 1 0\n2 two 5\n", 4, "'two'");
}

TEST_F(MalformedInstance, NanIsNotANumber) { ExpectError("nan 1\n0 0 0\n1 1 0\n", 1, "Tmax"); }

TEST_F(MalformedInstance, TooFewOpPointsIsAnError) { ExpectError("10 1\n0 0 0\n", 2, "2 points"); }

TEST_F(MalformedInstance, NegativeServiceDurationNamesTheField) {
  ExpectError(
      "1 1 2 1\n0 200\n0 0 0 0 0 0 0 0 100\n1 3 4 -5 10 1 1 1 0 50\n2 6 8 5 20 1 1 1 10 60\n", 4,
      "(d)");
}

TEST_F(MalformedInstance, WrongPointCountNamesTheHeaderCount) {
  ExpectError("1 1 3 1\n0 200\n0 0 0 0 0 0 0 0 100\n1 3 4 5 10 1 1 1 0 50\n", 4, "N+1 = 4");
}

TEST_F(MalformedInstance, ExtraPointLinesAreAnError) {
  ExpectError(std::string(kGoodOptw) + "3 1 1 5 5 1 1 1 0 90\n", 6, "N+1 = 3");
}

TEST_F(MalformedInstance, OptwLineWithTooFewFieldsNamesItsLine) {
  ExpectError("1 1 2 1\n0 200\n0 0 0 0 0 0 0 0 100\n1 3 4 5 10 0 50\n2 6 8 5 20 1 1 1 10 60\n", 4,
              "at least 9 fields");
}

TEST_F(MalformedInstance, WindowClosingBeforeItOpensIsAnError) {
  ExpectError(
      "1 1 2 1\n0 200\n0 0 0 0 0 0 0 0 100\n1 3 4 5 10 1 1 1 50 40\n2 6 8 5 20 1 1 1 10 60\n", 4,
      "O <= C");
}

TEST_F(MalformedInstance, MissingFileIsAnErrorNamingIt) {
  const std::string path = (dir_ / "absent.txt").string();
  const auto inst = ReadOrienteeringInstance(path);
  ASSERT_FALSE(inst);
  EXPECT_NE(inst.error().message.find(path), std::string::npos);
}

}  // namespace
}  // namespace aeroasis
