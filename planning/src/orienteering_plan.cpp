#include "aeroasis/planning/orienteering_plan.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "aeroasis/core/json_text.hpp"

namespace aeroasis {

Result<OrienteeringPlan> SolveOrienteeringInstance(const OrienteeringInstance& instance,
                                                   const RouteOptimizerOptions& options) {
  OrienteeringPlan plan;
  plan.optimizer = OptimizeRoute(instance.problem, options);
  if (plan.optimizer.termination_type == RouteTermination::kInvalidInput ||
      plan.optimizer.termination_type == RouteTermination::kInfeasiblePrefix) {
    return Fail(fmt::format("{}: optimizer: {}", instance.path, plan.optimizer.termination));
  }
  // The plan leaves only after the independent evaluator agrees it is feasible.
  auto checked = EvaluateRoute(instance.problem, plan.optimizer.best.visits);
  if (!checked) {
    return Fail(fmt::format("{}: the optimized route fails the feasibility check: {}",
                            instance.path, checked.error().message));
  }
  plan.checked = std::move(*checked);
  plan.score = plan.checked.value + instance.depot_score;
  return plan;
}

std::string OrienteeringPlanJson(const OrienteeringInstance& instance,
                                 const OrienteeringPlan& plan) {
  nlohmann::json route = nlohmann::json::array();
  for (int node : plan.checked.visits) {
    route.push_back(instance.point_ids[static_cast<std::size_t>(node)]);
  }
  const nlohmann::json out = {
      {"instance", instance.name},
      {"score", plan.score},
      {"route", route},
      {"start_times", plan.checked.service_start_s},
  };
  return JsonText(out, 2) + "\n";
}

}  // namespace aeroasis
