#pragma once
// The onboard science of `aeroasis replay` as a ReplayObserver: each recorded frame goes through
// the same onboard analysis a mission runs (mission/onboard_science.hpp: signatures, novelty, bad
// data, prioritization), georeferenced at the pose the navigator knew right after it -- never the
// recorded GPS in a GPS-denied replay. Writes
//   OUT/store/           the product store, in the format `fly` writes (`aeroasis downlink
//   --store`) OUT/targets.geojson  the opportunistic observation requests site selection raised
// and a "science" entry in summary.json; the report marks the targets on the map.
#include <memory>
#include <string>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "replay_observer.hpp"

namespace aeroasis::apps {

// `signatures`: an embedded signature set name or a file; `interval_s`: flight seconds from one
// analysed frame to the next (0: every frame). Errors: the set does not load, the store cannot be
// made in `store_dir`.
Result<std::unique_ptr<ReplayObserver>> MakeScienceObserver(const LocalFrame& frame,
                                                            const std::string& signatures,
                                                            double interval_s,
                                                            const std::string& store_dir);

}  // namespace aeroasis::apps
