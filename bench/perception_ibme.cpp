// Image-based motion estimation on the real flights, GPS-denied: GPS only for the first two
// frames, then the onboard navigation (registration, IBME, filter, loop closures, place
// recognition, smoother) on its own, run through the replay pipeline `aeroasis replay
// --gps-denied --no-mosaic --no-terrain` runs (replay/replay.hpp: the same options, intrinsics,
// compass and gimbal found from the flight's folder as the command finds them). For each flight
// it prints
//   - the mean and final horizontal position error against the recorded GPS, in metres and as
//     a percentage of the distance travelled (the GPS path length): target mean <= 2 %;
//   - the share of consecutive pairs that overlap (by the GPS positions and the footprint, see
//     below) that were registered (accepted by the quality gate): target >= 95 %; and of those,
//     how many the filter used (its innovation gate may still refuse one);
//   - the median IBME time per frame (keypoints, registration, motion estimation; thread CPU
//     time with OpenCV held to one thread): target <= 50 ms for a 1000x750 frame;
//   - then one line per case against its targets, PASS/FAIL: mean error <= 2 % of the distance
//     (every flight with trustworthy GPS, imaging gaps included; caliterra only end to end),
//     every frame estimated, the median IBME time; and how often place recognition re-anchored
//     the estimate, with its thread CPU time per frame.
// The cases are the recorded flights, and seneca_a_gap82s: Seneca A with a stretch of frames left
// out (replay's --leave-out-first/--leave-out-last), so that it comes back over ground it imaged
// after an 82 s gap.
//
// Usage: perception_ibme [--flight NAME] [--verbose] [--no-compass] [--with-gps]
//                        [--drop FIRST LAST] [--min-overlap F] [--data DIR]
// --drop leaves out frames FIRST..LAST (indices) of every case, in place of the case's own.
// --verbose adds, per frame and pair, what the navigator did and how each step and loop closure
// compares with the GPS, the two tracks for plotting, and the GPS's consistency with the images
// by thirds of the flight (path length ratio, GPS climb against the height used).
//
// "Overlapping": 1 - d / S >= min_overlap (default 0.2), with d the GPS distance between the two
// frames and S the shorter side of the ground footprint at the lower of the two heights above
// ground (the altimeter's, or the height the navigator carried when the flight has none): a
// conservative linear overlap, as if the motion were along the footprint's short side.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/statistics.hpp"
#include "aeroasis/perception/motion_estimation.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/replay/replay.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"

namespace {

using namespace aeroasis;  // NOLINT: a benchmark program

struct FlightConfig {
  const char* name;  // the case
  const char* folder;
  // Frames left out (indices, inclusive; -1: none): an imaging gap made from a real flight.
  int drop_first = -1;
  int drop_last = -1;
  // Held to the mean error target (<= 2 % of the distance): every flight with trustworthy GPS.
  // Caliterra's GPS contradicts its own images after frame 7 (perception/README.md): it must
  // replay end to end, every frame estimated, but its figure is not a test of the navigator.
  bool held_to_target = true;
};

// What the replay finds in each folder itself: Seneca's recorded yaw is the GPS course (equal to
// its gps_track_deg column), so GPS-denied it is no compass; Brighton Beach's poses.csv has
// gimbal angles (stabilised camera) and a compass; Caliterra records no yaw.
constexpr FlightConfig kFlights[] = {
    {"seneca_a", "seneca_a"},
    // Seneca A without IMG_0499 .. IMG_0510: an 82 s gap after IMG_0498 (flying south-west at
    // the end of the third line), and IMG_0511 .. IMG_0513 come back south-east over the first
    // and second lines, imaged 2-3.5 minutes before. Recovery after a gap was tuned
    // on this case and on the whole flight.
    {"seneca_a_gap82s", "seneca_a", 25, 36},
    // 53 later frames of the same flight with seven real gaps of 11-40 s: the check of what
    // Seneca A tuned (nothing was tuned on it).
    {"seneca_c", "seneca_c"},
    {"caliterra", "caliterra", -1, -1, false},
    {"brighton_beach", "brighton_beach"},
};

// The heading (degrees clockwise from north) of a frame whose level-frame displacement to a
// later frame is `level` (forward, left) while the GPS recorded `gps_en` between the two.
double GpsImpliedHeadingDeg(const Eigen::Vector2d& gps_en, const Eigen::Vector2d& level) {
  return HeadingDegOf(gps_en) - RadToDeg(std::atan2(-level.y(), level.x()));
}

struct FlightResult {
  std::string flight;
  int frames = 0;
  int pairs = 0;
  int overlapping = 0;
  int overlapping_registered = 0;  // accepted by the registration's quality gate
  int overlapping_used = 0;        // and applied by the filter
  int registered = 0;
  int loop_closures = 0;
  double distance_m = 0;
  double mean_error_m = 0;
  double final_error_m = 0;
  double mean_error_causal_m = 0;
  double final_error_causal_m = 0;
  double median_ibme_ms = 0;
  double median_frame_ms = 0;
  int expected_frames = 0;
  bool held_to_target = true;
  int relocalized = 0;         // frames re-anchored by place recognition
  int place_queries = 0;       // frames that asked the place index
  double median_place_ms = 0;  // per frame: indexing, and the query where there was one
  double max_place_ms = 0;
};

struct Args {
  std::string only;
  bool verbose = false;
  bool no_compass = false;
  bool with_gps = false;
  double min_overlap = 0.2;
  int drop_first = -1;
  int drop_last = -1;
  std::string data = AEROASIS_SHARED_DATA_DIR "/aerial";
};

std::optional<FlightResult> RunFlight(const FlightConfig& config, const Args& args) {
  const std::string dir = args.data + "/" + config.folder;
  // The recorded flight itself, for the reference and the diagnostics only.
  auto vehicle = ReplayVehicle::Open(dir);
  if (!vehicle) {
    fmt::print(stderr, "{}: {}\n", config.folder, vehicle.error().message);
    return std::nullopt;
  }
  const RecordedFlight& flight = vehicle->flight();
  ReplayOptions options;
  options.flight_dir = dir;
  options.out_dir = (std::filesystem::temp_directory_path() /
                     fmt::format("aeroasis_perception_ibme_{}_{}", config.name, ::getpid()))
                        .string();
  options.overwrite = true;
  options.gps_denied = !args.with_gps;
  options.use_compass = !args.no_compass;
  const int drop_first = args.drop_first >= 0 ? args.drop_first : config.drop_first;
  const int drop_last = args.drop_first >= 0 ? args.drop_last : config.drop_last;
  if (drop_first >= 0) {
    options.leave_out_first = drop_first;
    options.leave_out_last = drop_last;
  }
  options.mosaic = false;
  options.terrain = false;
  auto replay = ReplayFlight(options);
  std::error_code removed;
  std::filesystem::remove_all(options.out_dir, removed);
  if (!replay) {
    fmt::print(stderr, "{}: {}\n", config.name, replay.error().message);
    return std::nullopt;
  }
  const nlohmann::json& k_json = replay->summary["intrinsics"];
  CameraIntrinsics k;
  k.width_px = k_json["width_px"].get<int>();
  k.height_px = k_json["height_px"].get<int>();
  k.fx_px = k_json["fx_px"].get<double>();
  k.fy_px = k_json["fy_px"].get<double>();
  if (args.verbose) {
    fmt::print("  intrinsics from {}: {}\n", k_json["source"].get<std::string>(),
               k_json["how"].get<std::string>());
  }
  std::vector<FrameReport> reports;
  std::vector<Eigen::Vector2d> gps_en;
  std::vector<Eigen::Vector2d> raw_fix_en;  // the recorded fixes as they are
  std::vector<double> gps_up;
  for (const ReplayFrame& f : replay->frames) {
    reports.push_back(f.report);
    // The reference: the GPS at the exposure (the replay interpolates fixes that lag it).
    gps_en.push_back(f.gps_enu_m.head<2>());
    gps_up.push_back(f.gps_enu_m.z());
    raw_fix_en.push_back(vehicle->frame().ToEnu(flight.frames[f.index].position).head<2>());
  }
  const int expected_frames =
      static_cast<int>(flight.frames.size()) -
      (options.leave_out_first ? *options.leave_out_last - *options.leave_out_first + 1 : 0);
  const std::vector<TrajectoryPoint>& trajectory = replay->trajectory;

  FlightResult r;
  r.flight = config.name;
  r.held_to_target = config.held_to_target;
  r.expected_frames = expected_frames;
  std::vector<double> place_ms;
  for (const FrameReport& rep : reports) {
    place_ms.push_back(rep.place_recognition_ms);
    r.max_place_ms = std::max(r.max_place_ms, rep.place_recognition_ms);
    if (rep.relocalized) ++r.relocalized;
    if (rep.place_candidates > 0) ++r.place_queries;
  }
  r.median_place_ms = Median(place_ms);
  r.frames = static_cast<int>(reports.size());
  std::vector<double> ibme_ms;
  std::vector<double> frame_ms;
  double sum_error = 0;
  double sum_error_causal = 0;
  for (std::size_t i = 0; i < reports.size(); ++i) {
    const FrameReport& rep = reports[i];
    ibme_ms.push_back(rep.ibme_ms);
    frame_ms.push_back(rep.processing_ms);
    r.loop_closures += rep.loop_closures;
    const double error = (trajectory[i].position_enu_m.head<2>() - gps_en[i]).norm();
    const double error_causal = (rep.solution.position_enu_m.head<2>() - gps_en[i]).norm();
    sum_error += error;
    sum_error_causal += error_causal;
    r.final_error_m = error;
    r.final_error_causal_m = error_causal;
    std::string overlap_text;
    if (i > 0) {
      const double d = (gps_en[i] - gps_en[i - 1]).norm();
      r.distance_m += d;
      ++r.pairs;
      if (rep.registered) ++r.registered;
      const double height = std::min(reports[i - 1].height_agl_m, rep.height_agl_m);
      const double side = height * std::min(k.width_px / k.fx_px, k.height_px / k.fy_px);
      const double overlap = side > 0 ? 1.0 - d / side : 1.0;
      if (overlap >= args.min_overlap) {
        ++r.overlapping;
        if (rep.registration.accepted()) ++r.overlapping_registered;
        if (rep.registered) ++r.overlapping_used;
      }
      overlap_text = fmt::format("{:5.2f}", overlap);
      if (args.verbose && rep.motion && rep.motion->displacement_level_m.norm() > 0) {
        // The scale check: the displacement at unit height, the image's height ratio, and the
        // height above ground the recorded GPS step would imply (noisy where fixes are stale).
        const double unit = rep.motion->displacement_level_m.norm() / rep.motion->height_a_m;
        fmt::print(
            "      pair {}->{}: {:.4f} of height, height ratio {:.4f}, tilts a {:.1f},{:.1f} b "
            "{:.1f},{:.1f} deg, rms {:.2f} px; GPS step {:.2f} m implies height {:.1f} m "
            "(used {:.1f} m)\n",
            i - 1, i, unit, rep.motion->height_ratio, rep.motion->pitch_a_deg,
            rep.motion->roll_a_deg, rep.motion->pitch_b_deg, rep.motion->roll_b_deg,
            rep.motion->residual_rms_px, d, d / unit, rep.motion->height_a_m);
      }
    }
    if (args.verbose) {
      fmt::print(
          "  {:>3} {:14} {:8} inl {:4} ovl {:5} err {:6.1f} m (causal {:6.1f}) h {:5.1f} "
          "hdg {:6.1f} ibme {:5.1f} ms frame {:5.1f} ms lc {} k {:.3f} w {:4.1f},{:4.1f} {}{}\n",
          i, rep.frame_name, NavigationStatusName(trajectory[i].status), rep.registration.inliers,
          overlap_text, error, error_causal, rep.height_agl_m, trajectory[i].heading_deg,
          rep.ibme_ms, rep.processing_ms, rep.loop_closures, rep.solution.ibme_scale,
          rep.solution.wind_en_mps.x(), rep.solution.wind_en_mps.y(),
          rep.registered || i == 0 ? "" : rep.registration.reason,
          rep.notes.empty() ? "" : " | " + fmt::format("{}", fmt::join(rep.notes, " | ")));
    }
  }
  if (args.verbose) {
    // The two tracks, east and north in metres, for plotting.
    for (std::size_t i = 0; i < reports.size(); ++i) {
      fmt::print("  track {:2} GPS {:8.2f} {:8.2f} est {:8.2f} {:8.2f}\n", i, gps_en[i].x(),
                 gps_en[i].y(), trajectory[i].position_enu_m.x(), trajectory[i].position_enu_m.y());
    }
    // Per pair against the GPS: the step's length ratio (estimate / GPS) and direction error of
    // the smoothed track; the registration tier, inliers, image rotation and the IBME heading
    // change; the heading of frame a the GPS course implies (course minus the IBME direction of
    // motion in a's level frame) against the estimate; the image's height ratio and the
    // filter's IBME scale and heading sigma. Then each loop closure's displacement (at the final
    // smoothed heading of its older keyframe and the final IBME scale) against the GPS.
    fmt::print("  per pair against the GPS (smoothed track):\n");
    const double scale = reports.back().solution.ibme_scale;
    for (std::size_t i = 1; i < reports.size(); ++i) {
      const FrameReport& rep = reports[i];
      const Eigen::Vector2d g = gps_en[i] - gps_en[i - 1];
      const Eigen::Vector2d e =
          trajectory[i].position_enu_m.head<2>() - trajectory[i - 1].position_enu_m.head<2>();
      std::string ibme = "not registered";
      if (rep.motion) {
        const double implied_heading_a = GpsImpliedHeadingDeg(g, rep.motion->displacement_level_m);
        ibme = fmt::format(
            "{} inl {:3} rot {:7.1f} dpsi {:7.1f} (smoothed {:7.1f}) hdg a {:6.1f} GPS-implied "
            "{:6.1f} (err {:6.1f}) hr {:.4f} k {:.3f}+-{:.3f} hdg sigma {:.1f}",
            KeypointMethodName(rep.registration.method_used), rep.registration.inliers,
            rep.registration.rotation_deg, rep.motion->heading_change_deg,
            WrapDeg180(trajectory[i].heading_deg - trajectory[i - 1].heading_deg),
            WrapDeg360(trajectory[i - 1].heading_deg), WrapDeg360(implied_heading_a),
            WrapDeg180(trajectory[i - 1].heading_deg - implied_heading_a), rep.motion->height_ratio,
            rep.solution.ibme_scale, rep.solution.ibme_scale_sigma, rep.solution.heading_sigma_deg);
      }
      fmt::print(
          "    {:2}->{:2} GPS {:5.1f} m @{:6.1f} est {:5.1f} m @{:6.1f} ratio {:5.2f} dir err "
          "{:6.1f} | {}\n",
          i - 1, i, g.norm(), WrapDeg360(HeadingDegOf(g)), e.norm(), WrapDeg360(HeadingDegOf(e)),
          g.norm() > 0.5 ? e.norm() / g.norm() : 0.0,
          g.norm() > 0.5 ? WrapDeg180(HeadingDegOf(e) - HeadingDegOf(g)) : 0.0, ibme);
      for (const LoopClosureReport& c : rep.closures) {
        const auto j = static_cast<std::size_t>(c.keyframe_id);
        const Eigen::Vector2d gc = gps_en[i] - gps_en[j];
        const Eigen::Vector2d ec =
            scale * EnFromLevel(trajectory[j].heading_deg) * c.motion.displacement_level_m;
        const double implied_heading_j = GpsImpliedHeadingDeg(gc, c.motion.displacement_level_m);
        fmt::print(
            "        closure {:2}->{:2}: {}{} inl {:3} GPS {:5.1f} m @{:6.1f} closure {:5.1f} m "
            "@{:6.1f} "
            "(miss {:5.1f} m) dpsi {:7.1f} (smoothed {:7.1f}) hr {:.4f}; hdg {} GPS-implied err "
            "{:6.1f}\n",
            j, i, c.registration.guided ? "guided " : "",
            KeypointTierName(c.registration.tier_used), c.inliers, gc.norm(),
            WrapDeg360(HeadingDegOf(gc)), ec.norm(), WrapDeg360(HeadingDegOf(ec)), (ec - gc).norm(),
            c.motion.heading_change_deg,
            WrapDeg180(trajectory[i].heading_deg - trajectory[j].heading_deg),
            c.motion.height_ratio, j,
            gc.norm() > 3 ? WrapDeg180(trajectory[j].heading_deg - implied_heading_j) : 0.0);
      }
    }
    // The reference's consistency with the images, by thirds of the flight: the GPS path length
    // over the estimated one (1 where the two agree on scale), and the climb the GPS altitude
    // records against the change of the height above ground the navigator used (the altimeter's,
    // or carried by the images' height ratios where there is none).
    std::string thirds;
    const std::size_t count = reports.size();
    for (std::size_t t = 0; t < 3; ++t) {
      const std::size_t lo = std::max<std::size_t>(1, t * count / 3);
      const std::size_t hi = (t + 1) * count / 3;
      std::size_t first_height = lo - 1;  // the first frame has no height yet without an altimeter
      while (first_height + 1 < hi && !(reports[first_height].height_agl_m > 0)) ++first_height;
      double g = 0;
      double e = 0;
      for (std::size_t i = lo; i < hi; ++i) {
        g += (gps_en[i] - gps_en[i - 1]).norm();
        e += (trajectory[i].position_enu_m.head<2>() - trajectory[i - 1].position_enu_m.head<2>())
                 .norm();
      }
      thirds += fmt::format(
          " frames {}-{}: path GPS/estimate {:.2f}, GPS climb {:+.1f} m, height used {:+.1f} m;",
          lo - 1, hi - 1, e > 0 ? g / e : 0.0, gps_up[hi - 1] - gps_up[first_height],
          reports[hi - 1].height_agl_m - reports[first_height].height_agl_m);
    }
    fmt::print("  by thirds:{}\n", thirds);
    // Whether the recorded GPS lags the images (a camera that writes the receiver's last fix):
    // the mean error against the GPS track shifted by a fraction of a frame. A minimum away from
    // 0 says the reference itself is late, and by how much.
    std::string line;
    for (double lag : {-0.5, 0.0, 0.5, 1.0, 1.5}) {
      double sum = 0;
      int n = 0;
      for (std::size_t i = 0; i < reports.size(); ++i) {
        const double j = static_cast<double>(i) + lag;
        if (j < 0 || j > static_cast<double>(reports.size() - 1)) continue;
        const auto j0 = static_cast<std::size_t>(j);
        const std::size_t j1 = std::min(j0 + 1, reports.size() - 1);
        const double f = j - static_cast<double>(j0);
        const Eigen::Vector2d g = (1 - f) * gps_en[j0] + f * gps_en[j1];
        sum += (trajectory[i].position_enu_m.head<2>() - g).norm();
        ++n;
      }
      line += fmt::format(" {:+.1f}: {:.1f} m", lag, n > 0 ? sum / n : 0.0);
    }
    fmt::print("  mean error against the GPS shifted by frames:{}\n", line);
    if (flight.timed_by_exposure) {
      double sum = 0;
      for (std::size_t i = 0; i < reports.size(); ++i) {
        sum += (trajectory[i].position_enu_m.head<2>() - raw_fix_en[i]).norm();
      }
      fmt::print(
          "  timed by the exposures (the fixes lag them, offset {:.0f} s): mean error {:.2f} m "
          "against the fixes as recorded\n",
          flight.exposure_offset_s, reports.empty() ? 0.0 : sum / reports.size());
    }
  }
  if (r.frames > 0) {
    r.mean_error_m = sum_error / r.frames;
    r.mean_error_causal_m = sum_error_causal / r.frames;
  }
  r.median_ibme_ms = Median(ibme_ms);
  r.median_frame_ms = Median(frame_ms);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--flight" && i + 1 < argc) {
      args.only = argv[++i];
    } else if (a == "--verbose") {
      args.verbose = true;
    } else if (a == "--no-compass") {
      args.no_compass = true;
    } else if (a == "--with-gps") {
      args.with_gps = true;
    } else if (a == "--min-overlap" && i + 1 < argc) {
      args.min_overlap = std::atof(argv[++i]);
    } else if (a == "--drop" && i + 2 < argc) {
      args.drop_first = std::atoi(argv[++i]);
      args.drop_last = std::atoi(argv[++i]);
    } else if (a == "--data" && i + 1 < argc) {
      args.data = argv[++i];
    } else {
      fmt::print(stderr,
                 "usage: perception_ibme [--flight NAME] [--verbose] [--no-compass] [--with-gps] "
                 "[--drop FIRST LAST] [--min-overlap F] [--data DIR]\n");
      return 2;
    }
  }
  spdlog::set_level(spdlog::level::warn);  // the replay's own log: its warnings only
  fmt::print("IBME benchmark: {} (GPS for the first two frames only: {}), compass {}\n", args.data,
             args.with_gps ? "no, GPS throughout" : "yes",
             args.no_compass ? "off" : "where the recorded heading is not GPS (Brighton Beach)");
  std::vector<FlightResult> results;
  for (const FlightConfig& config : kFlights) {
    if (!args.only.empty() && args.only != config.name) continue;
    if (args.verbose) fmt::print("{}:\n", config.name);
    if (auto r = RunFlight(config, args)) results.push_back(*r);
  }
  fmt::print(
      "\n{:15} {:>6} {:>9} {:>10} {:>11} {:>9} {:>11} {:>9} {:>11} {:>6} {:>8} {:>8} {:>4}\n",
      "flight", "frames", "dist m", "mean err m", "mean % dist", "final m", "final %", "causal %",
      "registered", "used", "IBME ms", "frame ms", "lc");
  for (const FlightResult& r : results) {
    fmt::print(
        "{:15} {:>6} {:>9.1f} {:>10.2f} {:>10.2f}% {:>9.2f} {:>10.2f}% {:>8.2f}% {:>4}/{:<2} "
        "{:>3.0f}% {:>6} {:>8.1f} {:>8.1f} {:>4}\n",
        r.flight, r.frames, r.distance_m, r.mean_error_m, 100 * r.mean_error_m / r.distance_m,
        r.final_error_m, 100 * r.final_error_m / r.distance_m,
        100 * r.mean_error_causal_m / r.distance_m, r.overlapping_registered, r.overlapping,
        r.overlapping > 0 ? 100.0 * r.overlapping_registered / r.overlapping : 0.0,
        r.overlapping_used, r.median_ibme_ms, r.median_frame_ms, r.loop_closures);
  }
  // Each flight against its targets: mean error <= 2 % of the distance (where the GPS can tell),
  // every frame estimated.
  fmt::print("\n{:15} {:>11} {:>8} {:>9} {:>14} {:>9} {:>12} {:>11} {:>6}\n", "flight",
             "mean % dist", "target", "estimated", "IBME ms (<=50)", "re-anchor", "place ms med",
             "place max", "result");
  bool all_pass = true;
  for (const FlightResult& r : results) {
    const double pct = 100 * r.mean_error_m / r.distance_m;
    const bool every_frame = r.frames == r.expected_frames;
    const bool ibme_fast = r.median_ibme_ms <= 50.0;
    const bool pass = every_frame && ibme_fast && (!r.held_to_target || pct <= 2.0);
    all_pass = all_pass && pass;
    fmt::print("{:15} {:>10.2f}% {:>8} {:>4}/{:<4} {:>14.1f} {:>9} {:>12.2f} {:>11.1f} {:>6}\n",
               r.flight, pct, r.held_to_target ? "<= 2%" : "end2end", r.frames, r.expected_frames,
               r.median_ibme_ms, fmt::format("{}/{}", r.relocalized, r.place_queries),
               r.median_place_ms, r.max_place_ms, pass ? "PASS" : "FAIL");
  }
  fmt::print(
      "(re-anchor: frames re-anchored by place recognition / frames it proposed keyframes for; "
      "place "
      "ms: thread CPU time per frame of the index -- adding the keyframe, and the query and its "
      "verifications where there was one)\n");
  return all_pass ? 0 : 1;
}
