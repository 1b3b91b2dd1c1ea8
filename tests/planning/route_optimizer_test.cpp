#include "aeroasis/planning/route_optimizer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/planning/route_problem.hpp"

namespace aeroasis {
namespace {

// A seeded random mission: goals in a 1000 m square, asymmetric travel (an 8 m/s airspeed in a
// steady 2 m/s wind: ground speed depends on the heading, so A->B differs from B->A, but travel
// still obeys the triangle inequality), some time windows, energy and storage budgets that do not
// let every goal in.
RouteProblem RandomProblem(std::uint64_t seed, int goals) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RouteProblem p;
  std::vector<double> x = {500, 500};
  std::vector<double> y = {500, 500};
  RouteNode depot;
  depot.id = "start";
  p.nodes.push_back(depot);
  depot.id = "end";
  depot.window_close_s = 900 + 1500 * unit(rng);
  p.nodes.push_back(depot);
  for (int g = 0; g < goals; ++g) {
    RouteNode n;
    n.id = "g" + std::to_string(g);
    n.value = 1 + std::floor(9 * unit(rng));
    n.service_s = 10 + 50 * unit(rng);
    if (unit(rng) < 0.5) {
      n.window_open_s = 1500 * unit(rng);
      n.window_close_s = n.window_open_s + 100 + 400 * unit(rng);
    }
    n.service_energy_wh = 0.5 * unit(rng);
    n.storage_bytes = 1e6 * (0.5 + unit(rng));
    p.nodes.push_back(n);
    x.push_back(1000 * unit(rng));
    y.push_back(1000 * unit(rng));
  }
  const std::size_t n = x.size();
  p.travel_s.assign(n * n, 0.0);
  p.travel_energy_wh.assign(n * n, 0.0);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b) {
      const double d = std::hypot(x[a] - x[b], y[a] - y[b]);
      if (d == 0) continue;
      const double ux = (x[b] - x[a]) / d;
      const double uy = (y[b] - y[a]) / d;
      const double wind_x = 2.0;
      const double wind_y = 0.5;
      const double cross = wind_x * uy - wind_y * ux;
      const double ground_mps = wind_x * ux + wind_y * uy + std::sqrt(64.0 - cross * cross);
      p.travel_s[a * n + b] = d / ground_mps;
      p.travel_energy_wh[a * n + b] = p.travel_s[a * n + b] * 0.1;
    }
  }
  p.energy_budget_wh = 60 + 100 * unit(rng);
  p.storage_budget_bytes = 1e6 * goals * 0.4;
  return p;
}

// All goals at one spot 10 s from the depot, no travel between them: which goals fit is a pure
// knapsack on service time, so the expected plan is known.
RouteProblem ClusterProblem(const std::vector<double>& values, double deadline_s) {
  RouteProblem p;
  RouteNode depot;
  depot.id = "start";
  p.nodes.push_back(depot);
  depot.id = "end";
  depot.window_close_s = deadline_s;
  p.nodes.push_back(depot);
  for (std::size_t g = 0; g < values.size(); ++g) {
    RouteNode n;
    n.id = "g" + std::to_string(g);
    n.value = values[g];
    n.service_s = 10;
    p.nodes.push_back(n);
  }
  const std::size_t n = p.nodes.size();
  p.travel_s.assign(n * n, 0.0);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b) {
      const bool a_depot = a < 2;
      const bool b_depot = b < 2;
      if (a_depot != b_depot) p.travel_s[a * n + b] = 10;
    }
  }
  return p;
}

RouteOptimizerOptions Budgeted(int iterations, std::uint64_t seed = 1) {
  RouteOptimizerOptions o;
  o.max_iterations = iterations;
  o.time_limit_s = 30;  // the iteration budget, not the clock, stops these runs
  o.seed = seed;
  return o;
}

// Exhaustive search over every ordered subset, for small problems. A route that breaks a
// constraint cannot be extended into a feasible one (service only starts later and resources only
// grow as a route gets longer, with travel obeying the triangle inequality), so the search prunes
// there.
double BruteForceBest(const RouteProblem& p) {
  const int n = p.size();
  std::vector<int> route;
  std::vector<bool> used(static_cast<std::size_t>(n), false);
  double best = 0;
  std::function<void()> extend = [&] {
    for (int v = kRouteFirstGoalNode; v < n; ++v) {
      if (used[static_cast<std::size_t>(v)]) continue;
      route.push_back(v);
      if (auto r = EvaluateRoute(p, route)) {
        best = std::max(best, r->value);
        used[static_cast<std::size_t>(v)] = true;
        extend();
        used[static_cast<std::size_t>(v)] = false;
      }
      route.pop_back();
    }
  };
  extend();
  return best;
}

TEST(OptimizeRoute, EveryPlanPassesTheIndependentFeasibilityCheck) {
  for (std::uint64_t seed = 1; seed <= 25; ++seed) {
    RouteProblem p = RandomProblem(seed, 10 + static_cast<int>(seed % 4) * 10);
    if (seed % 3 == 0) p.fixed_prefix = {2 + static_cast<int>(seed % 5)};
    const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(150, seed));
    if (s.termination_type == RouteTermination::kInfeasiblePrefix) continue;
    ASSERT_NE(s.termination_type, RouteTermination::kInvalidInput) << s.termination;
    ASSERT_TRUE(EvaluateRoute(p, s.best.visits)) << "seed " << seed;
    // The returned plan checked here from the problem's numbers alone (the optimizer's summary
    // already went through EvaluateRoute, so comparing the two would compare it with itself):
    // each goal once, the fixed prefix first, service inside each window after the travel, the
    // end depot by its deadline, the value the sum of the goals served.
    ASSERT_EQ(s.best.service_start_s.size(), s.best.visits.size());
    std::set<int> seen;
    double value = 0;
    double t = p.start_time_s;
    int at = kRouteStartNode;
    for (std::size_t i = 0; i < s.best.visits.size(); ++i) {
      const int v = s.best.visits[i];
      ASSERT_GE(v, kRouteFirstGoalNode);
      ASSERT_LT(v, p.size());
      EXPECT_TRUE(seen.insert(v).second) << "seed " << seed << ": goal " << v << " twice";
      if (i < p.fixed_prefix.size()) {
        EXPECT_EQ(v, p.fixed_prefix[i]) << "seed " << seed;
      }
      const RouteNode& n = p.nodes[static_cast<std::size_t>(v)];
      t = std::max(t + p.TravelS(at, v), n.window_open_s);
      EXPECT_NEAR(s.best.service_start_s[i], t, 1e-6) << "seed " << seed << " visit " << i;
      EXPECT_LE(t, n.window_close_s + kRouteTolerance) << "seed " << seed << " visit " << i;
      t += n.service_s;
      value += n.value;
      at = v;
    }
    EXPECT_LE(t + p.TravelS(at, kRouteEndNode), p.deadline_s() + kRouteTolerance)
        << "seed " << seed;
    EXPECT_NEAR(s.best.value, value, 1e-9) << "seed " << seed;
    EXPECT_GT(s.best.value, 0) << "seed " << seed;
  }
}

TEST(OptimizeRoute, FindsTheOptimumOfSmallProblemsFoundByExhaustiveSearch) {
  for (std::uint64_t seed = 100; seed < 106; ++seed) {
    const RouteProblem p = RandomProblem(seed, 7);
    const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(300, seed));
    EXPECT_DOUBLE_EQ(s.best.value, BruteForceBest(p)) << "seed " << seed;
  }
}

TEST(OptimizeRoute, KeepsTheFixedPrefixFirstAndInOrder) {
  RouteProblem p = RandomProblem(7, 30);
  p.nodes[kRouteEndNode].window_close_s = 4000;
  p.energy_budget_wh = 1e9;
  // Two low-value goals committed in an order the optimizer would not choose.
  for (int v : {5, 9}) {
    p.nodes[static_cast<std::size_t>(v)].value = 1;
    p.nodes[static_cast<std::size_t>(v)].window_open_s = 0;
    p.nodes[static_cast<std::size_t>(v)].window_close_s = INFINITY;
  }
  p.fixed_prefix = {9, 5};
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(200));
  ASSERT_GE(s.best.visits.size(), 2u);
  EXPECT_EQ(s.best.visits[0], 9);
  EXPECT_EQ(s.best.visits[1], 5);
  EXPECT_TRUE(EvaluateRoute(p, s.best.visits));
  EXPECT_GT(s.best.visits.size(), 2u);  // and it plans more after them
}

TEST(OptimizeRoute, ReportsACommittedPrefixThatCannotBeFlown) {
  RouteProblem p = ClusterProblem({5, 5, 5}, 35);  // one goal fits, two do not
  p.fixed_prefix = {2, 3};
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(50));
  EXPECT_EQ(s.termination_type, RouteTermination::kInfeasiblePrefix);
  EXPECT_EQ(s.best.visits, (std::vector<int>{2, 3}));
}

TEST(OptimizeRoute, WarmStartAfterLosingBudgetShedsTheLowestValueGoal) {
  const std::vector<double> values = {5, 9, 2, 7, 4};
  RouteProblem p = ClusterProblem(values, 70);  // 20 s of travel + 5 x 10 s: all fit
  const RouteOptimizerSummary all = OptimizeRoute(p, Budgeted(50));
  ASSERT_EQ(all.best.visits.size(), 5u);

  p.nodes[kRouteEndNode].window_close_s = 60;  // a headwind: one goal must go
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(50), &all.best);
  ASSERT_EQ(s.shed_by_repair, (std::vector<int>{4}));  // node 4 holds the value 2
  EXPECT_EQ(s.best.visits.size(), 4u);
  EXPECT_DOUBLE_EQ(s.best.value, 5 + 9 + 7 + 4);
  EXPECT_EQ(std::count(s.best.visits.begin(), s.best.visits.end(), 4), 0);
  EXPECT_TRUE(EvaluateRoute(p, s.best.visits));
}

TEST(OptimizeRoute, AmongEqualValueGoalsRepairShedsTheOneThatAddsLeastCoverage) {
  // Three goals of equal value and data on a line: g0 and g1 a few seconds apart, g2 far off. Only
  // two fit the storage: the repair sheds one of the pair, never the one that covers new ground.
  RouteProblem p;
  RouteNode depot;
  depot.id = "start";
  p.nodes.push_back(depot);
  depot.id = "end";
  depot.window_close_s = 1e4;
  p.nodes.push_back(depot);
  const std::vector<double> east_s = {100, 105, 400};  // travel seconds from the start
  for (std::size_t g = 0; g < east_s.size(); ++g) {
    RouteNode n;
    n.id = "g" + std::to_string(g);
    n.value = 1;
    n.storage_bytes = 10;
    p.nodes.push_back(n);
  }
  const std::size_t n = p.nodes.size();
  const auto where = [&](std::size_t i) { return i < 2 ? 0.0 : east_s[i - 2]; };
  p.travel_s.assign(n * n, 0.0);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b) p.travel_s[a * n + b] = std::abs(where(a) - where(b));
  }
  p.storage_budget_bytes = 25;
  RouteSolution warm;
  warm.visits = {4, 3, 2};  // the far goal first: the order alone would shed it
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(50), &warm);
  ASSERT_EQ(s.shed_by_repair.size(), 1u);
  EXPECT_NE(s.shed_by_repair[0], 4);
  EXPECT_TRUE(EvaluateRoute(p, s.best.visits));
}

TEST(OptimizeRoute, WarmStartAfterGainingBudgetAddsAGoal) {
  RouteProblem p = ClusterProblem({5, 9, 2, 7, 4}, 60);
  const RouteOptimizerSummary before = OptimizeRoute(p, Budgeted(50));
  ASSERT_EQ(before.best.visits.size(), 4u);
  EXPECT_DOUBLE_EQ(before.best.value, 25);

  p.nodes[kRouteEndNode].window_close_s = 70;  // a tailwind: room for one more
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(0), &before.best);
  EXPECT_TRUE(s.shed_by_repair.empty());
  EXPECT_EQ(s.best.visits.size(), 5u);
  EXPECT_DOUBLE_EQ(s.best.value, 27);
}

TEST(OptimizeRoute, WarmStartIgnoresStaleIndicesAndRepairsAnInfeasiblePlan) {
  RouteProblem p = RandomProblem(11, 25);
  RouteSolution stale;
  stale.visits = {0, 3, 3, 99, -4, 1, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21};
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(100), &stale);
  ASSERT_NE(s.termination_type, RouteTermination::kInvalidInput);
  EXPECT_TRUE(EvaluateRoute(p, s.best.visits));
}

TEST(OptimizeRoute, IsDeterministicForASeedUnderAnIterationBudget) {
  const RouteProblem p = RandomProblem(3, 40);
  const RouteOptimizerSummary a = OptimizeRoute(p, Budgeted(300, 42));
  const RouteOptimizerSummary b = OptimizeRoute(p, Budgeted(300, 42));
  EXPECT_EQ(a.termination_type, b.termination_type);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.best.visits, b.best.visits);
  EXPECT_EQ(a.best.service_start_s, b.best.service_start_s);
}

TEST(OptimizeRoute, FliesTheCheapDirectionOfAsymmetricTravel) {
  // Two goals; with the wind, start -> a -> b -> end takes 30 s, against it 120 s.
  RouteProblem p;
  for (const char* id : {"start", "end", "a", "b"}) {
    RouteNode n;
    n.id = id;
    n.value = 1;
    p.nodes.push_back(n);
  }
  p.nodes[kRouteEndNode].window_close_s = 50;
  p.travel_s = {
      // to: start end  a   b
      0,  0,  10, 40,  // from start
      0,  0,  40, 40,  // from end
      40, 40, 0,  10,  // from a
      40, 10, 40, 0,   // from b
  };
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(20));
  EXPECT_EQ(s.best.visits, (std::vector<int>{2, 3}));
  EXPECT_DOUBLE_EQ(s.best.end_time_s, 30);
}

TEST(OptimizeRoute, StopsAsSoonAsEveryReachableGoalIsPlanned) {
  const RouteProblem p = ClusterProblem({1, 2, 3}, 1000);
  const RouteOptimizerSummary s = OptimizeRoute(p, Budgeted(100000));
  EXPECT_EQ(s.termination_type, RouteTermination::kUpperBoundReached);
  EXPECT_EQ(s.best.visits.size(), 3u);
}

TEST(OptimizeRoute, StopsOnStagnationWhenAsked) {
  const RouteProblem p = RandomProblem(5, 40);
  RouteOptimizerOptions o = Budgeted(100000);
  o.max_stagnant_iterations = 20;
  const RouteOptimizerSummary s = OptimizeRoute(p, o);
  EXPECT_EQ(s.termination_type, RouteTermination::kStagnation);
  EXPECT_LT(s.iterations, 100000);
}

TEST(OptimizeRoute, RejectsInvalidOptionsAndProblems) {
  RouteOptimizerOptions o;
  o.time_limit_s = 0;
  EXPECT_FALSE(o.Validate());
  RouteOptimizerSummary s = OptimizeRoute(ClusterProblem({1}, 100), o);
  EXPECT_EQ(s.termination_type, RouteTermination::kInvalidInput);
  EXPECT_NE(s.termination.find("time_limit_s"), std::string::npos) << s.termination;

  RouteProblem bad = ClusterProblem({1}, 100);
  bad.travel_s.resize(2);
  s = OptimizeRoute(bad, RouteOptimizerOptions{});
  EXPECT_EQ(s.termination_type, RouteTermination::kInvalidInput);
  EXPECT_TRUE(s.best.visits.empty());
}

}  // namespace
}  // namespace aeroasis
