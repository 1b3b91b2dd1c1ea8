#include "aeroasis/vehicle/image.hpp"
#include "aeroasis/vehicle/telemetry.hpp"

namespace aeroasis {

const char* CameraIdName(CameraId id) {
  switch (id) {
    case CameraId::kNavigation:
      return "navigation";
    case CameraId::kScience:
      return "science";
  }
  return "unknown";
}

const char* GuidanceModeName(GuidanceMode mode) {
  switch (mode) {
    case GuidanceMode::kIdle:
      return "idle";
    case GuidanceMode::kGoTo:
      return "goto";
    case GuidanceMode::kStationKeep:
      return "station_keep";
    case GuidanceMode::kHold:
      return "hold";
    case GuidanceMode::kLanded:
      return "landed";
  }
  return "unknown";
}

}  // namespace aeroasis
