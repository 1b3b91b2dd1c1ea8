#include "aeroasis/replay/replay.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/event_log.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/run_folder.hpp"
#include "aeroasis/core/statistics.hpp"
#include "aeroasis/perception/focal_self_calibration.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"
#include "flight_folder.hpp"
#include "replay_observer.hpp"
#include "replay_products.hpp"
#include "replay_report.hpp"
#include "replay_science.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

constexpr double kMaxWhole = std::numeric_limits<int>::max();

// The run's figures against the recorded GPS.
struct GpsScore {
  std::vector<double> error_m;         // smoothed, per frame
  std::vector<double> causal_error_m;  // as known right after each frame
  double distance_m = 0;               // the GPS path length
  double Mean(const std::vector<double>& v) const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  }
  double Pct(double e) const { return distance_m > 0 ? 100.0 * e / distance_m : 0.0; }
};

GpsScore ScoreAgainstGps(const std::vector<ReplayFrame>& frames,
                         const std::vector<TrajectoryPoint>& trajectory) {
  GpsScore s;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const ReplayFrame& r = frames[i];
    s.error_m.push_back((trajectory[i].position_enu_m - r.gps_enu_m).head<2>().norm());
    s.causal_error_m.push_back((r.report.solution.position_enu_m - r.gps_enu_m).head<2>().norm());
    if (i > 0) s.distance_m += (r.gps_enu_m - frames[i - 1].gps_enu_m).head<2>().norm();
  }
  return s;
}

// The intrinsics as found, and where from.
struct FoundIntrinsics {
  CameraIntrinsics intrinsics;
  std::string source;
  std::string how;
  bool self_calibrated = false;
};

// The first source of recorded_flight.hpp's IntrinsicsSource order, else the first frames' motion
// (focal_self_calibration.hpp); otherwise refused, naming what each source lacked.
Result<FoundIntrinsics> FindIntrinsics(const ReplayVehicle& vehicle, const ReplayOptions& o) {
  const RecordedFlight& flight = vehicle.flight();
  if (o.fx_px && flight.intrinsics_source == IntrinsicsSource::kCameraYaml) {
    return Fail(fmt::format("--fx-px: {} has camera.yaml, which comes first; remove one of them",
                            o.flight_dir));
  }
  if (flight.intrinsics) {
    return FoundIntrinsics{*flight.intrinsics, IntrinsicsSourceName(*flight.intrinsics_source),
                           flight.intrinsics_note, false};
  }
  auto calibrated = SelfCalibrateFocalLength(vehicle, FocalSelfCalibrationOptions{});
  if (!calibrated) {
    return Fail(fmt::format(
        "{}: no camera intrinsics ({}; {}): pass --fx-px (focal length in pixels of the stored "
        "images) or add camera.yaml",
        o.flight_dir, flight.intrinsics_note, calibrated.error().message));
  }
  return FoundIntrinsics{calibrated->intrinsics, "self-calibration", calibrated->note, true};
}

// The outputs never go into (or over) the flight being replayed.
Status CheckOutsideFlight(const ReplayOptions& o) {
  std::error_code ec;
  const fs::path flight_dir = fs::weakly_canonical(o.flight_dir, ec);
  const fs::path out_full = fs::weakly_canonical(o.out_dir, ec);
  if (auto [a, b] =
          std::mismatch(out_full.begin(), out_full.end(), flight_dir.begin(), flight_dir.end());
      a == out_full.end()) {
    return Fail(
        fmt::format("{}: the output folder holds the flight being replayed ({}); choose another "
                    "--out",
                    o.out_dir, o.flight_dir));
  }
  return Ok();
}

std::string FolderName(const std::string& directory) {
  const fs::path dir = fs::absolute(directory).lexically_normal();
  return dir.filename().empty() ? dir.parent_path().filename().string() : dir.filename().string();
}

nlohmann::json Summary(const ReplayOptions& o, const ReplayVehicle& vehicle,
                       const VisualNavigatorOptions& nav, const FoundIntrinsics& k,
                       bool yaw_is_course, const std::vector<ReplayFrame>& frames,
                       const std::vector<std::string>& skipped, const GpsScore& score) {
  std::vector<double> ms;
  std::vector<double> ibme_ms;
  int registered = 0;
  int loop_closures = 0;
  for (const ReplayFrame& r : frames) {
    ms.push_back(r.report.processing_ms);
    ibme_ms.push_back(r.report.ibme_ms);
    if (r.report.registered) ++registered;
    loop_closures += r.report.loop_closures;
  }
  nlohmann::json summary = {
      {"flight", o.flight_dir},
      {"gps_denied", o.gps_denied},
      {"frames", vehicle.flight().frames.size()},
      {"frames_processed", frames.size()},
      {"frames_skipped", skipped.size()},
      {"frames_registered", registered},
      {"consecutive_pairs", frames.size() - 1},
      {"loop_closures", loop_closures},
      {"median_processing_ms", Median(ms)},
      {"median_ibme_ms", Median(ibme_ms)},
      {"camera_stabilized", nav.camera_stabilized},
      {"intrinsics",
       {{"source", k.source},
        {"how", k.how},
        {"width_px", k.intrinsics.width_px},
        {"height_px", k.intrinsics.height_px},
        {"fx_px", k.intrinsics.fx_px},
        {"fy_px", k.intrinsics.fy_px},
        {"cx_px", k.intrinsics.cx_px},
        {"cy_px", k.intrinsics.cy_px}}},
      {"compass_used", nav.use_compass},
      {"recorded_yaw_is_gps_course", yaw_is_course},
      {"timing", "thread CPU time per frame, OpenCV on one thread"},
  };
  // Every recording here carries GPS per frame (it is how frames are located); in GPS-denied
  // runs it is the reference the estimate is scored against.
  const double mean = score.Mean(score.error_m);
  const double causal_mean = score.Mean(score.causal_error_m);
  summary["gps_error"] = {
      {"distance_travelled_m", score.distance_m},
      {"mean_m", mean},
      {"final_m", score.error_m.back()},
      {"mean_pct_of_distance", score.Pct(mean)},
      {"final_pct_of_distance", score.Pct(score.error_m.back())},
      {"causal_mean_m", causal_mean},
      {"causal_final_m", score.causal_error_m.back()},
      {"causal_mean_pct_of_distance", score.Pct(causal_mean)},
      {"definition",
       "horizontal distance to the recorded GPS position per frame; smoothed = final estimate "
       "after the last frame, causal = as known right after each frame; % of the GPS path "
       "length"},
  };
  const NavigationSolution& last = frames.back().report.solution;
  summary["wind_estimate_en_mps"] = {last.wind_en_mps.x(), last.wind_en_mps.y()};
  summary["ibme_scale_estimate"] = last.ibme_scale;
  if (!skipped.empty()) summary["skipped"] = skipped;
  return summary;
}

// What the onboard perception cost, thread CPU milliseconds (a timing: it differs run to run).
nlohmann::json PerceptionCost(const ReplayResult& r) {
  std::vector<double> per_frame, navigation, mosaic, terrain;
  double science_ms = 0;
  double total = r.mosaic_finish_ms + r.terrain_finish_ms;
  for (const ReplayFrame& f : r.frames) {
    per_frame.push_back(f.report.processing_ms + f.mosaic_ms + f.terrain_ms);
    navigation.push_back(f.report.processing_ms);
    mosaic.push_back(f.mosaic_ms);
    terrain.push_back(f.terrain_ms);
    science_ms += f.science_ms;
    total += per_frame.back();
  }
  const double frames = static_cast<double>(std::max<std::size_t>(1, r.frames.size()));
  return {
      {"median_per_frame", Median(per_frame)},
      {"median_navigation", Median(navigation)},
      {"median_mosaic", Median(mosaic)},
      {"median_terrain", Median(terrain)},
      {"mosaic_finish", r.mosaic_finish_ms},
      {"terrain_finish", r.terrain_finish_ms},
      {"mean_per_frame_with_finish", total / frames},
      {"science_total", science_ms},
      {"definition",
       "thread CPU time, OpenCV on one thread; per frame = navigation + mosaic + terrain on that "
       "frame; finish = each product's work after the last frame (refinement, files); science: "
       "the onboard science over the frames its cadence picked"},
  };
}

// The navigator's options from the replay's and what the folder says about itself.
VisualNavigatorOptions NavigatorOptions(const ReplayOptions& o, bool yaw_is_course, bool gimbal) {
  VisualNavigatorOptions nav;
  nav.gps_denied = o.gps_denied;
  nav.use_compass = o.use_compass;
  if (o.gps_denied && yaw_is_course && nav.use_compass) {
    nav.use_compass = false;
    spdlog::warn(
        "{}: the recorded yaw equals gps_track_deg on every row: it is the GPS course, so it is "
        "not used as a compass with --gps-denied",
        o.flight_dir);
  }
  if (o.compass_sigma_deg) nav.filter.compass_sigma_deg = *o.compass_sigma_deg;
  nav.camera_stabilized = o.camera_mount == ReplayOptions::CameraMount::kStabilized ||
                          (o.camera_mount == ReplayOptions::CameraMount::kAuto && gimbal);
  nav.motion.tilt_prior_sigma_deg = o.tilt_sigma_deg.value_or(nav.camera_stabilized ? 1.0 : 3.0);
  return nav;
}

}  // namespace

const ParameterTable<ReplayOptions>& ReplayOptions::Parameters() {
  static const ParameterTable<ReplayOptions> table({
      {"fx_px", &ReplayOptions::fx_px, ParameterRange::Closed(1, 1e6), "px",
       "focal length in pixels of the stored images, for a flight without camera.yaml",
       "the flight's own: camera.yaml; else EXIF (35 mm equivalent, focal plane resolution, the "
       "camera's crop factor); else a self-calibration from the first frames"},
      {"tilt_sigma_deg", &ReplayOptions::tilt_sigma_deg, ParameterRange::Closed(0.01, 90), "deg",
       "how well pitch/roll describe the camera tilt", "1 on a gimbal, else 3"},
      {"compass_sigma_deg", &ReplayOptions::compass_sigma_deg, ParameterRange::Closed(0.01, 180),
       "deg",
       "one-sigma error of the recorded heading as the camera's; a heading that is the GPS course "
       "is not used with --gps-denied",
       "the filter's default"},
      {"max_frames", &ReplayOptions::max_frames, ParameterRange::Closed(1, kMaxWhole), "frames",
       "process only the first N frames", "all"},
      {"leave_out_first", &ReplayOptions::leave_out_first, ParameterRange::Closed(0, kMaxWhole),
       "frame index",
       "first of the frames left out, as if the camera had not fired (an imaging gap made from a "
       "real flight; with --leave-out-last)",
       "none"},
      {"leave_out_last", &ReplayOptions::leave_out_last, ParameterRange::Closed(0, kMaxWhole),
       "frame index", "last of the frames left out (inclusive)", "none"},
      {"science_interval", &ReplayOptions::science_interval_s, ParameterRange::Closed(0, 3600), "s",
       "flight seconds from one frame the onboard science analyses to the next (0: every frame; "
       "survey frames a few seconds apart overlap)"},
  });
  return table;
}

Status ReplayOptions::Validate() const {
  if (flight_dir.empty()) return Fail("replay options: flight_dir: no flight given");
  if (out_dir.empty()) return Fail("replay options: out_dir: no output folder given");
  if (Status s = Parameters().Validate(*this, "replay options"); !s) return s;
  if (leave_out_first.has_value() != leave_out_last.has_value() ||
      (leave_out_first && *leave_out_last < *leave_out_first)) {
    const auto text = [](const std::optional<int>& v) {
      return v ? std::to_string(*v) : std::string("none");
    };
    return Fail(fmt::format(
        "replay options: leave_out_first/leave_out_last: expected both, first <= last, got {} and "
        "{}",
        text(leave_out_first), text(leave_out_last)));
  }
  return Ok();
}

const char* CameraMountName(ReplayOptions::CameraMount mount) {
  switch (mount) {
    case ReplayOptions::CameraMount::kAuto:
      return "auto";
    case ReplayOptions::CameraMount::kStabilized:
      return "yes";
    case ReplayOptions::CameraMount::kFixed:
      return "no";
  }
  return "?";
}

std::string ReplayOptions::Describe() const {
  return fmt::format(
      "gps_denied={} use_compass={} stabilized_camera={} signatures={} mosaic={} terrain={} {}",
      gps_denied, use_compass, CameraMountName(camera_mount), signatures, mosaic, terrain,
      Parameters().Describe(*this));
}

Result<ReplayResult> ReplayFlight(const ReplayOptions& o, const ReplayHooks& hooks) {
  if (auto valid = o.Validate(); !valid) return tl::unexpected(valid.error());
  RecordedFlightOptions flight_options;
  if (o.fx_px) flight_options.focal_length_px = *o.fx_px;
  auto vehicle = ReplayVehicle::Open(o.flight_dir, flight_options);
  if (!vehicle) return Fail(fmt::format("refusing the flight: {}", vehicle.error().message));
  const RecordedFlight& flight = vehicle->flight();
  if (auto s = CheckOutsideFlight(o); !s) return tl::unexpected(s.error());
  auto run_folder = RunFolder::Claim(o.out_dir, "replay", o.overwrite);
  if (!run_folder) return tl::unexpected(run_folder.error());
  const fs::path out(o.out_dir);
  auto events = EventLog::Open((out / "events.jsonl").string());
  if (!events) return tl::unexpected(events.error());

  const bool yaw_is_course = YawIsGpsCourse(o.flight_dir);
  const bool gimbal = HasGimbalColumns(o.flight_dir);
  VisualNavigatorOptions options = NavigatorOptions(o, yaw_is_course, gimbal);
  auto found = FindIntrinsics(*vehicle, o);
  if (!found) return tl::unexpected(found.error());
  if (found->self_calibrated) options.intrinsics = found->intrinsics;
  spdlog::info("camera intrinsics from {}: {}", found->source, found->how);
  auto navigator = VisualNavigator::Create(vehicle->frame(), options);
  if (!navigator) return tl::unexpected(navigator.error());
  SetRegistrationThreads(1);  // the per-frame budget is for one core; timings mean that
  spdlog::info("replay {} ({} frames, {}), output {}", o.flight_dir, flight.frames.size(),
               flight.pose_source, o.out_dir);
  spdlog::info("replay options: {}", o.Describe());
  spdlog::info("options: {}", options.Describe());
  if (gimbal && options.camera_stabilized) {
    spdlog::info("poses.csv has gimbal angles: camera taken as stabilised (--stabilized-camera)");
  }

  ReplayResult result;
  for (const std::string& name : UnlistedImages(flight)) {
    const std::string why =
        fmt::format("{}: in the folder but not in {} (no pose): skipped", name, flight.pose_source);
    spdlog::warn("{}", why);
    events->Write(0, "frame_skipped", {{"frame", name}, {"reason", why}});
    result.skipped.push_back(why);
  }

  // The products that watch the frames go by, in the order they write and report.
  // Each with the field of ReplayFrame its per-frame cost goes to.
  std::vector<std::unique_ptr<ReplayObserver>> observers;
  std::vector<double ReplayFrame::*> cost_of;
  if (o.mosaic) {
    observers.push_back(MakeMosaicObserver(vehicle->frame(), options));
    cost_of.push_back(&ReplayFrame::mosaic_ms);
  }
  if (o.terrain) {
    observers.push_back(MakeTerrainObserver(vehicle->frame(), options));
    cost_of.push_back(&ReplayFrame::terrain_ms);
  }
  if (hooks.science) {
    auto science = hooks.science(o.signatures, vehicle->frame(), (out / "store").string());
    if (!science) {
      return Fail(fmt::format("--signatures {}: {}", o.signatures, science.error().message));
    }
    observers.push_back(MakeScienceObserver(vehicle->frame(), o.signatures, o.science_interval_s,
                                            std::move(*science)));
    cost_of.push_back(&ReplayFrame::science_ms);
  }

  const std::size_t total = o.max_frames
                                ? std::min<std::size_t>(*o.max_frames, vehicle->frame_count())
                                : vehicle->frame_count();
  const auto progress = [&](std::size_t done, const std::string& what) {
    if (hooks.progress) hooks.progress(done, total, what);
  };
  const auto skip = [&](MissionTime t, const std::string& name, const std::string& why) {
    spdlog::warn("skipped {}", why);
    events->Write(t, "frame_skipped", {{"frame", name}, {"reason", why}});
    result.skipped.push_back(why);
  };
  for (std::size_t i = 0; i < total; ++i) {
    const std::string& name = flight.frames[i].filename;
    if (o.leave_out_first && static_cast<int>(i) >= *o.leave_out_first &&
        static_cast<int>(i) <= *o.leave_out_last) {
      progress(i + 1, name + " left out");
      continue;
    }
    const MissionTime t = vehicle->FrameTime(i);
    vehicle->AdvanceTo(t);
    auto image = vehicle->Capture(CameraId::kNavigation);
    if (!image) {
      skip(t, name, image.error().message);
      progress(i + 1, name + " skipped");
      continue;
    }
    auto report = navigator->ProcessFrame(*image, vehicle->GetTelemetry());
    if (!report) {
      skip(t, name, report.error().message);
      progress(i + 1, name + " skipped");
      continue;
    }
    ReplayFrame record;
    for (std::size_t k = 0; k < observers.size(); ++k) {
      const double t0 = ThreadCpuMs();
      observers[k]->OnFrame(*image, *report);
      record.*cost_of[k] = ThreadCpuMs() - t0;
    }
    nlohmann::json fields = {{"frame", name},
                             {"status", NavigationStatusName(report->solution.status)},
                             {"inliers", report->registration.inliers},
                             {"registered", report->registered},
                             {"loop_closures", report->loop_closures},
                             {"processing_ms", report->processing_ms},
                             {"ibme_ms", report->ibme_ms},
                             {"mosaic_ms", record.mosaic_ms},
                             {"terrain_ms", record.terrain_ms}};
    if (!report->registered && !result.frames.empty()) {
      fields["registration"] = report->registration.reason;
    }
    if (!report->notes.empty()) fields["notes"] = report->notes;
    events->Write(t, "frame", fields);
    record.index = i;
    record.gps_enu_m = vehicle->frame().ToEnu(vehicle->FramePosition(i));
    record.report = std::move(*report);
    progress(i + 1, fmt::format("{} {} {} inliers", name,
                                NavigationStatusName(record.report.solution.status),
                                record.report.registration.inliers));
    result.frames.push_back(std::move(record));
  }
  if (result.frames.empty()) {
    result.errors.push_back(fmt::format("{}: no frame could be used ({} skipped)", o.flight_dir,
                                        result.skipped.size()));
    return result;
  }

  result.trajectory = navigator->Trajectory();
  const GpsScore score = ScoreAgainstGps(result.frames, result.trajectory);
  result.summary =
      Summary(o, *vehicle, options, *found, yaw_is_course, result.frames, result.skipped, score);
  for (std::size_t k = 0; k < observers.size(); ++k) {
    const double t0 = ThreadCpuMs();
    if (auto s = observers[k]->Finish(result.trajectory, out, result.summary); !s) {
      result.errors.push_back(fmt::format("{}: {}", observers[k]->name(), s.error().message));
      result.summary["errors"].push_back(result.errors.back());
    }
    const double ms = ThreadCpuMs() - t0;
    if (cost_of[k] == &ReplayFrame::mosaic_ms) result.mosaic_finish_ms = ms;
    if (cost_of[k] == &ReplayFrame::terrain_ms) result.terrain_finish_ms = ms;
  }

  result.summary["perception_cost_ms"] = PerceptionCost(result);

  // A product that could not be made fails the run once everything else is written.
  const auto write = [&](const fs::path& path, const std::string& text) {
    if (auto s = WriteFileAtomically(path.string(), text.data(), text.size()); !s) {
      result.errors.push_back(s.error().message);
    }
  };
  write(out / "trajectory.csv", TrajectoryCsv(result.trajectory, result.frames));
  write(out / "summary.json", JsonText(result.summary, 2) + "\n");
  const HtmlReport report =
      ReplayReport(fmt::format("aeroasis replay: {}{}", FolderName(o.flight_dir),
                               o.gps_denied ? " (GPS-denied)" : ""),
                   result.summary, result.trajectory, result.frames, score.error_m,
                   score.causal_error_m, result.skipped, observers);
  if (auto s = report.Write((out / "report.html").string()); !s) {
    result.errors.push_back(s.error().message);
  }
  const double mean = score.Mean(score.error_m);
  spdlog::info(
      "{} of {} frames processed, {} registered, {} loop closures; error vs GPS mean {:.1f} m "
      "({:.2f}% of {:.0f} m), final {:.1f} m; median {:.0f} ms/frame (IBME {:.0f} ms)",
      result.frames.size(), flight.frames.size(), result.summary["frames_registered"].get<int>(),
      result.summary["loop_closures"].get<int>(), mean, score.Pct(mean), score.distance_m,
      score.error_m.back(), result.summary["median_processing_ms"].get<double>(),
      result.summary["median_ibme_ms"].get<double>());
  std::vector<std::string> written;
  for (const auto& entry : fs::directory_iterator(out)) {
    if (entry.is_regular_file()) written.push_back(entry.path().filename().string());
  }
  std::sort(written.begin(), written.end());
  spdlog::info("wrote {}: {}", o.out_dir, fmt::join(written, ", "));
  return result;
}

}  // namespace aeroasis
