#pragma once
// summary.json of one mission: what `aeroasis fly` writes in its folder and every campaign task
// in DIR/runs/<seed>-<policy>/.
#include <nlohmann/json.hpp>

#include "mission.hpp"

namespace aeroasis::apps {

nlohmann::json MissionSummaryJson(const MissionResult& result);

}  // namespace aeroasis::apps
