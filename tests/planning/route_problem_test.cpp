#include "aeroasis/planning/route_problem.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace aeroasis {
namespace {

// Start depot, end depot and three goals on a line: start at x=0, goals at 10, 20, 30, end at 40.
// Travel takes 1 s per unit, 0.5 Wh per unit; each goal takes 5 s and 2 Wh and stores 100 bytes.
RouteProblem LineProblem() {
  RouteProblem p;
  const std::vector<double> x = {0, 40, 10, 20, 30};
  const std::vector<std::string> ids = {"start", "end", "a", "b", "c"};
  for (std::size_t i = 0; i < x.size(); ++i) {
    RouteNode n;
    n.id = ids[i];
    if (i >= 2) {
      n.value = static_cast<double>(i);  // a = 2, b = 3, c = 4
      n.service_s = 5;
      n.service_energy_wh = 2;
      n.storage_bytes = 100;
    }
    p.nodes.push_back(n);
  }
  const std::size_t n = x.size();
  p.travel_s.resize(n * n);
  p.travel_energy_wh.resize(n * n);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b) {
      p.travel_s[a * n + b] = std::abs(x[a] - x[b]);
      p.travel_energy_wh[a * n + b] = 0.5 * std::abs(x[a] - x[b]);
    }
  }
  p.start_time_s = 100;
  p.nodes[kRouteEndNode].window_close_s = 1000;
  return p;
}

bool Mentions(const Result<RouteSolution>& r, const std::string& text) {
  return !r && r.error().message.find(text) != std::string::npos;
}

TEST(EvaluateRoute, ComputesTimesValueAndResourcesByForwardPass) {
  RouteProblem p = LineProblem();
  p.nodes[3].window_open_s = 130;  // b opens late: the vehicle waits
  const auto r = EvaluateRoute(p, {2, 3, 4});
  ASSERT_TRUE(r) << r.error().message;
  // a: arrive 110, serve 110-115; b: arrive 125, wait to 130, serve 130-135; c: 145-150; end 160.
  ASSERT_EQ(r->service_start_s.size(), 3u);
  EXPECT_DOUBLE_EQ(r->service_start_s[0], 110);
  EXPECT_DOUBLE_EQ(r->service_start_s[1], 130);
  EXPECT_DOUBLE_EQ(r->service_start_s[2], 145);
  EXPECT_DOUBLE_EQ(r->end_time_s, 160);
  EXPECT_DOUBLE_EQ(r->value, 9);
  EXPECT_DOUBLE_EQ(r->energy_wh, 0.5 * 40 + 3 * 2);
  EXPECT_DOUBLE_EQ(r->storage_bytes, 300);
}

TEST(EvaluateRoute, EmptyRouteGoesStraightToTheEndDepot) {
  const auto r = EvaluateRoute(LineProblem(), {});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_DOUBLE_EQ(r->end_time_s, 140);
  EXPECT_DOUBLE_EQ(r->value, 0);
}

TEST(EvaluateRoute, RejectsAMissedTimeWindowNamingTheGoal) {
  RouteProblem p = LineProblem();
  p.nodes[4].window_close_s = 135;  // in order a, b, c, c starts at 140; alone, at 130
  const auto r = EvaluateRoute(p, {2, 3, 4});
  EXPECT_TRUE(Mentions(r, "'c'")) << (r ? "" : r.error().message);
  EXPECT_TRUE(Mentions(r, "time window"));
  EXPECT_TRUE(EvaluateRoute(p, {4}));
}

TEST(EvaluateRoute, RejectsArrivalAfterTheDeadline) {
  RouteProblem p = LineProblem();
  p.nodes[kRouteEndNode].window_close_s = 150;
  const auto r = EvaluateRoute(p, {2, 3, 4});
  EXPECT_TRUE(Mentions(r, "deadline"));
  EXPECT_TRUE(Mentions(r, "'end'"));
  EXPECT_TRUE(EvaluateRoute(p, {2}));
}

TEST(EvaluateRoute, RejectsEnergyOverTheBudgetNamingTheGoal) {
  RouteProblem p = LineProblem();
  p.energy_budget_wh = 20;  // a: 5 + 2, b: +5 +2 = 14, c: +5 +2 = 21 > 20
  const auto r = EvaluateRoute(p, {2, 3, 4});
  EXPECT_TRUE(Mentions(r, "energy"));
  EXPECT_TRUE(Mentions(r, "'c'"));
}

TEST(EvaluateRoute, RejectsTheFinalLegOverTheEnergyBudget) {
  RouteProblem p = LineProblem();
  p.energy_budget_wh = 25;  // 21 on reaching c, 26 on reaching the end depot
  const auto r = EvaluateRoute(p, {2, 3, 4});
  EXPECT_TRUE(Mentions(r, "energy"));
  EXPECT_TRUE(Mentions(r, "end depot"));
}

TEST(EvaluateRoute, RejectsStorageOverTheBudgetNamingTheGoal) {
  RouteProblem p = LineProblem();
  p.storage_budget_bytes = 250;
  const auto r = EvaluateRoute(p, {2, 3, 4});
  EXPECT_TRUE(Mentions(r, "storage"));
  EXPECT_TRUE(Mentions(r, "'c'"));
  EXPECT_TRUE(EvaluateRoute(p, {2, 4}));
}

TEST(EvaluateRoute, RejectsARouteThatBreaksTheFixedPrefix) {
  RouteProblem p = LineProblem();
  p.fixed_prefix = {3};
  const auto wrong_first = EvaluateRoute(p, {2, 3});
  EXPECT_TRUE(Mentions(wrong_first, "fixed prefix"));
  EXPECT_TRUE(Mentions(wrong_first, "'a'"));
  EXPECT_TRUE(Mentions(EvaluateRoute(p, {}), "fixed prefix"));
  EXPECT_TRUE(EvaluateRoute(p, {3, 2}));  // backtracking is allowed, just slow
}

TEST(EvaluateRoute, RejectsARepeatedGoal) {
  const auto r = EvaluateRoute(LineProblem(), {2, 3, 2});
  EXPECT_TRUE(Mentions(r, "twice"));
  EXPECT_TRUE(Mentions(r, "'a'"));
}

TEST(EvaluateRoute, RejectsDepotsAndOutOfRangeIndices) {
  EXPECT_TRUE(Mentions(EvaluateRoute(LineProblem(), {0}), "not a goal"));
  EXPECT_TRUE(Mentions(EvaluateRoute(LineProblem(), {1}), "not a goal"));
  EXPECT_TRUE(Mentions(EvaluateRoute(LineProblem(), {2, 5}), "not a goal"));
  EXPECT_TRUE(Mentions(EvaluateRoute(LineProblem(), {-1}), "not a goal"));
}

TEST(RouteProblemValidate, AcceptsAWellFormedProblem) { EXPECT_TRUE(LineProblem().Validate()); }

TEST(RouteProblemValidate, RejectsBadShapesAndNumbers) {
  RouteProblem p = LineProblem();
  p.travel_s.pop_back();
  EXPECT_FALSE(p.Validate());

  p = LineProblem();
  p.travel_s[7] = std::nan("");
  auto s = p.Validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("travel_s[1][2]"), std::string::npos) << s.error().message;

  p = LineProblem();
  p.nodes[3].service_s = -1;
  s = p.Validate();
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("'b'"), std::string::npos);
  EXPECT_NE(s.error().message.find("service_s"), std::string::npos);

  p = LineProblem();
  p.fixed_prefix = {2, 2};
  EXPECT_FALSE(p.Validate());
  p.fixed_prefix = {1};
  EXPECT_FALSE(p.Validate());
}

}  // namespace
}  // namespace aeroasis
