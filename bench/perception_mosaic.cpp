// Mosaicking speed and completeness against OpenCV's cv::Stitcher (target: faster than
// cv::Stitcher in SCANS mode on the same frames, measured side by side in one run, while keeping
// every frame).
//
// For each flight the frames are decoded once, before any timing. Then, alternately for each run:
//   - ours, on two threads (the vehicle's two cores: navigation, and the mosaic taking each frame
//     as navigation hands it over): the navigation pipeline as `aeroasis replay` runs it with GPS
//     (keypoints, registration, IBME, the filter and the smoother: the poses; without the
//     navigator's loop closures, which GPS makes moot and the mosaic's own overlap registrations
//     replace) and the mosaic (its own keypoints and overlap registrations, incremental
//     compositing, the Ceres refinement over all frames, gains, the final compositing and the
//     overview), from the decoded frames and their telemetry to the finished mosaic in memory.
//     The mosaic is handed the navigator's registration of each consecutive pair, accepted or
//     rejected (a pair the navigator could not register is not tried again);
//   - cv::Stitcher::create(SCANS)->stitch() on the same decoded frames, to its panorama in memory.
// Both run with OpenCV's default thread count. Wall-clock time, median over the runs (and the
// process's CPU time, all threads, steadier where the machine is shared); the frames
// each kept (the stitcher keeps the largest group of frames it could match, and says which through
// component(); ours renders every frame, placing the ones no registration reaches by their poses)
// and the size of what each produced.
//
// Two configurations of ours are timed (see RunFlight): the navigator as the replay runs it, less
// its loop closures; and "fast", also without its last-resort fine SIFT. The seams of each are
// checked at the correspondences of every consecutive pair the first navigator registered: the
// ground distance between where the mosaic's final poses put the two ends (a variant that lost a
// pair's registration shows there whether its mosaic still lines the two frames up).
//
// --breakdown first runs the two halves of ours apart, one after the other: the navigator alone
// (naming its slowest frames) and the mosaic alone on what the navigator handed over.
//
// Usage: perception_mosaic [--flight seneca_a|caliterra|brighton_beach|all] [--runs N]
//                          [--frames N] [--no-stitcher] [--breakdown] [--out DIR] [--data DIR]
// Default: seneca_a, its 40 frames, 3 runs. --out writes our products and the stitcher's panorama
// after the timed runs.
#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/stitching.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/perception/frame_pose.hpp"
#include "aeroasis/perception/mosaic.hpp"
#include "aeroasis/perception/navigation_filter.hpp"
#include "aeroasis/vehicle/replay_vehicle.hpp"

namespace {

using namespace aeroasis;  // NOLINT: a benchmark program

// The same per-flight settings as bench/perception_ibme.cpp: the gimbal, whether the recorded
// yaw may serve as a compass. The intrinsics are the flight's own, as `aeroasis replay` finds them.
struct FlightConfig {
  const char* folder;
  bool camera_stabilized;
  bool compass;
};

constexpr FlightConfig kFlights[] = {
    {"seneca_a", false, false},
    {"caliterra", false, false},
    {"brighton_beach", true, true},
};

struct Args {
  std::string only = "seneca_a";
  int runs = 3;
  int frames = 40;
  bool stitcher = true;
  bool breakdown = false;
  std::string out;
  std::string data = AEROASIS_SHARED_DATA_DIR "/aerial";
};

double NowMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Recorded {
  std::vector<CapturedImage> images;
  std::vector<Telemetry> telemetry;
};

struct OursResult {
  double ms = 0;
  double cpu_ms = 0;
  double navigation_ms = 0;   // of which the navigator
  double median_ibme_ms = 0;  // per frame, the navigator's own (thread CPU) figures
  double median_frame_ms = 0;
  int frames_kept = 0;
  int width = 0, height = 0;
  double metres_per_pixel = 0;
  MosaicSummary summary;
  // The seams: for each reference pair (frame index - 1, frame index), the mean ground distance
  // between where the final poses put the two ends of its correspondences, metres.
  std::vector<std::pair<std::size_t, double>> seams;
};

// The yardstick the mosaic's seams are measured with: the correspondences of a consecutive pair
// (index - 1, index) the default navigator registered, inliers of its accepted homography. A
// mosaic that did not use them (a variant whose navigator could not register the pair) shows
// whether the poses and its own registrations still line the two frames up.
struct SeamReference {
  std::size_t index = 0;
  std::vector<Eigen::Vector2d> a, b;
};

VisualNavigatorOptions NavigatorOptions(const FlightConfig& config, const RecordedFlight& flight) {
  VisualNavigatorOptions options;
  options.use_compass = config.compass;
  options.camera_stabilized = config.camera_stabilized;
  options.motion.tilt_prior_sigma_deg = config.camera_stabilized ? 1.0 : 3.0;
  // With GPS the navigator's loop closures add nothing to the georeference, and the mosaic makes
  // its own registrations between overlapping frames: they are off here.
  options.max_loop_closures_per_frame = 0;
  options.max_loop_closures_when_coasting = 0;
  options.intrinsics = flight.intrinsics;
  return options;
}

// Gives the mosaic the navigator's smoothed trajectory as the refinement's priors, frame by frame
// where the trajectory has the frame (by name).
void ApplySmoothedTrajectory(const std::vector<TrajectoryPoint>& trajectory,
                             MosaicBuilder* mosaic) {
  std::map<std::string, const TrajectoryPoint*> smoothed;
  for (const TrajectoryPoint& p : trajectory) smoothed[p.frame_name] = &p;
  for (std::size_t i = 0; i < mosaic->frame_count(); ++i) {
    FramePose pose = mosaic->pose(i);
    const auto it = smoothed.find(pose.frame_name);
    if (it == smoothed.end()) continue;
    ApplyTrajectoryPoint(*it->second, &pose);
    mosaic->UpdatePose(i, pose);
  }
}

// `seam_reference`: filled by the first call, with the navigator's correspondences of each
// consecutive pair it registered; every call then measures its mosaic's seams with them.
std::optional<OursResult> RunOurs(const LocalFrame& frame, const VisualNavigatorOptions& options,
                                  const Recorded& recorded, const std::string& out_dir,
                                  std::vector<SeamReference>* seam_reference) {
  const bool fill_reference = seam_reference->empty();
  const double start = NowMs();
  const double cpu_start = (1e3 * ProcessCpuSeconds());
  auto navigator = VisualNavigator::Create(frame, options);
  auto mosaic = MosaicBuilder::Create(frame, {});
  if (!navigator || !mosaic) return std::nullopt;
  double navigation_ms = 0;
  std::vector<double> ibme_ms, frame_ms;
  FramePoseStream stream(options);
  std::vector<std::string> dropped;
  // Two threads, as the vehicle's two cores would run it: navigation, and the mosaic taking each
  // frame as navigation hands it over (a queue between them).
  std::deque<FramePoseStream::Ready> queue;
  bool done = false;
  std::mutex mutex;
  std::condition_variable ready_or_done;
  std::thread mapper([&] {
    while (true) {
      std::unique_lock lock(mutex);
      ready_or_done.wait(lock, [&] { return !queue.empty() || done; });
      if (queue.empty()) return;
      FramePoseStream::Ready ready = std::move(queue.front());
      queue.pop_front();
      lock.unlock();
      const Registration* pair = ready.PairRegistration();
      if (fill_reference && pair != nullptr && pair->accepted()) {
        seam_reference->push_back({mosaic->frame_count(), pair->points_a, pair->points_b});
      }
      auto added = mosaic->AddFrame(ready.image.image, ready.pose, pair);
      if (!added) {
        fmt::print(stderr, "  mosaic: {}\n", added.error().message);
        continue;
      }
    }
  });
  for (std::size_t i = 0; i < recorded.images.size(); ++i) {
    const double t0 = NowMs();
    auto report = navigator->ProcessFrame(recorded.images[i], recorded.telemetry[i]);
    navigation_ms += NowMs() - t0;
    if (!report) {
      fmt::print(stderr, "  navigator: {}\n", report.error().message);
      continue;
    }
    ibme_ms.push_back(report->ibme_ms);
    frame_ms.push_back(report->processing_ms);
    auto ready = stream.Push(recorded.images[i], *report, &dropped);
    {
      const std::lock_guard lock(mutex);
      for (auto& r : ready) queue.push_back(std::move(r));
    }
    ready_or_done.notify_one();
  }
  stream.Finish(&dropped);
  {
    const std::lock_guard lock(mutex);
    done = true;
  }
  ready_or_done.notify_one();
  mapper.join();
  for (const auto& d : dropped) fmt::print(stderr, "  dropped: {}\n", d);
  ApplySmoothedTrajectory(navigator->Trajectory(), &*mosaic);
  auto summary = mosaic->Finish();
  if (!summary) {
    fmt::print(stderr, "  mosaic: {}\n", summary.error().message);
    return std::nullopt;
  }
  OursResult r;
  r.ms = NowMs() - start;
  r.cpu_ms = (1e3 * ProcessCpuSeconds()) - cpu_start;
  r.navigation_ms = navigation_ms;
  r.median_ibme_ms = Median(ibme_ms);
  r.median_frame_ms = Median(frame_ms);
  r.frames_kept = summary->frames_rendered;
  r.width = summary->overview.width_px;
  r.height = summary->overview.height_px;
  r.metres_per_pixel = summary->overview.metres_per_pixel;
  r.summary = *summary;
  for (const SeamReference& ref : *seam_reference) {
    if (ref.index >= mosaic->frame_count()) continue;
    const FramePose& a = mosaic->pose(ref.index - 1);
    const FramePose& b = mosaic->pose(ref.index);
    double sum_m = 0;
    int n = 0;
    for (std::size_t k = 0; k < ref.a.size(); ++k) {
      const auto ga = a.GroundPoint(ref.a[k], 1);
      const auto gb = b.GroundPoint(ref.b[k], 1);
      if (!ga || !gb) continue;
      sum_m += (*ga - *gb).norm();
      ++n;
    }
    if (n > 0) r.seams.push_back({ref.index, sum_m / n});
  }
  if (!out_dir.empty()) {
    if (auto s = mosaic->WriteProducts(out_dir); !s) {
      fmt::print(stderr, "  {}\n", s.error().message);
    }
  }
  return r;
}

// The two halves of ours apart, one after the other on one thread each: the navigator alone
// (its slowest frames named), then the mosaic alone on the frames and poses it handed over.
void RunBreakdown(const LocalFrame& frame, const VisualNavigatorOptions& options,
                  const Recorded& recorded) {
  auto navigator = VisualNavigator::Create(frame, options);
  if (!navigator) return;
  FramePoseStream stream(options);
  std::vector<std::string> dropped;
  std::vector<FramePoseStream::Ready> ready;
  std::vector<std::pair<double, std::string>> slow;
  const double nav_start = NowMs();
  const double nav_cpu_start = (1e3 * ProcessCpuSeconds());
  for (std::size_t i = 0; i < recorded.images.size(); ++i) {
    const double t0 = NowMs();
    auto report = navigator->ProcessFrame(recorded.images[i], recorded.telemetry[i]);
    const double ms = NowMs() - t0;
    if (!report) continue;
    slow.emplace_back(ms, fmt::format("{} ({}{})", report->frame_name,
                                      KeypointMethodName(report->registration.method_used),
                                      report->registered ? "" : ", not registered"));
    for (auto& r : stream.Push(recorded.images[i], *report, &dropped))
      ready.push_back(std::move(r));
  }
  stream.Finish(&dropped);
  const double nav_ms = NowMs() - nav_start;
  const double nav_cpu_ms = (1e3 * ProcessCpuSeconds()) - nav_cpu_start;
  std::sort(slow.rbegin(), slow.rend());
  fmt::print("  breakdown: navigator alone {:.0f} ms (CPU {:.0f} ms); slowest frames:", nav_ms,
             nav_cpu_ms);
  for (std::size_t i = 0; i < std::min<std::size_t>(5, slow.size()); ++i) {
    fmt::print(" {:.0f} ms {};", slow[i].first, slow[i].second);
  }
  fmt::print("\n");
  auto mosaic = MosaicBuilder::Create(frame, {});
  if (!mosaic) return;
  const double add_start = NowMs();
  const double mosaic_cpu_start = (1e3 * ProcessCpuSeconds());
  for (const auto& r : ready) {
    (void)mosaic->AddFrame(r.image.image, r.pose, r.PairRegistration());
  }
  const double add_ms = NowMs() - add_start;
  ApplySmoothedTrajectory(navigator->Trajectory(), &*mosaic);
  const double finish_start = NowMs();
  auto summary = mosaic->Finish();
  const double finish_ms = NowMs() - finish_start;
  const double mosaic_cpu_ms = (1e3 * ProcessCpuSeconds()) - mosaic_cpu_start;
  if (!summary) return;
  fmt::print(
      "  breakdown: mosaic alone {:.0f} ms (CPU {:.0f} ms): adding {} frames {:.0f} ms, finish "
      "{:.0f} ms (refinement CPU {:.0f} ms)\n",
      add_ms + finish_ms, mosaic_cpu_ms, ready.size(), add_ms, finish_ms, summary->refinement_ms);
}

struct StitcherResult {
  double ms = 0;
  double cpu_ms = 0;
  int status = 0;
  int frames_kept = 0;
  int width = 0, height = 0;
};

StitcherResult RunStitcher(const std::vector<cv::Mat>& frames, const std::string& out_path) {
  StitcherResult r;
  cv::Ptr<cv::Stitcher> stitcher = cv::Stitcher::create(cv::Stitcher::SCANS);
  cv::Mat panorama;
  const double start = NowMs();
  const double cpu_start = (1e3 * ProcessCpuSeconds());
  const cv::Stitcher::Status status = stitcher->stitch(frames, panorama);
  r.ms = NowMs() - start;
  r.cpu_ms = (1e3 * ProcessCpuSeconds()) - cpu_start;
  r.status = static_cast<int>(status);
  r.frames_kept = status == cv::Stitcher::OK ? static_cast<int>(stitcher->component().size()) : 0;
  r.width = panorama.cols;
  r.height = panorama.rows;
  if (!out_path.empty() && !panorama.empty()) cv::imwrite(out_path, panorama);
  return r;
}

const char* StitcherStatusName(int status) {
  switch (status) {
    case cv::Stitcher::OK:
      return "OK";
    case cv::Stitcher::ERR_NEED_MORE_IMGS:
      return "ERR_NEED_MORE_IMGS";
    case cv::Stitcher::ERR_HOMOGRAPHY_EST_FAIL:
      return "ERR_HOMOGRAPHY_EST_FAIL";
    case cv::Stitcher::ERR_CAMERA_PARAMS_ADJUST_FAIL:
      return "ERR_CAMERA_PARAMS_ADJUST_FAIL";
  }
  return "unknown";
}

int RunFlight(const FlightConfig& config, const Args& args) {
  const std::string dir = args.data + "/" + config.folder;
  auto vehicle = ReplayVehicle::Open(dir);
  if (!vehicle) {
    fmt::print(stderr, "{}: {}\n", config.folder, vehicle.error().message);
    return 1;
  }
  const RecordedFlight& flight = vehicle->flight();
  if (!flight.intrinsics) {
    fmt::print(stderr, "{}: no camera intrinsics: {}\n", config.folder, flight.intrinsics_note);
    return 1;
  }
  Recorded recorded;
  std::vector<cv::Mat> mats;
  const std::size_t n = std::min<std::size_t>(vehicle->frame_count(), args.frames);
  for (std::size_t i = 0; i < n; ++i) {
    vehicle->AdvanceTo(vehicle->FrameTime(i));
    auto image = vehicle->Capture(CameraId::kNavigation);
    if (!image) {
      fmt::print(stderr, "  skipped: {}\n", image.error().message);
      continue;
    }
    recorded.telemetry.push_back(vehicle->GetTelemetry());
    const Image& im = image->image;
    cv::Mat m(im.height, im.width, im.channels == 1 ? CV_8UC1 : CV_8UC3,
              const_cast<std::uint8_t*>(im.pixels.data()));
    mats.push_back(m.clone());
    recorded.images.push_back(std::move(*image));
  }
  // Two configurations of ours: the navigator as the replay runs it (less its loop closures),
  // and "fast", also without the navigator's last-resort fine SIFT, which on Seneca's faint
  // fields costs a few hundred ms on the frames that need it: a pair it would have rescued is
  // then placed by the poses (GPS) and the mosaic's own registrations.
  struct Variant {
    const char* name;
    VisualNavigatorOptions options;
    std::vector<double> ms, nav_ms, cpu_ms;
    std::optional<OursResult> last;
  };
  std::vector<Variant> variants = {{"ours", NavigatorOptions(config, flight), {}, {}, {}},
                                   {"ours (fast)", NavigatorOptions(config, flight), {}, {}, {}}};
  variants[1].options.registration.fine_sift_fallback = false;
  fmt::print("{}: {} frames {}x{}, OpenCV threads {}, {} runs\n", config.folder,
             recorded.images.size(), mats.front().cols, mats.front().rows, cv::getNumThreads(),
             args.runs);
  if (args.breakdown) RunBreakdown(vehicle->frame(), variants[0].options, recorded);
  std::vector<double> stitcher_ms, stitcher_cpu_ms;
  std::optional<StitcherResult> stitched;
  std::vector<SeamReference> seam_reference;
  for (int run = 0; run < args.runs; ++run) {
    fmt::print("  run {}:", run + 1);
    for (Variant& v : variants) {
      auto o = RunOurs(vehicle->frame(), v.options, recorded, "", &seam_reference);
      if (!o) return 1;
      v.ms.push_back(o->ms);
      v.nav_ms.push_back(o->navigation_ms);
      v.cpu_ms.push_back(o->cpu_ms);
      v.last = o;
      fmt::print(" {} {:.0f} ms ({} frames kept);", v.name, o->ms, o->frames_kept);
    }
    if (args.stitcher) {
      const StitcherResult st = RunStitcher(mats, "");
      stitcher_ms.push_back(st.ms);
      stitcher_cpu_ms.push_back(st.cpu_ms);
      stitched = st;
      fmt::print(" cv::Stitcher {:.0f} ms ({}, {} frames kept)", st.ms,
                 StitcherStatusName(st.status), st.frames_kept);
    }
    fmt::print("\n");
  }
  const int frames = static_cast<int>(recorded.images.size());
  for (const Variant& v : variants) {
    const OursResult& o = *v.last;
    const MosaicSummary& s = o.summary;
    fmt::print(
        "  {:<12} median {:7.0f} ms (navigation {:.0f} ms, mosaic {:.0f} ms; CPU {:.0f} ms), kept "
        "{}/{} frames, "
        "overview {}x{} at {:.3f} m/px (rendered at {:.3f} m/px, {} tiles); pairs {} "
        "consecutive + {} overlap, refinement {} (pair RMS {:.2f} -> {:.2f} m)\n",
        v.name, Median(v.ms), Median(v.nav_ms), Median(v.ms) - Median(v.nav_ms), Median(v.cpu_ms),
        o.frames_kept, frames, o.width, o.height, o.metres_per_pixel, s.metres_per_pixel, s.tiles,
        s.consecutive_pairs_registered, s.overlap_pairs_registered, s.refinement_termination,
        s.pair_rms_before_m, s.pair_rms_after_m);
    fmt::print(
        "  {:<12} mosaic thread CPU: adding frames {:.0f} ms (keypoints and registrations {:.0f} "
        "ms), finish {:.0f} ms (refinement {:.0f} ms), compositing in both {:.0f} ms; navigator "
        "per frame: median {:.0f} ms (IBME {:.0f} ms)\n",
        "", s.add_frames_ms, s.registration_ms, s.finish_ms, s.refinement_ms, s.render_ms,
        o.median_frame_ms, o.median_ibme_ms);
    std::vector<double> seam_m;
    std::pair<std::size_t, double> worst{0, 0.0};
    for (const auto& seam : o.seams) {
      seam_m.push_back(seam.second);
      if (seam.second > worst.second) worst = seam;
    }
    const auto over_1m =
        std::count_if(seam_m.begin(), seam_m.end(), [](double m) { return m > 1; });
    fmt::print(
        "  {:<12} seams at the navigator's {} registered consecutive pairs: median {:.2f} m, worst "
        "{:.2f} m (frames {}-{}), {} over 1 m\n",
        "", seam_m.size(), Median(seam_m), worst.second, worst.first - 1, worst.first, over_1m);
  }
  if (stitched) {
    fmt::print(
        "  {:<12} median {:7.0f} ms (CPU {:.0f} ms), {}, kept {}/{} frames, panorama {}x{}\n",
        "cv::Stitcher", Median(stitcher_ms), Median(stitcher_cpu_ms),
        StitcherStatusName(stitched->status), stitched->frames_kept, frames, stitched->width,
        stitched->height);
    for (const Variant& v : variants) {
      fmt::print(
          "  ratio cv::Stitcher / {} = {:.2f}x (wall-clock medians, same frames, same run; CPU "
          "time {:.2f}x)\n",
          v.name, Median(stitcher_ms) / Median(v.ms), Median(stitcher_cpu_ms) / Median(v.cpu_ms));
    }
  }
  // The targets, for ours as the replay runs it: every frame kept, and faster than the Stitcher.
  bool pass = true;
  const auto verdict = [&](const char* what, const std::string& value, const char* target,
                           bool ok) {
    pass = pass && ok;
    fmt::print("  {:<15} {:42} {:>8}   target {:<6} {}\n", config.folder, what, value, target,
               ok ? "PASS" : "FAIL");
  };
  verdict("frames kept by ours", fmt::format("{}/{}", variants[0].last->frames_kept, frames), "all",
          variants[0].last->frames_kept == frames);
  if (stitched) {
    const double ratio = Median(stitcher_ms) / Median(variants[0].ms);
    verdict("cv::Stitcher / ours, wall-clock medians", fmt::format("{:.2f}x", ratio), "> 1x",
            ratio > 1);
  }
  if (!args.out.empty()) {
    const std::string out = args.out + "/" + config.folder;
    std::filesystem::create_directories(out);
    RunOurs(vehicle->frame(), variants[0].options, recorded, out, &seam_reference);
    if (args.stitcher) RunStitcher(mats, out + "/stitcher.jpg");
    fmt::print("  wrote {}\n", out);
  }
  return pass ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        fmt::print(stderr, "{} needs a value\n", name);
        std::exit(2);
      }
      return argv[++i];
    };
    if (!std::strcmp(argv[i], "--flight")) {
      args.only = value("--flight");
    } else if (!std::strcmp(argv[i], "--runs")) {
      args.runs = std::max(1, std::atoi(value("--runs")));
    } else if (!std::strcmp(argv[i], "--frames")) {
      args.frames = std::max(2, std::atoi(value("--frames")));
    } else if (!std::strcmp(argv[i], "--breakdown")) {
      args.breakdown = true;
    } else if (!std::strcmp(argv[i], "--no-stitcher")) {
      args.stitcher = false;
    } else if (!std::strcmp(argv[i], "--out")) {
      args.out = value("--out");
    } else if (!std::strcmp(argv[i], "--data")) {
      args.data = value("--data");
    } else {
      fmt::print(stderr,
                 "usage: perception_mosaic [--flight NAME|all] [--runs N] [--frames N] "
                 "[--no-stitcher] [--breakdown] [--out DIR] [--data DIR]\n");
      return 2;
    }
  }
  int code = 0;
  bool any = false;
  for (const FlightConfig& config : kFlights) {
    if (args.only != "all" && args.only != config.folder) continue;
    any = true;
    code |= RunFlight(config, args);
  }
  if (!any) {
    fmt::print(stderr, "no flight named {}\n", args.only);
    return 2;
  }
  return code;
}
