#pragma once
// The optimization engine of the planner: picks which goals of an oversubscribed set to serve and
// in which order, maximizing the collected value under time windows, the deadline, the energy and
// storage budgets and the committed prefix. Large-neighbourhood search: each iteration removes a
// few visits (random, a consecutive stretch, the worst value per cost, or a spatial cluster),
// greedily re-inserts goals by value per cost with O(1) feasibility checks on latest start times
// (the "max shift" of Vansteenwegen et al. 2009), polishes travel with 2-opt, or-opt and swap moves
// over nearest-neighbour lists and swaps unvisited goals in for cheaper ones; simulated-annealing
// acceptance, returns to the best plan on stagnation, and keeps the best plan seen.
//
// It warm-starts from a previous plan; quick replanning uses temperature_fraction = 0 and small
// removal and stagnation limits. Its figures on the orienteering benchmark library and for
// replanning: bench/RESULTS.md (planning_orienteering, planning_replan).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/planning/route_problem.hpp"

namespace aeroasis {

struct RouteOptimizerOptions {
  // Destroy-and-repair iterations after the initial solution. This, not the time limit, is what
  // makes a run reproducible: stopped by iterations, the same seed gives the same plan.
  int max_iterations = 1'000'000;
  double time_limit_s = 1.0;  // wall-clock budget for the whole call, initial solution included
  // Stop after this many iterations without a better plan; 0 = never stop early for this reason.
  // The onboard planner uses it to return quickly after a small update.
  int max_stagnant_iterations = 0;
  std::uint64_t seed = 1;
  // Largest share of the free (not committed) visits one destroy step removes, and a hard cap.
  double max_removal_fraction = 0.6;
  int max_removed_visits = 30;
  // Simulated-annealing temperature, as a fraction of the best plan's value (a plan worse by that
  // much is accepted with probability 1/e). Constant, so the search never depends on the clock.
  // 0 = accept only plans at least as good as the current one (the right choice for quick
  // re-planning from a warm start).
  double temperature_fraction = 0.08;
  // A repaired candidate gets the travel local search and swap-in/out only when its value is
  // within this fraction of the current plan's (others are nearly always rejected).
  double local_search_value_fraction = 0.02;
  // The local search tries to join each goal only to its this many nearest goals (granular
  // neighbourhoods): near-linear passes on 1000-goal problems; larger = more thorough, slower.
  int neighbor_count = 25;
  // Go back to the best plan after this many iterations without improving it.
  int restart_stagnant_iterations = 2000;

  static const ParameterTable<RouteOptimizerOptions>& Parameters();
  Status Validate(std::string_view source = "route_optimizer") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// Why the optimizer stopped (closed set; `best` is meaningful in every case but kInvalidInput).
enum class RouteTermination {
  kIterationLimit,     // ran max_iterations: reproducible for the seed
  kTimeLimit,          // time_limit_s ran out: the plan depends on the machine's speed
  kStagnation,         // max_stagnant_iterations without a better plan
  kUpperBoundReached,  // every goal that fits into the committed route on its own is in the plan
  kInfeasiblePrefix,   // the committed prefix alone breaks a constraint; `best` is that prefix,
                       // evaluated without the check, so the caller can see what it costs
  kInvalidInput,       // problem or options failed Validate(); `best` is empty
};
const char* RouteTerminationName(RouteTermination termination);

struct RouteOptimizerSummary {
  RouteSolution best;
  int iterations = 0;
  double elapsed_s = 0;
  // When the returned plan was found (0: the initial plan, before any iteration): how much of the
  // budget the answer really needed.
  int best_iteration = 0;
  double best_elapsed_s = 0;
  RouteTermination termination_type = RouteTermination::kInvalidInput;
  std::string termination;  // the termination's name and details, for logs
  // Goals the warm start held that the repair removed to restore feasibility (node indices), in
  // removal order: the planner reports them as shed by the update.
  std::vector<int> shed_by_repair;
};

// Optimizes `problem`. With `warm_start`, starts from that plan's visits (node indices of this
// problem; unknown, duplicate and depot indices are dropped, the fixed prefix is put first),
// repairs it by removing the goals with the lowest value per cost until it is feasible, then
// improves it. Every returned plan passes EvaluateRoute except with kInfeasiblePrefix or
// kInvalidInput.
RouteOptimizerSummary OptimizeRoute(const RouteProblem& problem,
                                    const RouteOptimizerOptions& options,
                                    const RouteSolution* warm_start = nullptr);

}  // namespace aeroasis
