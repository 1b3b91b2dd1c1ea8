#pragma once
// A simulated flight recorded as a real one (`aeroasis sim`): the scenario's scripted route flown
// by the same onboard loop as `fly` (RunMission with the scripted route, the telemetry's
// navigation and no onboard science), its navigation frames, poses and truth written in the
// recorded-flight format of ../shared/data/aerial/*, so the flight replays like a real one.
#include <string>

#include "aeroasis/core/result.hpp"
#include "aeroasis/mission/mission.hpp"
#include "aeroasis/mission/scenario.hpp"

namespace aeroasis {

struct RecordedSimulation {
  int frames = 0;  // navigation frames recorded
  MissionResult mission;
};

// Writes into `out_dir` (the caller's, claimed): NAV_*.jpg, poses.csv (positions: the navigation
// solution the executive flew by, dead reckoning through GPS outages), camera.yaml, truth.csv,
// science/<activity>.jpg, events.jsonl, report.html and sim_summary.json (each
// activity's states and each capture's true miss distance). Errors: the scenario has no route,
// an output cannot be written.
Result<RecordedSimulation> RecordSimulatedFlight(const Scenario& scenario,
                                                 const std::string& out_dir, bool progress);

}  // namespace aeroasis
