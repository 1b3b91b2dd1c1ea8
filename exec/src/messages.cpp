#include "aeroasis/exec/messages.hpp"

namespace aeroasis {

const char* ActivityKindName(ActivityKind kind) {
  switch (kind) {
    case ActivityKind::kTraverse:
      return "traverse";
    case ActivityKind::kImage:
      return "image";
    case ActivityKind::kStationKeep:
      return "station_keep";
    case ActivityKind::kAltitudeChange:
      return "altitude_change";
    case ActivityKind::kSurvey:
      return "survey";
    case ActivityKind::kSondeRelease:
      return "sonde_release";
    case ActivityKind::kLand:
      return "land";
  }
  return "unknown";
}

const char* ActivityStateName(ActivityState state) {
  switch (state) {
    case ActivityState::kStarted:
      return "started";
    case ActivityState::kCompleted:
      return "completed";
    case ActivityState::kFailed:
      return "failed";
  }
  return "unknown";
}

}  // namespace aeroasis
