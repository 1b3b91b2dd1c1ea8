#pragma once
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/planning/continuous_planner.hpp"

namespace aeroasis {

// The planner's options for flying `scenario`'s mission: its end, home, reserve, airspeed,
// storage, downlink windows, survey descent, the forecast wind (the scenario's mean wind) and the
// frames its cameras take whatever the plan (navigation, and science frames when the mission has
// signatures). Steps are bounded by iterations, never the clock, so a seed replays exactly. The
// other tunables keep PlannerOptions' defaults.
PlannerOptions PlannerOptionsForScenario(const Scenario& scenario);

}  // namespace aeroasis
