#include "aeroasis/mission/scenario.hpp"

#include <fmt/format.h>

#include <filesystem>

#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/core/read_file.hpp"

namespace aeroasis {

// Defined in the generated EmbeddedScenarioTexts.cpp.
const std::vector<std::pair<std::string_view, std::string_view>>& EmbeddedScenarioTexts();

namespace {

ScriptedActivity ReadActivity(const ConfigNode& n) {
  ScriptedActivity a;
  a.id = n.String("id");
  const std::string kind = n.Choice("kind", {"traverse", "image", "station_keep", "altitude"});
  if (kind == "altitude") {
    a.kind = ScriptedActivity::Kind::kAltitudeChange;
    a.target.alt_m = n.Number("alt_m", -1000, 20000);
    return a;
  }
  a.target = ReadGeoPoint(n, 0.0);
  a.airspeed_mps = n.Number("airspeed_mps", 0, 100, 0.0);
  if (kind == "traverse") {
    a.kind = ScriptedActivity::Kind::kTraverse;
    a.tolerance_m = n.Number("tolerance_m", 0.1, 100000, 50.0);
  } else if (kind == "image") {
    a.kind = ScriptedActivity::Kind::kImage;
    a.tolerance_m = n.Number("tolerance_m", 0.1, 100000);
  } else {
    a.kind = ScriptedActivity::Kind::kStationKeep;
    a.radius_m = n.Number("radius_m", 1, 100000);
    a.duration_s = n.Number("duration_s", 0, 1e7);
  }
  return a;
}

MissionSpec ReadMission(const ConfigNode& root, const Scenario& s) {
  MissionSpec m;
  m.home = s.origin;
  m.home.alt_m = 0;
  m.goals_yaml = root.SubtreeYaml("goals").value_or("");
  const auto n = root.OptionalChild("mission");
  if (!n) return m;
  if (auto home = n->OptionalChild("home")) m.home = ReadGeoPoint(*home, 0.0);
  m.return_home = n->Bool("return_home", true);
  m.land_on_reserve = n->Bool("land_on_reserve", false);
  m.home_tolerance_m = n->Number("home_tolerance_m", 1, 1e5, m.home_tolerance_m);
  m.energy_reserve_fraction =
      n->Number("energy_reserve_fraction", 0, 0.9, m.energy_reserve_fraction);
  m.airspeed_mps = n->Number("airspeed_mps", 0, 100, 0.0);
  m.storage_capacity_bytes = n->Number("storage_capacity_mb", 1, 1e9, 2000) * 1e6;
  m.planner_interval_s = n->Number("planner_interval_s", 0.1, 3600, m.planner_interval_s);
  m.science_interval_s = n->Number("science_interval_s", 0, 86400, m.science_interval_s);
  m.science_start_s = n->Number("science_start_s", 0, 1e7, 0.0);
  m.max_onboard_requests =
      static_cast<int>(n->Integer("max_onboard_requests", 0, 1000, m.max_onboard_requests));
  m.survey_descent_m = n->Number("survey_descent_m", 0, 1e5, m.survey_descent_m);
  m.signatures = n->String("signatures", "");
  for (const ConfigNode& u : n->List("uplinks", false)) {
    m.uplink_at_s.emplace_back(u.String("goal"), u.Number("at_s", 0, s.duration_s));
  }
  for (const ConfigNode& d : n->List("downlink", false)) {
    DownlinkWindow pass;
    pass.start_s = d.Number("start_s", 0, 1e9);
    pass.end_s = d.Number("end_s", 0, 1e9);
    if (pass.end_s <= pass.start_s) {
      d.Reject("end_s", "a time after start_s", fmt::format("{}", pass.end_s));
    }
    pass.rate_bytes_per_s = d.Number("rate_kbps", 1e-3, 1e9) * 1000 / 8;
    m.downlink.push_back(pass);
  }
  return m;
}

}  // namespace

Result<Scenario> ParseScenario(std::string_view yaml_text, const std::string& source_name) {
  auto doc = ConfigDocument::Parse(yaml_text, source_name);
  if (!doc) return tl::unexpected(doc.error());
  const ConfigNode root = doc->Root();
  Scenario s;
  static_cast<ScenarioWorld&>(s) = ReadScenarioWorld(*doc);
  s.duration_s = root.Number("duration_s", kMinMissionDurationS, kMaxMissionDurationS);
  s.nav_frame_interval_s = root.Number("nav_frame_interval_s", 0.1, 3600, s.nav_frame_interval_s);
  for (const ConfigNode& item : root.List("route", false)) s.route.push_back(ReadActivity(item));
  s.mission = ReadMission(root, s);
  if (auto status = doc->Finish(); !status) return tl::unexpected(status.error());
  return s;
}

std::vector<std::string> EmbeddedScenarioNames() {
  std::vector<std::string> names;
  for (const auto& [name, text] : EmbeddedScenarioTexts()) names.emplace_back(name);
  return names;
}

Result<Scenario> LoadScenario(const std::string& name_or_path) {
  for (const auto& [name, text] : EmbeddedScenarioTexts()) {
    if (name == name_or_path) return ParseScenario(text, fmt::format("embedded:{}", name));
  }
  std::error_code ec;
  if (!std::filesystem::exists(name_or_path, ec)) {
    std::string known;
    for (const auto& n : EmbeddedScenarioNames()) known += (known.empty() ? "" : ", ") + n;
    return Fail(fmt::format("scenario '{}': not an embedded scenario ({}) nor a readable file",
                            name_or_path, known));
  }
  auto text = ReadWholeFile(name_or_path);  // a folder or an unreadable file says so
  if (!text) return tl::unexpected(text.error());
  return ParseScenario(*text, name_or_path);
}

}  // namespace aeroasis
