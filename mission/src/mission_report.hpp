#pragma once
// What a mission leaves for people to look at: report.html -- the map (the terrain) with the
// planned and flown tracks and the goals, a Gantt chart of each observation's lifecycle and of
// the executed activities, the energy and storage timelines, and the downlink manifests. It is
// drawn from the mission's event records (the same ones events.jsonl holds) plus the timelines
// and tracks the mission kept.
#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "aeroasis/core/downlink_window.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

struct TrackSample {
  double t = 0;
  Eigen::Vector2d en_m = Eigen::Vector2d::Zero();  // east, north of the scenario origin
};

struct ReportGoal {
  std::string id;
  std::string origin;
  std::string state;
  double priority = 0;
  Eigen::Vector2d en_m = Eigen::Vector2d::Zero();
  double tolerance_m = 0;
};

struct ReportSeries {  // a timeline: (t, value)
  std::vector<std::pair<double, double>> past;
  std::vector<std::pair<double, double>> projected;  // the last plan's
};

struct MissionReportData {
  std::string scenario;
  std::string description;
  std::uint64_t seed = 0;
  std::string policy;
  // The terrain under the map: encoded PNG/JPEG and the ENU rectangle it covers.
  std::vector<std::uint8_t> background;
  double west_m = 0, east_m = 0, south_m = 0, north_m = 0;
  std::vector<TrackSample> true_track;       // the simulator's truth, for the report only
  std::vector<TrackSample> estimated_track;  // what navigation believed
  std::vector<TrackSample> first_plan;       // the first plan's projected track
  std::vector<TrackSample> last_plan;        // the last plan's projected track
  std::vector<ReportGoal> goals;
  ReportSeries energy_wh;
  double energy_reserve_wh = 0;
  ReportSeries storage_mb;
  double storage_capacity_mb = 0;
  std::vector<DownlinkWindow> downlink_windows;
  std::vector<nlohmann::json> manifests;                     // one per downlink pass, in pass order
  std::vector<double> planning_wall_ms;                      // measured, per plan change
  std::vector<std::pair<std::string, std::string>> summary;  // key figures, in order
  double mission_s = 0;
};

// Writes the report; `events` are the mission's event records ({"t", "type", ...}).
Status WriteMissionReport(const std::string& path, const MissionReportData& data,
                          const std::vector<nlohmann::json>& events);

}  // namespace aeroasis
