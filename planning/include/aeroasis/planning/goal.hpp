#pragma once
// Observation goals: what the ground (by uplink) or onboard analysis asks the aerobot to observe.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

enum class GoalOrigin {
  kGround,   // uplinked by the science team
  kOnboard,  // raised by onboard analysis (an opportunistic request)
};
const char* GoalOriginName(GoalOrigin origin);

enum class ObservationKind {
  kImage,              // a science-camera image taken on passing within tolerance of the target
  kLowAltitudeSurvey,  // descend over the target and image it for duration_s
  kSondeDrop,          // release a sonde over the target
};
const char* ObservationKindName(ObservationKind kind);

struct ObservationGoal {
  std::string id;
  GoalOrigin origin = GoalOrigin::kGround;
  ObservationKind kind = ObservationKind::kImage;
  double priority = 1;  // science value if achieved; > 0
  GeoPoint target;      // alt_m 0: at the cruise altitude of the moment
  double tolerance_m = 30;
  double duration_s = 0;                      // time spent at the target
  std::optional<MissionTime> window_open_s;   // not before
  std::optional<MissionTime> window_close_s;  // start no later than
  double energy_wh = 0;      // the observation's own energy (instrument, sonde release)
  double storage_bytes = 0;  // data it produces
  std::string signature;     // onboard goals: the signature that raised it
  MissionTime received_at_s = 0;

  // Checks the values (finite, in range, window ordered). `source` names the file or message.
  Status Validate(const std::string& source) const;
};

// Reads a goal file:
//   goals:
//     - {id: g1, lat_deg: .., lon_deg: .., priority: 5, tolerance_m: 30,
//        kind: image|survey|sonde, duration_s: 0, window_open_s: .., window_close_s: ..,
//        energy_wh: 0.1, storage_mb: 4}
// Every error names the file and the field (e.g. "goals.yaml: goals[2].priority: expected ...").
Result<std::vector<ObservationGoal>> ParseGoalFile(std::string_view yaml_text,
                                                   const std::string& source_name);
Result<std::vector<ObservationGoal>> LoadGoalFile(const std::string& path);

// The ground taking goals back (an uplinked command; ContinuousPlanner::WithdrawGoal):
//   withdraw:
//     - {id: ground-goal-2, reason: "cloud cover over the site"}
struct GoalWithdrawal {
  std::string goal_id;
  std::string reason;
};
Result<std::vector<GoalWithdrawal>> ParseGoalWithdrawals(std::string_view yaml_text,
                                                         const std::string& source_name);

}  // namespace aeroasis
