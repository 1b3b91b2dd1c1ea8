#pragma once
// What a mission leaves for people to look at: report.html (the map with planned and flown
// tracks and the goals, the plan's Gantt chart with each observation's lifecycle, the energy and
// storage timelines, the downlink manifests), written from the records the mission kept.
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis::apps {

struct TrackSample {
  double t = 0;
  Eigen::Vector2d en_m = Eigen::Vector2d::Zero();  // east, north of the scenario origin
};

struct MissionReportData {
  std::string scenario;
  std::vector<TrackSample> true_track;       // the simulator's truth, for the report only
  std::vector<TrackSample> estimated_track;  // what navigation believed
  std::vector<double> planning_wall_ms;      // measured, per plan change
};

}  // namespace aeroasis::apps
