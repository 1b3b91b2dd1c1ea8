// `aeroasis replay DIR [--gps-denied] [--out OUT]`: runs the onboard navigation (registration,
// IBME, the filter, loop closures, the smoother) over a recorded flight through the
// ReplayVehicle, as the vehicle would have run it, and writes
//   OUT/trajectory.csv  filename,t,lat,lon,alt,east_m,north_m,up_m,yaw_deg,status,inliers
//   OUT/summary.json    frames, registrations, timing, and the error against the recorded GPS
//   OUT/report.html     the estimated and GPS tracks and the error per frame (self-contained)
//   OUT/events.jsonl    what happened frame by frame (rejections, resets, closures, skips)
//   OUT/mosaic.png, mosaic.json, mosaic.geojson, mosaic.kml, mosaic.tif   the georeferenced mosaic
//   OUT/terrain.ply, terrain_grid.csv, terrain_elevation.png, terrain.json, dem.tif   terrain
// Frames that cannot be used (a corrupt JPEG, wrong size) are reported by name and skipped; a
// folder that cannot be read as a flight (truncated or malformed poses.csv, missing image) is
// refused with the reader's message. Products that watch the frames go by (mosaic, terrain) plug
// in as ReplayObservers: see MakeObservers().
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/csv.hpp"
#include "aeroasis/core/event_log.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/run_folder.hpp"
#include "aeroasis/core/statistics.hpp"
#include "aeroasis/core/utf8.hpp"
#include "aeroasis/perception/focal_self_calibration.hpp"
#include "aeroasis/perception/navigation_filter.hpp"
#include "aeroasis/report/html_report.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"
#include "replay_observer.hpp"
#include "replay_products.hpp"
#include "replay_science.hpp"

namespace aeroasis::apps {
namespace {

namespace fs = std::filesystem;

struct ReplayArgs {
  std::string directory;
  std::string out_dir;  // empty: out/replay/<folder name>
  bool overwrite = false;
  bool gps_denied = false;
  bool no_compass = false;
  double fx_px = 0;                         // 0: the recording's intrinsics
  std::string stabilized = "auto";          // auto|yes|no
  double tilt_sigma_deg = 0;                // 0: 1 deg for a gimbal, 3 deg otherwise
  double compass_sigma_deg = 0;             // 0: the filter's default
  int max_frames = 0;                       // 0: all
  std::string signatures = "mojave-units";  // the onboard science's signature set
  double science_interval_s = 10;           // flight seconds between analysed frames
  bool quiet = false;
};

// Everything the run produced for one frame, kept for the outputs.
struct FrameRecord {
  std::size_t index = 0;  // in the recording
  FrameReport report;
  Eigen::Vector3d gps_enu_m = Eigen::Vector3d::Zero();
};

// The products that watch the frames go by (apps/replay_observer.hpp).
std::vector<std::unique_ptr<ReplayObserver>> MakeObservers(const LocalFrame& frame,
                                                           const VisualNavigatorOptions& options) {
  std::vector<std::unique_ptr<ReplayObserver>> observers;
  observers.push_back(MakeMosaicObserver(frame, options));
  observers.push_back(MakeTerrainObserver(frame, options));
  return observers;
}

// The recording's camera is on a gimbal when its poses.csv carries gimbal angles (DJI).
bool HasGimbalColumns(const fs::path& directory) {
  std::ifstream in(directory / "poses.csv");
  std::string header;
  if (!in || !std::getline(in, header)) return false;
  return header.find("gimbal_pitch_deg") != std::string::npos;
}

// Whether the recorded yaw is the GPS course over ground (SenseFly: yaw equals gps_track_deg on
// every row): that heading is GPS, and must not stand in for a compass when GPS is denied.
bool YawIsGpsCourse(const fs::path& directory) {
  std::ifstream in(directory / "poses.csv");
  std::string line;
  if (!in || !std::getline(in, line)) return false;
  const auto split = [](const std::string& text) {
    std::vector<std::string> cells;
    std::stringstream ss(text);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    return cells;
  };
  const std::vector<std::string> header = split(line);
  const auto column = [&](const char* name) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return i;
    }
    return std::nullopt;
  };
  const auto yaw = column("yaw");
  const auto track = column("gps_track_deg");
  if (!yaw || !track) return false;
  int rows = 0;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    if (cells.size() <= std::max(*yaw, *track)) continue;
    try {
      if (std::abs(std::stod(cells[*yaw]) - std::stod(cells[*track])) > 1e-3) return false;
    } catch (const std::exception&) {
      return false;  // an empty or malformed cell: not the same quantity
    }
    ++rows;
  }
  return rows > 0;
}

// Images in the folder that the flight does not list: with a poses.csv, a JPEG without a row has
// no pose, and cannot be navigated with; the user should hear of it, not find it missing.
std::vector<std::string> UnlistedImages(const RecordedFlight& flight) {
  std::set<std::string> listed;
  for (const auto& f : flight.frames) listed.insert(f.filename);
  std::vector<std::string> unlisted;
  std::error_code ec;
  for (fs::directory_iterator it(flight.directory, ec), end; !ec && it != end; it.increment(ec)) {
    std::string ext = it->path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if ((ext == ".jpg" || ext == ".jpeg") && !listed.count(it->path().filename().string())) {
      unlisted.push_back(it->path().filename().string());
    }
  }
  std::sort(unlisted.begin(), unlisted.end());
  return unlisted;
}

// A one-line progress bar on a terminal; a line every tenth of the flight otherwise (logs).
class Progress {
 public:
  Progress(std::size_t total, bool quiet) : total_(total), quiet_(quiet), tty_(isatty(2) != 0) {}
  void Update(std::size_t done, const std::string& what) {
    if (quiet_ || total_ == 0) return;
    if (tty_) {
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(kWidth * done / total_);
      fmt::print(stderr, "\r[{}{}] {:>4}/{} {:<60.60}", std::string(filled, '#'),
                 std::string(kWidth - filled, '.'), done, total_, EscapeInvalidUtf8(what));
      if (done == total_) fmt::print(stderr, "\n");
    } else if (done * 10 / total_ != last_decile_ || done == total_) {
      last_decile_ = done * 10 / total_;
      spdlog::info("{}/{} {}", done, total_, what);
    }
  }

 private:
  std::size_t total_;
  bool quiet_;
  bool tty_;
  std::size_t last_decile_ = 0;
};

Status WriteText(const fs::path& path, const std::string& text) {
  return WriteFileAtomically(path.string(), text.data(), text.size());
}

std::string TrajectoryCsv(const std::vector<TrajectoryPoint>& trajectory,
                          const std::vector<FrameRecord>& records) {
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

// --- report.html (apps/html_report.hpp: self-contained, no scripts, no external resources) ------

// The tracks on the map: recorded GPS, the smoothed estimate, and the estimate at each frame as a
// dot coloured by navigation status. Observers can add to it before it is drawn (the mosaic as
// its background): ReplayObserver::AddToReport().
MapFigure TrackMap(const std::vector<TrajectoryPoint>& est, const std::vector<FrameRecord>& rec) {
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
LinePlot ErrorPlot(const std::vector<FrameRecord>& records, const std::vector<double>& smoothed,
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

Table FrameTable(const std::vector<FrameRecord>& records) {
  Table table;
  table.caption =
      "Every processed frame: navigation status, registration inliers and outcome, "
      "processing time in milliseconds (thread CPU time)";
  table.header = {"#",  "frame", "status", "inliers", "registration", "loop closures",
                  "ms", "notes"};
  for (const FrameRecord& r : records) {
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

HtmlReport ReplayReport(const std::string& title, const nlohmann::json& summary,
                        const std::vector<TrajectoryPoint>& trajectory,
                        const std::vector<FrameRecord>& records, const std::vector<double>& error_m,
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

int RunReplay(const ReplayArgs& args) {
  RecordedFlightOptions flight_options;
  if (args.fx_px > 0) flight_options.focal_length_px = args.fx_px;
  auto vehicle = ReplayVehicle::Open(args.directory, flight_options);
  if (!vehicle) {
    spdlog::error("refusing the flight: {}", vehicle.error().message);
    return 2;
  }
  const RecordedFlight& flight = vehicle->flight();
  const fs::path dir(args.directory);
  const std::string folder_name =
      fs::absolute(dir).lexically_normal().filename().empty()
          ? fs::absolute(dir).lexically_normal().parent_path().filename().string()
          : fs::absolute(dir).lexically_normal().filename().string();
  const fs::path out =
      args.out_dir.empty() ? fs::path("out/replay") / folder_name : fs::path(args.out_dir);
  // The outputs never go into (or over) the flight being replayed.
  std::error_code ec;
  const fs::path flight_dir = fs::weakly_canonical(dir, ec);
  const fs::path out_full = fs::weakly_canonical(out, ec);
  if (auto [a, b] =
          std::mismatch(out_full.begin(), out_full.end(), flight_dir.begin(), flight_dir.end());
      a == out_full.end()) {
    spdlog::error(
        "{}: the output folder holds the flight being replayed ({}); choose another --out",
        out.string(), args.directory);
    return 2;
  }
  auto run_folder = RunFolder::Claim(out.string(), "replay", args.overwrite);
  if (!run_folder) {
    spdlog::error("{}", run_folder.error().message);
    return 2;
  }
  auto events = EventLog::Open((out / "events.jsonl").string());
  if (!events) {
    spdlog::error("{}", events.error().message);
    return 2;
  }

  VisualNavigatorOptions options;
  options.gps_denied = args.gps_denied;
  options.use_compass = !args.no_compass;
  const bool yaw_is_course = YawIsGpsCourse(dir);
  if (args.gps_denied && yaw_is_course && options.use_compass) {
    options.use_compass = false;
    spdlog::warn(
        "{}: the recorded yaw equals gps_track_deg on every row: it is the GPS course, so it is "
        "not used as a compass with --gps-denied",
        args.directory);
  }
  if (args.compass_sigma_deg > 0) options.filter.compass_sigma_deg = args.compass_sigma_deg;
  const bool gimbal = HasGimbalColumns(dir);
  options.camera_stabilized = args.stabilized == "yes" || (args.stabilized == "auto" && gimbal);
  options.motion.tilt_prior_sigma_deg =
      args.tilt_sigma_deg > 0 ? args.tilt_sigma_deg : (options.camera_stabilized ? 1.0 : 3.0);
  // The intrinsics come from the first source of recorded_flight.hpp's IntrinsicsSource order,
  // else from the first frames' motion (focal_self_calibration.hpp).
  if (args.fx_px > 0 && flight.intrinsics_source == IntrinsicsSource::kCameraYaml) {
    spdlog::error("--fx-px: {} has camera.yaml, which comes first; remove one of them",
                  args.directory);
    return 2;
  }
  CameraIntrinsics intrinsics;
  std::string intrinsics_source;
  std::string intrinsics_how;
  if (flight.intrinsics) {
    intrinsics = *flight.intrinsics;
    intrinsics_source = IntrinsicsSourceName(*flight.intrinsics_source);
    intrinsics_how = flight.intrinsics_note;
  } else {
    auto calibrated = SelfCalibrateFocalLength(*vehicle, FocalSelfCalibrationOptions{});
    if (!calibrated) {
      spdlog::error(
          "{}: no camera intrinsics ({}; {}): pass --fx-px (focal length in pixels of the stored "
          "images) or add camera.yaml",
          args.directory, flight.intrinsics_note, calibrated.error().message);
      return 2;
    }
    intrinsics = calibrated->intrinsics;
    intrinsics_source = "self-calibration";
    intrinsics_how = calibrated->note;
    options.intrinsics = intrinsics;
  }
  spdlog::info("camera intrinsics from {}: {}", intrinsics_source, intrinsics_how);
  auto navigator = VisualNavigator::Create(vehicle->frame(), options);
  if (!navigator) {
    spdlog::error("{}", navigator.error().message);
    return 2;
  }
  SetRegistrationThreads(1);  // the per-frame budget is for one core; timings mean that
  spdlog::info("replay {} ({} frames, {}), output {}", args.directory, flight.frames.size(),
               flight.pose_source, out.string());
  spdlog::info("options: {}", options.Describe());
  if (gimbal && options.camera_stabilized) {
    spdlog::info("poses.csv has gimbal angles: camera taken as stabilised (--stabilized-camera)");
  }

  std::vector<std::string> skipped;
  for (const std::string& name : UnlistedImages(flight)) {
    const std::string why =
        fmt::format("{}: in the folder but not in {} (no pose): skipped", name, flight.pose_source);
    spdlog::warn("{}", why);
    events->Write(0, "frame_skipped", {{"frame", name}, {"reason", why}});
    skipped.push_back(why);
  }

  auto observers = MakeObservers(vehicle->frame(), options);
  auto science = MakeScienceObserver(vehicle->frame(), args.signatures, args.science_interval_s,
                                     (out / "store").string());
  if (!science) {
    spdlog::error("{}", science.error().message);
    return 2;
  }
  observers.push_back(std::move(*science));
  std::vector<FrameRecord> records;
  const std::size_t total = args.max_frames > 0
                                ? std::min<std::size_t>(args.max_frames, vehicle->frame_count())
                                : vehicle->frame_count();
  Progress progress(total, args.quiet);
  for (std::size_t i = 0; i < total; ++i) {
    const MissionTime t = vehicle->FrameTime(i);
    vehicle->AdvanceTo(t);
    const std::string& name = flight.frames[i].filename;
    auto image = vehicle->Capture(CameraId::kNavigation);
    if (!image) {
      spdlog::warn("skipped {}", image.error().message);
      events->Write(t, "frame_skipped", {{"frame", name}, {"reason", image.error().message}});
      skipped.push_back(image.error().message);
      progress.Update(i + 1, name + " skipped");
      continue;
    }
    auto report = navigator->ProcessFrame(*image, vehicle->GetTelemetry());
    if (!report) {
      spdlog::warn("skipped {}", report.error().message);
      events->Write(t, "frame_skipped", {{"frame", name}, {"reason", report.error().message}});
      skipped.push_back(report.error().message);
      progress.Update(i + 1, name + " skipped");
      continue;
    }
    for (auto& o : observers) o->OnFrame(*image, *report);
    nlohmann::json fields = {{"frame", name},
                             {"status", NavigationStatusName(report->solution.status)},
                             {"inliers", report->registration.inliers},
                             {"registered", report->registered},
                             {"loop_closures", report->loop_closures},
                             {"processing_ms", report->processing_ms}};
    if (!report->registered && !records.empty()) {
      fields["registration"] = report->registration.reason;
    }
    if (!report->notes.empty()) fields["notes"] = report->notes;
    events->Write(t, "frame", fields);
    FrameRecord record;
    record.index = i;
    record.gps_enu_m = vehicle->frame().ToEnu(vehicle->FramePosition(i));
    record.report = std::move(*report);
    progress.Update(i + 1, fmt::format("{} {} {} inliers", name,
                                       NavigationStatusName(record.report.solution.status),
                                       record.report.registration.inliers));
    records.push_back(std::move(record));
  }
  if (records.empty()) {
    spdlog::error("{}: no frame could be used ({} skipped)", args.directory, skipped.size());
    return 1;
  }

  // --- Figures against the recorded GPS --------------------------------------------------------
  const std::vector<TrajectoryPoint> trajectory = navigator->Trajectory();
  std::vector<double> error_m;
  std::vector<double> causal_error_m;
  std::vector<double> ms;
  std::vector<double> ibme_ms;
  double distance_m = 0;
  int registered = 0;
  int loop_closures = 0;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const FrameRecord& r = records[i];
    error_m.push_back((trajectory[i].position_enu_m - r.gps_enu_m).head<2>().norm());
    causal_error_m.push_back((r.report.solution.position_enu_m - r.gps_enu_m).head<2>().norm());
    ms.push_back(r.report.processing_ms);
    ibme_ms.push_back(r.report.ibme_ms);
    if (i > 0) distance_m += (r.gps_enu_m - records[i - 1].gps_enu_m).head<2>().norm();
    if (r.report.registered) ++registered;
    loop_closures += r.report.loop_closures;
  }
  const auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  const auto pct = [&](double e) { return distance_m > 0 ? 100.0 * e / distance_m : 0.0; };
  nlohmann::json summary = {
      {"flight", args.directory},
      {"gps_denied", args.gps_denied},
      {"frames", flight.frames.size()},
      {"frames_processed", records.size()},
      {"frames_skipped", skipped.size()},
      {"frames_registered", registered},
      {"consecutive_pairs", records.size() - 1},
      {"loop_closures", loop_closures},
      {"median_processing_ms", Median(ms)},
      {"median_ibme_ms", Median(ibme_ms)},
      {"camera_stabilized", options.camera_stabilized},
      {"intrinsics",
       {{"source", intrinsics_source},
        {"how", intrinsics_how},
        {"width_px", intrinsics.width_px},
        {"height_px", intrinsics.height_px},
        {"fx_px", intrinsics.fx_px},
        {"fy_px", intrinsics.fy_px},
        {"cx_px", intrinsics.cx_px},
        {"cy_px", intrinsics.cy_px}}},
      {"compass_used", options.use_compass},
      {"recorded_yaw_is_gps_course", yaw_is_course},
      {"timing", "thread CPU time per frame, OpenCV on one thread"},
  };
  // Every recording here carries GPS per frame (it is how frames are located); in GPS-denied
  // runs it is the reference the estimate is scored against.
  summary["gps_error"] = {
      {"distance_travelled_m", distance_m},
      {"mean_m", mean(error_m)},
      {"final_m", error_m.back()},
      {"mean_pct_of_distance", pct(mean(error_m))},
      {"final_pct_of_distance", pct(error_m.back())},
      {"causal_mean_m", mean(causal_error_m)},
      {"causal_final_m", causal_error_m.back()},
      {"causal_mean_pct_of_distance", pct(mean(causal_error_m))},
      {"definition",
       "horizontal distance to the recorded GPS position per frame; smoothed = final estimate "
       "after the last frame, causal = as known right after each frame; % of the GPS path "
       "length"},
  };
  const NavigationSolution& last = records.back().report.solution;
  summary["wind_estimate_en_mps"] = {last.wind_en_mps.x(), last.wind_en_mps.y()};
  summary["ibme_scale_estimate"] = last.ibme_scale;
  if (!skipped.empty()) summary["skipped"] = skipped;

  for (auto& o : observers) {
    if (auto s = o->Finish(trajectory, out, summary); !s) {
      spdlog::error("{}: {}", o->name(), s.error().message);
      summary["errors"].push_back(fmt::format("{}: {}", o->name(), s.error().message));
    }
  }

  // A product that could not be made (an empty mosaic, say) fails the run once everything else
  // is written: an error logged is a non-zero exit.
  int code = summary.contains("errors") ? 1 : 0;
  const auto write = [&](const fs::path& path, const std::string& text) {
    if (auto s = WriteText(path, text); !s) {
      spdlog::error("{}", s.error().message);
      code = 1;
    }
  };
  write(out / "trajectory.csv", TrajectoryCsv(trajectory, records));
  write(out / "summary.json", JsonText(summary, 2) + "\n");
  const HtmlReport report = ReplayReport(
      fmt::format("aeroasis replay: {}{}", folder_name, args.gps_denied ? " (GPS-denied)" : ""),
      summary, trajectory, records, error_m, causal_error_m, skipped, observers);
  if (auto s = report.Write((out / "report.html").string()); !s) {
    spdlog::error("{}", s.error().message);
    code = 1;
  }
  spdlog::info(
      "{} of {} frames processed, {} registered, {} loop closures; error vs GPS mean {:.1f} m "
      "({:.2f}% of {:.0f} m), final {:.1f} m; median {:.0f} ms/frame (IBME {:.0f} ms)",
      records.size(), flight.frames.size(), registered, loop_closures, mean(error_m),
      pct(mean(error_m)), distance_m, error_m.back(), Median(ms), Median(ibme_ms));
  std::vector<std::string> written;
  for (const auto& entry : fs::directory_iterator(out)) {
    if (entry.is_regular_file()) written.push_back(entry.path().filename().string());
  }
  std::sort(written.begin(), written.end());
  spdlog::info("wrote {}: {}", out.string(), fmt::join(written, ", "));
  return code;
}

}  // namespace

void RegisterReplayCommand(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "replay", "Run the onboard navigation over a recorded flight and score it against its GPS");
  cmd->add_option("dir", args->directory, "recorded flight folder (poses.csv + images, or EXIF)")
      ->required();
  cmd->add_flag("--gps-denied", args->gps_denied,
                "use GPS only for the first two frames (start position and heading)");
  cmd->add_option("--out", args->out_dir, "output folder (default: out/replay/<folder name>)");
  AddOverwriteFlag(cmd, &args->overwrite);
  cmd->add_option("--fx-px", args->fx_px,
                  "focal length in pixels of the stored images, for a flight without camera.yaml "
                  "(else EXIF: 35 mm equivalent, focal plane resolution, the camera's crop "
                  "factor; else a self-calibration from the first frames)")
      ->check(NumberIn(1, 1e6, "px"));
  cmd->add_option("--stabilized-camera", args->stabilized,
                  "camera on a stabilising gimbal: auto (poses.csv has gimbal angles), yes, no")
      ->check(CLI::IsMember({"auto", "yes", "no"}))
      ->capture_default_str();
  cmd->add_option("--tilt-sigma-deg", args->tilt_sigma_deg,
                  "how well pitch/roll describe the camera tilt (default 1 on a gimbal, else 3)")
      ->check(NumberIn(0.01, 90, "deg"));
  cmd->add_flag("--no-compass", args->no_compass, "ignore the recorded heading");
  cmd->add_option("--compass-sigma-deg", args->compass_sigma_deg,
                  "one-sigma error of the recorded heading as the camera's, degrees (default 5); a "
                  "heading that is the GPS course is not used with --gps-denied")
      ->check(NumberIn(0.01, 180, "deg"));
  cmd->add_option("--max-frames", args->max_frames, "process only the first N frames")
      ->check(WholeNumberIn(1, std::numeric_limits<int>::max()));
  cmd->add_option("--signatures", args->signatures,
                  "the onboard science's signature set: an embedded set (mojave-units, "
                  "titan-units) or a signature YAML file")
      ->capture_default_str();
  cmd->add_option("--science-interval", args->science_interval_s,
                  "flight seconds from one frame the onboard science analyses to the next (0: "
                  "every frame; survey frames a few seconds apart overlap)")
      ->capture_default_str()
      ->check(NumberIn(0, 3600, "s"));
  cmd->add_flag("--quiet", args->quiet, "no progress display");
  cmd->callback([args] { SetExitCode(RunReplay(*args)); });
}

}  // namespace aeroasis::apps
