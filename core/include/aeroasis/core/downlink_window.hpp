#pragma once
#include "aeroasis/core/clock.hpp"

namespace aeroasis {

// A pass over a ground station (or an orbiter relay): stored data drains at rate_bytes_per_s
// while it lasts. The scenario lists them, the planner empties its storage timeline with them,
// the mission downlinks in them and the report shades them.
struct DownlinkWindow {
  MissionTime start_s = 0;
  MissionTime end_s = 0;
  double rate_bytes_per_s = 0;
};

}  // namespace aeroasis
