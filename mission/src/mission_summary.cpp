#include <fmt/format.h>

#include <cmath>

#include "aeroasis/core/json_fields.hpp"
#include "aeroasis/mission/mission.hpp"

namespace aeroasis {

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
  nlohmann::json requests = nlohmann::json::array();
  for (const OnboardRequestRecord& o : r.onboard_requests) {
    const ObservationRequest& q = o.request;
    requests.push_back({{"t", o.t},
                        {"signature", q.signature},
                        {"kind", SiteRequestKindName(q.kind)},
                        {"value", q.value},
                        {"lat_deg", q.location.lat_deg},
                        {"lon_deg", q.location.lon_deg},
                        {"alt_m", q.location.alt_m},
                        {"support", q.support},
                        {"extent_m", q.extent_m},
                        {"area_m2", q.area_m2}});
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
          {"downlinked_bytes", r.downlinked_bytes},
          {"onboard_requests", requests}};
}

Result<std::vector<OnboardRequestRecord>> OnboardRequestsFromSummary(const nlohmann::json& summary,
                                                                     const std::string& source) {
  if (!summary.is_object() || !summary.contains("onboard_requests") ||
      !summary["onboard_requests"].is_array()) {
    return Fail(fmt::format("{}: onboard_requests: expected a list", source));
  }
  std::vector<OnboardRequestRecord> out;
  const nlohmann::json& list = summary["onboard_requests"];
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string where = fmt::format("{}: onboard_requests[{}]", source, i);
    const nlohmann::json& j = list[i];
    if (!j.is_object()) return Fail(fmt::format("{}: expected an object", where));
    OnboardRequestRecord o;
    auto t = JsonFiniteField(j, "t", where + ".t");
    if (!t) return tl::unexpected(t.error());
    o.t = *t;
    if (!out.empty() && o.t < out.back().t)
      return Fail(fmt::format("{}.t: {} is before the request above it", where, o.t));
    ObservationRequest& q = o.request;
    auto signature = JsonStringField(j, "signature", where + ".signature");
    auto kind = JsonStringField(j, "kind", where + ".kind");
    if (!signature) return tl::unexpected(signature.error());
    if (!kind) return tl::unexpected(kind.error());
    q.signature = *signature;
    bool known = false;
    for (SiteRequestKind k : {SiteRequestKind::kCloseUpImage, SiteRequestKind::kLowAltitudeSurvey,
                              SiteRequestKind::kSondeDrop}) {
      if (*kind == SiteRequestKindName(k)) {
        q.kind = k;
        known = true;
      }
    }
    if (!known) return Fail(fmt::format("{}.kind: unknown request kind '{}'", where, *kind));
    double* numbers[] = {&q.value,          &q.location.lat_deg, &q.location.lon_deg,
                         &q.location.alt_m, &q.extent_m,         &q.area_m2};
    const char* keys[] = {"value", "lat_deg", "lon_deg", "alt_m", "extent_m", "area_m2"};
    for (std::size_t k = 0; k < std::size(keys); ++k) {
      auto v = JsonFiniteField(j, keys[k], where + "." + keys[k]);
      if (!v) return tl::unexpected(v.error());
      *numbers[k] = *v;
    }
    auto support = JsonFiniteField(j, "support", where + ".support");
    if (!support) return tl::unexpected(support.error());
    if (*support < 0 || *support != std::floor(*support) || *support > 1e9)
      return Fail(fmt::format("{}.support: expected a count, got {}", where, *support));
    q.support = static_cast<int>(*support);
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace aeroasis
