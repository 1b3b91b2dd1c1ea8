#pragma once
// The plain messages between the planner and the executive. The planner commits activities and
// asks for rescinds; the executive answers with activity status, rescind replies and vehicle
// state. Nothing else crosses between them, so either side can be tested alone.
#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <variant>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/vehicle/image.hpp"
#include "aeroasis/vehicle/telemetry.hpp"

namespace aeroasis {

using ActivityId = std::string;

enum class ActivityKind {
  kTraverse,        // fly to target; done within tolerance_m of it
  kImage,           // fly to target; capture when within tolerance_m, at the closest approach
  kStationKeep,     // hold within radius_m of target for duration_s
  kAltitudeChange,  // climb or descend to target.alt_m
  // Fly to target; within tolerance_m, hold station there and descend to survey_altitude_m,
  // image every capture_interval_s for duration_s, then climb back to cruise_altitude_m.
  kSurvey,
  // Fly to target; release a sonde when within tolerance_m, at the closest approach.
  kSondeRelease,
  // Land where the vehicle is and power down: the end of the mission, in its least-power state.
  kLand,
};
const char* ActivityKindName(ActivityKind kind);

// An activity handed to the executive for execution: it runs them in commit order, each no earlier
// than earliest_start_s, and fails one still unfinished at deadline_s.
struct CommittedActivity {
  ActivityId id;
  ActivityKind kind = ActivityKind::kTraverse;
  std::string observation_id;  // the goal this serves, if any
  GeoPoint target;             // alt_m 0: keep the current altitude (not for kAltitudeChange)
  double tolerance_m = 0;
  double airspeed_mps = 0;  // 0: the vehicle's cruise airspeed
  CameraId camera = CameraId::kScience;
  double duration_s = 0;
  double radius_m = 0;
  double survey_altitude_m = 0;   // kSurvey: geodetic altitude flown while surveying
  double cruise_altitude_m = 0;   // kSurvey: geodetic altitude to climb back to
  double capture_interval_s = 0;  // kSurvey: between images of the hold (0: one at each end)
  MissionTime earliest_start_s = 0;
  // Image and station-keep: the observation itself (the capture, the timed hold) waits for this,
  // while the vehicle flies to the target at once and holds station there until then -- waiting
  // where the data will be taken, not where the previous activity ended.
  MissionTime window_open_s = 0;
  MissionTime deadline_s = std::numeric_limits<double>::infinity();
  // A traverse home or an end-of-mission hold: no observation is lost by stopping it, so a
  // rescind is honoured also after it started (the vehicle simply takes the next command).
  bool interruptible = false;
};

struct RescindRequest {
  ActivityId id;
  std::string reason;  // why the planner wants it back (for the event log)
};

// The planner stopping an activity the executive has started: it can no longer be achieved
// (reached after the mission's end, or not within the energy above the reserve). The activity
// fails with "aborted: <reason>".
struct AbortRequest {
  ActivityId id;
  std::string reason;
};

enum class ActivityState {
  kStarted,    // the executive began it (commanded the vehicle)
  kCompleted,  // achieved; for an image, the capture was taken
  kFailed,     // could not be achieved; `reason` says why
};
const char* ActivityStateName(ActivityState state);

struct ActivityStatus {
  MissionTime t = 0;
  ActivityId id;
  std::string observation_id;
  ActivityState state = ActivityState::kStarted;
  std::string reason;
  // Image, survey, sonde: horizontal distance from the target at the capture (the survey's
  // first) or the release.
  std::optional<double> miss_distance_m;
};

struct RescindReply {
  MissionTime t = 0;
  ActivityId id;
  bool honoured = false;
  std::string reason;  // why it was refused (or "not started" when honoured)
};

// What the executive knows of the vehicle, sent to the planner at its own rate.
struct VehicleStateUpdate {
  MissionTime t = 0;
  GeoPoint position;
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector2d> wind_en_mps;  // estimated wind, when known
  double battery_soc = 1;
  double energy_used_wh = 0;
  int sondes_remaining = 0;
  GuidanceMode mode = GuidanceMode::kIdle;
  std::optional<ActivityId> current_activity;
  bool position_from_dead_reckoning = false;
};

using ExecutiveMessage = std::variant<ActivityStatus, RescindReply, VehicleStateUpdate>;

// The vehicle position the executive steers by: from the state estimator (perception's EKF) when
// one runs, or from the executive's own telemetry navigator.
struct NavigationEstimate {
  MissionTime t = 0;
  GeoPoint position;
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector2d> wind_en_mps;
  bool dead_reckoning = false;  // no absolute fix in this estimate
};

}  // namespace aeroasis
