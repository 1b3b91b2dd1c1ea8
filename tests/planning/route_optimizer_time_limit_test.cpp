// The optimizer's time limit covers the construction of the first plan too (a 5,000-goal
// `plan --time-limit 2` took 40 s, all of it building the initial route).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "aeroasis/planning/route_optimizer.hpp"
#include "aeroasis/planning/route_problem.hpp"

namespace aeroasis {
namespace {

// An orienteering problem as the benchmark files pose it: goals spread over a square, Euclidean
// travel, a deadline that lets about half of them in; large enough that filling the first route
// greedily takes far longer than the limit below on any machine.
RouteProblem LargeProblem(int goals) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  RouteProblem p;
  std::vector<double> x = {500, 500};
  std::vector<double> y = {500, 500};
  RouteNode depot;
  depot.id = "start";
  p.nodes.push_back(depot);
  depot.id = "end";
  depot.window_close_s = 20000;
  p.nodes.push_back(depot);
  for (int g = 0; g < goals; ++g) {
    RouteNode n;
    n.id = "g" + std::to_string(g);
    n.value = 1 + std::floor(9 * unit(rng));
    p.nodes.push_back(n);
    x.push_back(1000 * unit(rng));
    y.push_back(1000 * unit(rng));
  }
  const std::size_t n = x.size();
  p.travel_s.assign(n * n, 0.0);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = 0; b < n; ++b)
      p.travel_s[a * n + b] = std::hypot(x[a] - x[b], y[a] - y[b]);
  }
  return p;
}

TEST(RouteOptimizerTimeLimit, StopsBuildingTheFirstPlanWhenTheLimitRunsOut) {
  const RouteProblem problem = LargeProblem(2000);
  RouteOptimizerOptions cut;
  cut.time_limit_s = 0.005;
  const RouteOptimizerSummary limited = OptimizeRoute(problem, cut);
  EXPECT_EQ(limited.termination_type, RouteTermination::kTimeLimit) << limited.termination;
  EXPECT_EQ(limited.iterations, 0);
  EXPECT_NE(limited.termination.find("while the initial plan was being built"), std::string::npos)
      << limited.termination;
  // What comes back is still a plan that the independent evaluator accepts.
  auto checked = EvaluateRoute(problem, limited.best.visits);
  EXPECT_TRUE(checked) << checked.error().message;

  // The same construction left to finish (no iterations after it) serves more goals: the limited
  // run really stopped part-way instead of running over its limit.
  RouteOptimizerOptions whole;
  whole.time_limit_s = 1e6;
  whole.max_iterations = 0;
  const RouteOptimizerSummary full = OptimizeRoute(problem, whole);
  EXPECT_EQ(full.termination_type, RouteTermination::kIterationLimit) << full.termination;
  EXPECT_LT(limited.best.visits.size(), full.best.visits.size());
}

}  // namespace
}  // namespace aeroasis
