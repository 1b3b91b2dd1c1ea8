#pragma once
// The replay's own files besides its products: trajectory.csv and report.html (report/
// html_report.hpp: self-contained, no scripts, no external resources).
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aeroasis/replay/replay.hpp"
#include "aeroasis/report/html_report.hpp"
#include "replay_observer.hpp"

namespace aeroasis {

// filename,t,lat,lon,alt,east_m,north_m,up_m,yaw_deg,status,inliers: one row per processed frame.
std::string TrajectoryCsv(const std::vector<TrajectoryPoint>& trajectory,
                          const std::vector<ReplayFrame>& records);

// The summary, the tracks (observers add to the map: the mosaic, the targets), the error against
// GPS per frame (smoothed and causal), the skipped frames, every frame, and summary.json.
HtmlReport ReplayReport(const std::string& title, const nlohmann::json& summary,
                        const std::vector<TrajectoryPoint>& trajectory,
                        const std::vector<ReplayFrame>& records, const std::vector<double>& error_m,
                        const std::vector<double>& causal_error_m,
                        const std::vector<std::string>& skipped,
                        const std::vector<std::unique_ptr<ReplayObserver>>& observers);

}  // namespace aeroasis
