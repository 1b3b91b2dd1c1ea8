#include "aeroasis/planning/goal.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/core/read_file.hpp"

namespace aeroasis {

const char* GoalOriginName(GoalOrigin origin) {
  return origin == GoalOrigin::kGround ? "ground" : "onboard";
}

const char* ObservationKindName(ObservationKind kind) {
  switch (kind) {
    case ObservationKind::kImage:
      return "image";
    case ObservationKind::kLowAltitudeSurvey:
      return "survey";
    case ObservationKind::kSondeDrop:
      return "sonde";
  }
  return "unknown";
}

Status ObservationGoal::Validate(const std::string& source) const {
  const auto bad = [&](const char* field, const std::string& expected, double got) {
    return Fail(
        fmt::format("{}: goal '{}': {}: expected {}, got {}", source, id, field, expected, got));
  };
  if (id.empty()) return Fail(fmt::format("{}: goal: id: expected a non-empty id", source));
  if (!IsValidLatLon(target.lat_deg, target.lon_deg)) {
    return bad("lat_deg/lon_deg", "a latitude in [-90, 90] and longitude in [-180, 180]",
               target.lat_deg);
  }
  if (!std::isfinite(priority) || priority <= 0) return bad("priority", "a number > 0", priority);
  if (!std::isfinite(tolerance_m) || tolerance_m <= 0)
    return bad("tolerance_m", "> 0", tolerance_m);
  if (!std::isfinite(duration_s) || duration_s < 0) return bad("duration_s", ">= 0", duration_s);
  if (!std::isfinite(energy_wh) || energy_wh < 0) return bad("energy_wh", ">= 0", energy_wh);
  if (!std::isfinite(storage_bytes) || storage_bytes < 0) {
    return bad("storage_bytes", ">= 0", storage_bytes);
  }
  if (window_open_s && window_close_s && *window_close_s < *window_open_s) {
    return bad("window_close_s", fmt::format(">= window_open_s ({})", *window_open_s),
               *window_close_s);
  }
  return Ok();
}

Result<std::vector<ObservationGoal>> ParseGoalFile(std::string_view yaml_text,
                                                   const std::string& source_name) {
  auto doc = ConfigDocument::Parse(yaml_text, source_name);
  if (!doc) return tl::unexpected(doc.error());
  std::vector<ObservationGoal> goals;
  std::set<std::string> ids;
  for (const ConfigNode& n : doc->Root().List("goals", true)) {
    ObservationGoal g;
    g.id = n.String("id");
    if (!g.id.empty() && !ids.insert(g.id).second)
      n.Reject("id", "a unique id", "'" + g.id + "' again");
    g.target = ReadGeoPoint(n, 0.0);
    g.priority = n.Number("priority", 1e-9, 1e9);
    g.tolerance_m = n.Number("tolerance_m", 0.1, 1e6, 30.0);
    const std::string kind = n.Choice("kind", {"image", "survey", "sonde"}, "image");
    g.kind = kind == "survey"  ? ObservationKind::kLowAltitudeSurvey
             : kind == "sonde" ? ObservationKind::kSondeDrop
                               : ObservationKind::kImage;
    g.duration_s = n.Number("duration_s", 0, 1e7, 0.0);
    g.window_open_s = n.OptionalNumber("window_open_s", 0, 1e9);
    g.window_close_s = n.OptionalNumber("window_close_s", 0, 1e9);
    if (g.window_open_s && g.window_close_s && *g.window_close_s < *g.window_open_s) {
      n.Reject("window_close_s", "a time >= window_open_s", fmt::format("{}", *g.window_close_s));
    }
    g.energy_wh = n.Number("energy_wh", 0, 1e6, 0.0);
    g.storage_bytes = n.Number("storage_mb", 0, 1e7, 0.0) * 1e6;
    const std::string origin = n.Choice("origin", {"ground", "onboard"}, "ground");
    g.origin = origin == "onboard" ? GoalOrigin::kOnboard : GoalOrigin::kGround;
    goals.push_back(std::move(g));
  }
  if (auto status = doc->Finish(); !status) return tl::unexpected(status.error());
  return goals;
}

Result<std::vector<ObservationGoal>> LoadGoalFile(const std::string& path) {
  auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  return ParseGoalFile(*text, path);
}

Result<std::vector<GoalWithdrawal>> ParseGoalWithdrawals(std::string_view yaml_text,
                                                         const std::string& source_name) {
  auto doc = ConfigDocument::Parse(yaml_text, source_name);
  if (!doc) return tl::unexpected(doc.error());
  std::vector<GoalWithdrawal> withdrawals;
  std::set<std::string> ids;
  for (const ConfigNode& n : doc->Root().List("withdraw", true)) {
    GoalWithdrawal w;
    w.goal_id = n.String("id");
    if (!w.goal_id.empty() && !ids.insert(w.goal_id).second) {
      n.Reject("id", "a unique id", "'" + w.goal_id + "' again");
    }
    w.reason = n.String("reason");
    withdrawals.push_back(std::move(w));
  }
  if (auto status = doc->Finish(); !status) return tl::unexpected(status.error());
  if (withdrawals.empty()) {
    return Fail(fmt::format("{}: withdraw: expected at least one goal, got none", source_name));
  }
  return withdrawals;
}

}  // namespace aeroasis
