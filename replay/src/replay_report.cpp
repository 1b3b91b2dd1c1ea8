#include "replay_report.hpp"

#include <fmt/format.h>

#include "aeroasis/core/csv.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/pose.hpp"

namespace aeroasis {
namespace {

// The tracks on the map: recorded GPS, the smoothed estimate, and the estimate at each frame as a
// dot coloured by navigation status. Observers can add to it before it is drawn (the mosaic as
// its background): ReplayObserver::AddToReport().
MapFigure TrackMap(const std::vector<TrajectoryPoint>& est, const std::vector<ReplayFrame>& rec) {
  MapFigure map;
  map.caption =
      "Recorded GPS track and the onboard estimate after smoothing; dots: the estimate at each "
      "frame, coloured by navigation status (hover for the frame)";
  MapPolyline gps{"GPS (recorded)", report_colour::kGps, false, 2.5, {}};
  MapPolyline estimate{"estimate (smoothed)", report_colour::kEstimate, true, 1.6, {}};
  for (std::size_t i = 0; i < est.size(); ++i) {
    gps.points.push_back({rec[i].gps_enu_m.x(), rec[i].gps_enu_m.y()});
    estimate.points.push_back({est[i].position_enu_m.x(), est[i].position_enu_m.y()});
    const char* status = NavigationStatusName(rec[i].report.solution.status);
    MapMarker dot;
    dot.position = estimate.points.back();
    dot.legend = status;
    dot.tooltip = fmt::format("{} ({})", est[i].frame_name, status);
    dot.radius_px = 3.2;
    map.markers.push_back(std::move(dot));
  }
  map.polylines = {std::move(gps), std::move(estimate)};
  return map;
}

// Horizontal error against GPS per frame: smoothed (solid) and causal (dashed).
LinePlot ErrorPlot(const std::vector<ReplayFrame>& records, const std::vector<double>& smoothed,
                   const std::vector<double>& causal) {
  LinePlot plot;
  plot.caption =
      "Horizontal distance between the estimate and the recorded GPS at each frame, in metres: "
      "after smoothing over the whole flight, and causal (as known right after each frame, in "
      "flight)";
  plot.x_label = "frame (index in the recording)";
  plot.y_label = "error against GPS";
  plot.y_unit = "m";
  PlotSeries causal_series{"causal (as known in flight)", "#f08c00", true, false, false, {}, {}};
  PlotSeries smoothed_series{"smoothed", report_colour::kGps, false, false, false, {}, {}};
  for (std::size_t i = 0; i < records.size(); ++i) {
    const double frame = static_cast<double>(records[i].index);
    causal_series.x.push_back(frame);
    causal_series.y.push_back(causal[i]);
    smoothed_series.x.push_back(frame);
    smoothed_series.y.push_back(smoothed[i]);
  }
  plot.series = {std::move(causal_series), std::move(smoothed_series)};
  return plot;
}

KeyValues SummaryValues(const nlohmann::json& s) {
  const nlohmann::json& e = s["gps_error"];
  const auto wind = s["wind_estimate_en_mps"];
  return {
      {"frames processed", fmt::format("{} of {} ({} skipped)", s["frames_processed"].get<int>(),
                                       s["frames"].get<int>(), s["frames_skipped"].get<int>())},
      {"consecutive pairs registered", fmt::format("{} of {}", s["frames_registered"].get<int>(),
                                                   s["consecutive_pairs"].get<int>())},
      {"loop closures", fmt::format("{}", s["loop_closures"].get<int>())},
      {"GPS", s["gps_denied"].get<bool>() ? "denied (first two frames only)" : "used"},
      {"distance travelled (GPS)",
       fmt::format("{:.0f} m", e["distance_travelled_m"].get<double>())},
      {"mean error, smoothed",
       fmt::format("{:.1f} m ({:.2f}% of distance)", e["mean_m"].get<double>(),
                   e["mean_pct_of_distance"].get<double>())},
      {"final error, smoothed",
       fmt::format("{:.1f} m ({:.2f}% of distance)", e["final_m"].get<double>(),
                   e["final_pct_of_distance"].get<double>())},
      {"mean error, causal",
       fmt::format("{:.1f} m ({:.2f}% of distance)", e["causal_mean_m"].get<double>(),
                   e["causal_mean_pct_of_distance"].get<double>())},
      {"median processing per frame",
       fmt::format("{:.0f} ms (IBME {:.0f} ms), one thread",
                   s["median_processing_ms"].get<double>(), s["median_ibme_ms"].get<double>())},
      {"wind estimate (east, north)",
       fmt::format("{:.1f}, {:.1f} m/s", wind[0].get<double>(), wind[1].get<double>())},
      {"compass used", s["compass_used"].get<bool>() ? "yes" : "no"},
      {"camera stabilised", s["camera_stabilized"].get<bool>() ? "yes" : "no"},
  };
}

Table FrameTable(const std::vector<ReplayFrame>& records) {
  Table table;
  table.caption =
      "Every processed frame: navigation status, registration inliers and outcome, "
      "processing time in milliseconds (thread CPU time)";
  table.header = {"#",  "frame", "status", "inliers", "registration", "loop closures",
                  "ms", "notes"};
  for (const ReplayFrame& r : records) {
    const FrameReport& f = r.report;
    std::string notes;
    for (const auto& note : f.notes) notes += (notes.empty() ? "" : "; ") + note;
    table.rows.push_back(
        {std::to_string(r.index), f.frame_name, NavigationStatusName(f.solution.status),
         std::to_string(f.registration.inliers),
         r.index == 0 ? "first frame"
         : f.registered
             ? std::string("used (") + KeypointMethodName(f.registration.method_used) + ")"
             : f.registration.reason,
         std::to_string(f.loop_closures), fmt::format("{:.0f}", f.processing_ms), notes});
  }
  return table;
}

}  // namespace

std::string TrajectoryCsv(const std::vector<TrajectoryPoint>& trajectory,
                          const std::vector<ReplayFrame>& records) {
  std::string csv = "filename,t,lat,lon,alt,east_m,north_m,up_m,yaw_deg,status,inliers\n";
  for (std::size_t i = 0; i < trajectory.size(); ++i) {
    const TrajectoryPoint& p = trajectory[i];
    csv += fmt::format("{},{:.3f},{:.9f},{:.9f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{},{}\n",
                       CsvCell(p.frame_name), p.t, p.position.lat_deg, p.position.lon_deg,
                       p.position.alt_m, p.position_enu_m.x(), p.position_enu_m.y(),
                       p.position_enu_m.z(), WrapDeg360(p.heading_deg),
                       NavigationStatusName(records[i].report.solution.status),
                       records[i].report.registration.inliers);
  }
  return csv;
}

HtmlReport ReplayReport(const std::string& title, const nlohmann::json& summary,
                        const std::vector<TrajectoryPoint>& trajectory,
                        const std::vector<ReplayFrame>& records, const std::vector<double>& error_m,
                        const std::vector<double>& causal_error_m,
                        const std::vector<std::string>& skipped,
                        const std::vector<std::unique_ptr<ReplayObserver>>& observers) {
  HtmlReport report(title, fmt::format("Onboard navigation replayed over the recorded flight {}, "
                                       "scored against its GPS.",
                                       summary["flight"].get<std::string>()));
  report.AddSection("summary", "Summary").Summary(SummaryValues(summary));
  ReportSection& map_section = report.AddSection("map", "Tracks");
  report.AddSection("error", "Position error against GPS")
      .Plot(ErrorPlot(records, error_m, causal_error_m));
  MapFigure map = TrackMap(trajectory, records);
  for (const auto& o : observers) o->AddToReport(map, report);  // their sections follow
  map_section.Map(map);
  if (!skipped.empty()) report.AddSection("skipped", "Skipped").BulletList(skipped);
  report.AddSection("frames", "Frames").AddTable(FrameTable(records));
  report.AddSection("details", "summary.json").Preformatted(JsonText(summary, 2));
  return report;
}

}  // namespace aeroasis
