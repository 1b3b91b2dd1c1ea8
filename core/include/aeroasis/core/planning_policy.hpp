#pragma once
// The planning policies by name: the mission flies one (mission/planning_policy.hpp makes its
// strategy), a campaign flies every one per seed and reports them under these names.
#include <array>
#include <string_view>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

enum class PlanningPolicy {
  kContinuous,  // replans on every update with the navigation filter's wind (the onboard system)
  kStatic,      // one plan at the start with the forecast wind, flown open-loop
  kOracle,      // replans like the continuous planner, with the true future wind (clairvoyant)
};

// In report order: a campaign's ratios compare the first with the others.
inline constexpr std::array<PlanningPolicy, 3> kPlanningPolicies = {
    PlanningPolicy::kContinuous, PlanningPolicy::kStatic, PlanningPolicy::kOracle};

constexpr const char* PlanningPolicyName(PlanningPolicy policy) {
  switch (policy) {
    case PlanningPolicy::kContinuous:
      return "continuous";
    case PlanningPolicy::kStatic:
      return "static";
    case PlanningPolicy::kOracle:
      return "oracle";
  }
  return "";  // not reached: every policy is named above
}

// Error: "policy: expected continuous, static or oracle, got 'NAME'".
Result<PlanningPolicy> PlanningPolicyNamed(std::string_view name);

}  // namespace aeroasis
