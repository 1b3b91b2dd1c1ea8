#pragma once
// One autonomous mission on the simulated aerobot: the whole onboard stack wired together (the
// topology, in F Prime's sense). The navigation camera feeds IBME and the navigation EKF, whose
// estimate -- never the simulator's truth -- is what the executive steers by and the planner plans
// from; the science camera feeds analysis, whose products go to the store and the downlink queue
// and whose site selections become onboard goals; the planner and executive fly the plan.
// `aeroasis fly` runs one; `aeroasis campaign` runs many, one per seed and policy.
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/analysis/site_selection.hpp"
#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/exec/executive.hpp"
#include "aeroasis/mission/events.hpp"
#include "aeroasis/mission/onboard_science.hpp"
#include "aeroasis/mission/planning_policy.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/mission/uplink_inbox.hpp"
#include "aeroasis/sim/simulated_aerobot.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// A site selection raised as an onboard goal at mission time t.
struct OnboardRequestRecord {
  MissionTime t = 0;
  ObservationRequest request;
};

// How the executive knows where it is.
enum class MissionNavigation {
  kOnboard,    // IBME and the navigation EKF over the navigation camera and the sensors
  kTelemetry,  // the telemetry alone: the GPS fix, else dead reckoning (a flight being recorded)
};

// Watches the flight from outside the onboard stack (`aeroasis sim` records it as a recorded
// flight). It sees the simulator's truth, which the onboard software never does. An error it
// returns ends the mission with that error.
class FlightObserver {
 public:
  virtual ~FlightObserver() = default;
  // Every navigation-camera frame, with the telemetry of its tick and the navigation solution the
  // executive steers by (none before the first fix).
  virtual Status OnNavigationFrame(const CapturedImage& image, const Telemetry& telemetry,
                                   const std::optional<NavigationEstimate>& navigation,
                                   const TrueVehicleState& truth) = 0;
  // Every image an activity took.
  virtual Status OnActivityImage(const CommittedActivity& activity, const CapturedImage& image,
                                 const TrueVehicleState& truth) = 0;
};

// Ranges, units and descriptions of the tunables and fault injections: Parameters()
// (mission_options.cpp).
struct MissionOptions {
  PlanningPolicy policy = PlanningPolicy::kContinuous;
  MissionNavigation navigation = MissionNavigation::kOnboard;
  // The scenario's scripted route (`route:`), committed at the start and flown as it is in place
  // of the planner's plans (`aeroasis sim`): the planner never steps and the scenario needs no
  // ground goals.
  bool fly_scripted_route = false;
  // Onboard science: survey frames, analysis, the product store and the onboard goals. Off: the
  // images activities take are the only science frames.
  bool onboard_science = true;
  // Sees every frame and the truth when set (sim's recorder); must outlive the call.
  FlightObserver* observer = nullptr;
  // Output folder (events.jsonl, summary.json, store/, report.html); empty: nothing is written
  // (a campaign run), and the result alone says what happened.
  std::string out_dir;
  bool realtime = false;  // pace the simulated clock to the wall clock
  bool progress = true;   // a progress line every tenth of the mission
  // Fault injection: a GPS outage of gps_outage_s starting at gps_outage_at_s (0: none).
  double gps_outage_at_s = 0;
  double gps_outage_s = 0;
  // Fault injection: the battery loses battery_loss_fraction of its capacity at battery_loss_at_s.
  double battery_loss_at_s = 0;
  double battery_loss_fraction = 0;
  // Fault injection: the cameras in failed_cameras give no frames from camera_failure_at_s for
  // camera_failure_s (infinity: for good; 0: none).
  double camera_failure_at_s = 0;
  double camera_failure_s = 0;
  std::vector<CameraId> failed_cameras = {CameraId::kNavigation, CameraId::kScience};
  // Fault injection: a gust of gust_speed_mps from gust_from_deg (none: the scenario wind's
  // direction) added to the wind from gust_at_s for gust_s (0: none).
  double gust_at_s = 0;
  double gust_s = 0;
  double gust_speed_mps = 20;
  std::optional<double> gust_from_deg;
  // Fault injection: from this mission time the product store is full (its capacity becomes
  // what it holds then). None: never.
  std::optional<double> storage_full_at_s;
  // The authenticated uplink (fly --uplink): signed messages arriving at their times; the sequence
  // window is kept in OUT/uplink_window.state unless the settings say where. None: no uplink.
  std::optional<UplinkSettings> uplink;
  // The onboard science stream of another run of the same seed (its MissionResult's
  // onboard_requests), raised at the same times in place of this run's own site selections: a
  // campaign gives every policy the continuous run's stream, so policies differ only in planning.
  // None: the mission's own analysis raises its onboard goals.
  std::optional<std::vector<OnboardRequestRecord>> onboard_request_stream;
  // Every event also goes here when set (tests: a MemoryEventSink); must outlive the call.
  EventSink* event_sink = nullptr;
  // The scenario's terrain, made already by MakeScenarioTerrain: the missions of a campaign fly
  // one scenario's ground, made once for all of them (about 1.3 s of CPU a mission). None: the
  // mission makes it.
  std::shared_ptr<const Terrain> terrain;

  // Onboard goals made from site selections. Even a certain, most valuable site ranks below the
  // ground's goals (priority 10 in the scenarios).
  double onboard_priority_per_value = 6;
  double onboard_goal_storage_bytes = 3e6;
  double onboard_survey_duration_s = 60;
  double onboard_tolerance_extent_fraction = 0.5;
  double onboard_min_tolerance_m = 30;
  double onboard_max_tolerance_m = 150;
  // A capture this much before (after) its first predicted arrival counts as early (late).
  double arrival_surprise_s = 30;
  // Onboard analysis runs beside the flight loop; its results are used this long (mission time)
  // after a capture, whatever the speed of the machine: on a flight computer far slower than one
  // core here, the analysis of a frame takes seconds.
  double science_latency_s = 30;
  ExecutiveOptions executive;
  OnboardScienceOptions science;

  static const ParameterTable<MissionOptions>& Parameters();
  Status Validate(std::string_view source = "mission") const;
  // This struct's values, then the executive's and the onboard science's.
  std::string Describe() const;
};

// Every tunable a mission of `scenario` flies with, one struct a line: these options (with the
// executive's and the onboard science's) and the planner's options RunMission makes from the
// scenario. What `fly` logs at its start.
std::string DescribeMissionOptions(const Scenario& scenario, const MissionOptions& options);

struct GoalOutcome {
  std::string id;
  std::string origin;  // "ground" | "onboard"
  std::string kind;
  std::string signature;  // onboard goals: what raised it
  double priority = 0;
  std::string state;
  std::optional<double> captured_at_s;
  std::optional<double> miss_distance_m;  // true horizontal miss at capture
};

struct MissionResult {
  std::string scenario;
  std::uint64_t seed = 0;
  std::string policy;
  double mission_s = 0;
  double wall_s = 0;
  double science_value = 0;  // sum of the priorities of the goals achieved
  int goals_achieved = 0;
  double energy_used_wh = 0;
  double min_battery_soc = 1;  // the lowest true state of charge of the flight
  double end_battery_soc = 1;  // the true state of charge at mission end
  double energy_reserve_fraction = 0;
  // 1 when the true state of charge went below the reserve, in safe mode or not, other than by
  // an injected loss itself; else 0.
  int reserve_violations = 0;
  bool safe_mode = false;
  std::string end_of_mission;  // "return-home" or "hold"
  // At mission end: the distance from mission.home (from the end-of-mission hold's point where
  // the scenario ends in a hold), and the tolerance it should be within.
  double end_distance_from_home_m = 0;
  double home_tolerance_m = 0;
  int max_goal_replan_flips = 0;  // the most times one goal went back from the plan to requested
  double idle_minutes_with_requested_goals = 0;  // empty plan while a goal was requested
  double distance_m = 0;
  double downlinked_bytes = 0;
  // Wall seconds by stage of the onboard loop (vehicle simulation and rendering count under the
  // stage that asked for them: a camera frame under navigation or science).
  std::map<std::string, double> wall_breakdown_s;
  std::vector<GoalOutcome> goals;
  std::vector<OnboardRequestRecord> onboard_requests;  // in the order raised
};

// summary.json: the result as `fly` writes it; onboard_requests included, so a later run can be
// given the stream (OnboardRequestsFromSummary).
nlohmann::json MissionSummaryJson(const MissionResult& result);
// The onboard_requests of a summary.json; errors name `source` and the field.
Result<std::vector<OnboardRequestRecord>> OnboardRequestsFromSummary(const nlohmann::json& summary,
                                                                     const std::string& source);

// Errors: the scenario's goals or signatures do not load, the output folder cannot be written.
// The scenario's simulated ground (its terrain spec, in its local frame), for MissionOptions::
// terrain. Errors name the scenario's source and the terrain field.
Result<std::shared_ptr<const Terrain>> MakeScenarioTerrain(const Scenario& scenario);

Result<MissionResult> RunMission(const Scenario& scenario, const MissionOptions& options);

}  // namespace aeroasis
