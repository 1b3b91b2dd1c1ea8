#pragma once
// An orienteering benchmark instance solved the way `aeroasis plan` reports it: the route
// optimized by the planner's own optimizer, then re-checked by the independent evaluator, and
// written as JSON:
//   {"instance": <file stem>, "score": S, "route": [point ids], "start_times": [service starts]}
#include <string>

#include "aeroasis/core/result.hpp"
#include "aeroasis/planning/orienteering_instance.hpp"
#include "aeroasis/planning/route_optimizer.hpp"

namespace aeroasis {

struct OrienteeringPlan {
  RouteOptimizerSummary optimizer;
  RouteSolution checked;  // the optimizer's best route as the evaluator sees it
  double score = 0;       // the route's value plus the instance's depot score
};

// Errors (naming the instance's path): the optimizer found the input invalid or its fixed prefix
// infeasible; the optimized route fails the feasibility check.
Result<OrienteeringPlan> SolveOrienteeringInstance(const OrienteeringInstance& instance,
                                                   const RouteOptimizerOptions& options);

std::string OrienteeringPlanJson(const OrienteeringInstance& instance,
                                 const OrienteeringPlan& plan);

}  // namespace aeroasis
