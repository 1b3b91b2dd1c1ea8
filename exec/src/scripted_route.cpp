#include "aeroasis/exec/scripted_route.hpp"

namespace aeroasis {

CommittedActivity ToCommittedActivity(const ScriptedActivity& step) {
  CommittedActivity a;
  a.id = step.id;
  a.observation_id = step.kind == ScriptedActivity::Kind::kImage ? step.id : "";
  a.target = step.target;
  a.tolerance_m = step.tolerance_m;
  a.airspeed_mps = step.airspeed_mps;
  a.duration_s = step.duration_s;
  a.radius_m = step.radius_m;
  switch (step.kind) {
    case ScriptedActivity::Kind::kTraverse:
      a.kind = ActivityKind::kTraverse;
      break;
    case ScriptedActivity::Kind::kImage:
      a.kind = ActivityKind::kImage;
      a.camera = CameraId::kScience;
      break;
    case ScriptedActivity::Kind::kStationKeep:
      a.kind = ActivityKind::kStationKeep;
      break;
    case ScriptedActivity::Kind::kAltitudeChange:
      a.kind = ActivityKind::kAltitudeChange;
      break;
  }
  return a;
}

}  // namespace aeroasis
