#include "aeroasis/core/planning_policy.hpp"

#include <fmt/format.h>

namespace aeroasis {

Result<PlanningPolicy> PlanningPolicyNamed(std::string_view name) {
  for (PlanningPolicy p : kPlanningPolicies) {
    if (name == PlanningPolicyName(p)) return p;
  }
  return Fail(fmt::format(
      "policy: expected {}, {} or {}, got '{}'", PlanningPolicyName(kPlanningPolicies[0]),
      PlanningPolicyName(kPlanningPolicies[1]), PlanningPolicyName(kPlanningPolicies[2]), name));
}

}  // namespace aeroasis
