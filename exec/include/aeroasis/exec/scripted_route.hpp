#pragma once
// A scenario's scripted route as the executive flies it: each scripted step becomes the committed
// activity it stands for, so a route flown without a planner (`aeroasis sim`) goes through the
// same executive as a plan.
#include <string>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/exec/messages.hpp"

namespace aeroasis {

// One scripted step of a flight, as a scenario's `route:` lists it (the `sim` command flies these
// without a planner).
struct ScriptedActivity {
  enum class Kind { kTraverse, kImage, kStationKeep, kAltitudeChange };
  Kind kind = Kind::kTraverse;
  std::string id;
  GeoPoint target;          // alt_m used by traverse/image (0: keep current altitude)
  double tolerance_m = 30;  // image: capture radius; traverse: arrival radius
  double airspeed_mps = 0;  // 0: the profile's cruise airspeed
  double duration_s = 0;    // station-keep time
  double radius_m = 0;      // station-keep radius
};

CommittedActivity ToCommittedActivity(const ScriptedActivity& step);

}  // namespace aeroasis
