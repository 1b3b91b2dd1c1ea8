#pragma once
// The onboard science of a replay as a ReplayObserver: each frame the cadence picks goes through
// the caller's ReplayScience (the mission's onboard analysis: signatures, novelty, bad data,
// prioritization), georeferenced at the pose the navigator knew right after it -- never the
// recorded GPS in a GPS-denied replay. The science writes OUT/store/ (the store `fly` writes,
// which `aeroasis downlink --store` reads); this observer writes OUT/targets.geojson, the
// opportunistic observation requests site selection raised, and a "science" entry in
// summary.json, and marks the targets on the report's map.
#include <memory>
#include <string>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/replay/replay.hpp"
#include "replay_observer.hpp"

namespace aeroasis {

// `signatures`: the set's name, for the summary; `interval_s`: flight seconds from one analysed
// frame to the next (0: every frame).
std::unique_ptr<ReplayObserver> MakeScienceObserver(const LocalFrame& frame,
                                                    const std::string& signatures,
                                                    double interval_s,
                                                    std::unique_ptr<ReplayScience> science);

}  // namespace aeroasis
