#pragma once
// A mission scenario: the world it is flown in (sim's ScenarioWorld: terrain, wind, the vehicle,
// its cameras and sensors) and what the onboard autonomy is asked to do there: for how long, at
// what navigation-frame cadence, the scripted route (`sim`) or the mission (`fly`). One file holds
// both; the world's fields are read by sim/, the rest here, and a key neither asks for is an
// unknown field. Plain data, validated at load; an error names the file and the field.
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "aeroasis/core/downlink_window.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/exec/scripted_route.hpp"
#include "aeroasis/sim/scenario_world.hpp"

namespace aeroasis {

// What the autonomous mission (`aeroasis fly`) is asked to do, beyond the world it flies in.
struct MissionSpec {
  // The ground goals, as the text of a goal file (`goals:` and its list): planning reads them, so
  // one parser serves goal files and scenarios and its errors name this scenario's fields.
  std::string goals_yaml;
  // Uplink times of the ground goals by id (absent: known at the start).
  std::vector<std::pair<std::string, double>> uplink_at_s;
  GeoPoint home;            // where the route ends (default: the origin)
  bool return_home = true;  // false: the route may end anywhere
  // The vehicle can land and power down when its charge reaches the reserve (a field aerobot;
  // not a Titan balloon): the last resort that keeps the reserve in winds stronger than planned.
  bool land_on_reserve = false;
  // [1, 1e5] m: at mission end the aerobot is this close to home (or to its end-of-mission hold).
  double home_tolerance_m = 100;
  double energy_reserve_fraction = 0.15;  // of battery capacity, never crossed by a plan
  double airspeed_mps = 0;                // commanded on traverses; 0: the vehicle's cruise
  double storage_capacity_bytes = 2e9;
  double planner_interval_s = 10;  // between planner steps (updates trigger one sooner)
  double science_interval_s = 30;  // between science-camera survey frames on traverses
  double science_start_s = 0;      // survey imaging begins (goal images are analysed from t=0)
  int max_onboard_requests = 5;    // opportunistic requests onboard analysis may raise
  // A low-altitude survey descends this far below the start altitude over its site.
  double survey_descent_m = 0;
  std::vector<DownlinkWindow> downlink;
  // The signatures onboard analysis matches against: an embedded name or a file path.
  std::string signatures = "";
};

// The accepted mission length (duration_s), for the scenario file and the --duration options.
inline constexpr double kMinMissionDurationS = 1;
inline constexpr double kMaxMissionDurationS = 1e7;

struct Scenario : ScenarioWorld {
  double duration_s = 1800;
  double nav_frame_interval_s = 2.0;    // the navigation camera's cadence, whatever the plan
  std::vector<ScriptedActivity> route;  // flown by `sim` (exec/scripted_route.hpp)
  MissionSpec mission;                  // flown by `fly`
};

// Loads a scenario file, or the embedded scenario of that name (mission/scenarios/*.yaml) when
// `name_or_path` names one.
Result<Scenario> LoadScenario(const std::string& name_or_path);
Result<Scenario> ParseScenario(std::string_view yaml_text, const std::string& source_name);
std::vector<std::string> EmbeddedScenarioNames();

}  // namespace aeroasis
