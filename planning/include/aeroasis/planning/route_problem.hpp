#pragma once
// The routing model the planner optimizes over: which observation goals to fly to, in which order,
// under time windows, a mission deadline and energy and storage budgets. It is the planner's own
// vocabulary (goals with a science value, service = the observation's duration) so the same engine
// serves the onboard planner and the orienteering benchmark adapter.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// Node indices with a fixed meaning in every RouteProblem.
inline constexpr int kRouteStartNode = 0;
inline constexpr int kRouteEndNode = 1;
inline constexpr int kRouteFirstGoalNode = 2;

// Slack allowed on every time, energy and storage comparison. Travel times are sums of rounded
// decimals (0.1 is not exact in binary), so an exact comparison would reject routes that meet a
// deadline exactly under the instance's own arithmetic.
inline constexpr double kRouteTolerance = 1e-6;

struct RouteNode {
  std::string id;            // the caller's name for the goal (observation id, benchmark point id)
  double value = 0;          // science value collected when the goal is served; >= 0
  double service_s = 0;      // duration of the observation at the node
  double window_open_s = 0;  // service may not start earlier (the vehicle waits)
  // Latest START of service. For the end depot: the route's deadline (latest arrival).
  double window_close_s = std::numeric_limits<double>::infinity();
  double service_energy_wh = 0;  // energy the observation itself uses
  double storage_bytes = 0;      // data the observation produces
};

// Index 0 is the start depot, index 1 the end depot (they may be the same place), 2.. are the
// candidate goals. The depots' value, service and resource fields are ignored: the route leaves the
// start depot at start_time_s, and it ends on arrival at the end depot, which must be no later than
// the end depot's window_close_s.
struct RouteProblem {
  std::vector<RouteNode> nodes;
  // Dense n*n row-major matrices, [from * n + to]. They may be asymmetric: with wind, A->B is not
  // B->A. Travel may violate the triangle inequality (a detour around weather can be faster).
  std::vector<double> travel_s;
  std::vector<double> travel_energy_wh;  // empty: travel uses no energy
  double start_time_s = 0;
  double energy_budget_wh = std::numeric_limits<double>::infinity();
  double storage_budget_bytes = std::numeric_limits<double>::infinity();
  // Goal nodes that must be visited first, in this order: activities already committed to the
  // executive, which the planner may not drop or reorder.
  std::vector<int> fixed_prefix;

  int size() const { return static_cast<int>(nodes.size()); }
  int goal_count() const { return size() - kRouteFirstGoalNode; }
  double TravelS(int from, int to) const {
    return travel_s[static_cast<std::size_t>(from) * nodes.size() + static_cast<std::size_t>(to)];
  }
  double TravelEnergyWh(int from, int to) const {
    return travel_energy_wh.empty()
               ? 0.0
               : travel_energy_wh[static_cast<std::size_t>(from) * nodes.size() +
                                  static_cast<std::size_t>(to)];
  }
  double deadline_s() const { return nodes[kRouteEndNode].window_close_s; }

  // Checks the shape and the numbers (sizes, finite non-negative travel and durations, no NaN,
  // valid fixed prefix). Problems assembled from outside data must pass this before optimizing.
  Status Validate() const;
};

struct RouteSolution {
  std::vector<int> visits;              // goal node indices in visit order, without the depots
  std::vector<double> service_start_s;  // service start of each visit (after any wait)
  double end_time_s = 0;                // arrival at the end depot
  double value = 0;
  double energy_wh = 0;  // travel (including the last leg to the end depot) plus service
  double storage_bytes = 0;
};

// An independent feasibility check and evaluator, deliberately a plain forward pass with no shared
// code with the optimizer: arrive, wait for the window to open, fail if service would start after
// the window closes, serve, travel on; reach the end depot by its deadline; energy and storage
// within budget; fixed prefix respected; no node twice; indices valid. The error names the visit
// position, the node id and the constraint.
Result<RouteSolution> EvaluateRoute(const RouteProblem& problem, const std::vector<int>& visits);

}  // namespace aeroasis
