#include "mission_summary.hpp"

namespace aeroasis::apps {

nlohmann::json MissionSummaryJson(const MissionResult& r) {
  nlohmann::json goals = nlohmann::json::array();
  for (const GoalOutcome& g : r.goals) {
    nlohmann::json j = {{"id", g.id},
                        {"origin", g.origin},
                        {"kind", g.kind},
                        {"priority", g.priority},
                        {"state", g.state},
                        {"captured_at", nullptr},
                        {"miss_distance_m", nullptr}};
    if (g.captured_at_s) j["captured_at"] = *g.captured_at_s;
    if (g.miss_distance_m) j["miss_distance_m"] = *g.miss_distance_m;
    if (!g.signature.empty()) j["signature"] = g.signature;
    goals.push_back(j);
  }
  return {{"scenario", r.scenario},
          {"seed", r.seed},
          {"policy", r.policy},
          {"mission_s", r.mission_s},
          {"wall_s", r.wall_s},
          {"wall_breakdown_s", r.wall_breakdown_s},
          {"goals", goals},
          {"goals_achieved", r.goals_achieved},
          {"science_value", r.science_value},
          {"energy_used_wh", r.energy_used_wh},
          {"min_battery_soc", r.min_battery_soc},
          {"end_battery_soc", r.end_battery_soc},
          {"energy_reserve_fraction", r.energy_reserve_fraction},
          {"reserve_violations", r.reserve_violations},
          {"safe_mode", r.safe_mode},
          {"end_of_mission", r.end_of_mission},
          {"end_distance_from_home_m", r.end_distance_from_home_m},
          {"home_tolerance_m", r.home_tolerance_m},
          {"max_goal_replan_flips", r.max_goal_replan_flips},
          {"idle_minutes_with_requested_goals", r.idle_minutes_with_requested_goals},
          {"distance_m", r.distance_m},
          {"downlinked_bytes", r.downlinked_bytes}};
}

}  // namespace aeroasis::apps
