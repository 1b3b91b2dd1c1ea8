// The whole replay against OpenCV's cv::Stitcher, and the onboard perception's cost per frame.
//
// For each flight, alternately for each run, side by side in one process:
//   - the whole `aeroasis replay DIR --quiet` as shipped (the built CLI as a child process, GPS
//     aided as a user replays it): decoding, navigation, mosaic, terrain, the onboard science on
//     its cadence, and every file written (mosaic.png/.tif, dem.tif, report.html, store/...);
//     its CPU time (user + system, all threads) from the child's rusage;
//   - cv::Stitcher::create(SCANS)->stitch() with OpenCV on one thread on the same frames, decoded
//     from the same files inside the timing; the process's CPU time.
// Target: replay faster than the stitcher (CPU time, median over the runs), per flight.
// Then, from the replay's summary.json (perception_cost_ms: thread CPU time of each stage on each
// frame), the whole onboard perception per frame -- registration, IBME, the filter, the smoother,
// the mosaic and the terrain -- against its target, <= 100 ms median per 1000x750 frame on one
// core; the products' work after the last frame (mosaic refinement, terrain bundle adjustment,
// files) is printed beside it, as the mean per frame with it included.
//
// Usage: perception_mosaic [--flight NAME|all] [--runs N] [--data DIR]
// Default: seneca_a (40 frames), 2 runs.
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/stitching.hpp>
#include <string>
#include <vector>

#include "aeroasis/core/statistics.hpp"
#include "aeroasis/vehicle/recorded_flight.hpp"

namespace {

using namespace aeroasis;  // NOLINT: a benchmark program
namespace fs = std::filesystem;

constexpr const char* kFlights[] = {"seneca_a", "caliterra", "brighton_beach", "seneca_c"};
constexpr double kPerFrameTargetMs = 100;

struct Args {
  std::string only = "seneca_a";
  int runs = 2;
  std::string data = AEROASIS_SHARED_DATA_DIR "/aerial";
};

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Timed {
  double cpu_s = 0;
  double wall_s = 0;
  bool ok = false;
};

// `aeroasis replay` as a child process; its CPU time from wait4's rusage.
Timed RunReplay(const std::string& flight, const fs::path& out) {
  Timed t;
  const double start = NowS();
  const pid_t pid = fork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) {
      dup2(null, 1);
      dup2(null, 2);
    }
    execl(AEROASIS_CLI_PATH, AEROASIS_CLI_PATH, "replay", flight.c_str(), "--quiet", "--overwrite",
          "--out", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  if (pid < 0 || wait4(pid, &status, 0, &usage) != pid) return t;
  t.wall_s = NowS() - start;
  const auto seconds = [](const timeval& tv) { return tv.tv_sec + 1e-6 * tv.tv_usec; };
  t.cpu_s = seconds(usage.ru_utime) + seconds(usage.ru_stime);
  t.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  return t;
}

struct StitcherRun {
  Timed time;
  int frames_kept = 0;
  std::string status;
};

StitcherRun RunStitcher(const std::vector<std::string>& files) {
  StitcherRun r;
  const double start = NowS();
  const double cpu_start = ProcessCpuSeconds();
  std::vector<cv::Mat> frames;
  for (const std::string& f : files) frames.push_back(cv::imread(f, cv::IMREAD_COLOR));
  cv::Ptr<cv::Stitcher> stitcher = cv::Stitcher::create(cv::Stitcher::SCANS);
  cv::Mat panorama;
  const cv::Stitcher::Status status = stitcher->stitch(frames, panorama);
  r.time.cpu_s = ProcessCpuSeconds() - cpu_start;
  r.time.wall_s = NowS() - start;
  r.time.ok = status == cv::Stitcher::OK;
  r.frames_kept = r.time.ok ? static_cast<int>(stitcher->component().size()) : 0;
  r.status = r.time.ok ? "OK" : fmt::format("failed ({})", static_cast<int>(status));
  return r;
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in, nullptr, false);
}

// Returns whether every target of the flight passed.
bool RunFlight(const std::string& name, const Args& args) {
  const std::string dir = args.data + "/" + name;
  auto flight = ReadRecordedFlight(dir);
  if (!flight) {
    fmt::print(stderr, "{}: {}\n", name, flight.error().message);
    return false;
  }
  std::vector<std::string> files;
  for (const RecordedFrame& f : flight->frames) files.push_back((fs::path(dir) / f.filename));
  const fs::path out = fs::temp_directory_path() / fmt::format("aeroasis_mosaic_{}", ::getpid());
  std::vector<double> replay_cpu, replay_wall, stitcher_cpu, stitcher_wall;
  StitcherRun last_stitcher;
  bool replay_ok = true;
  for (int run = 0; run < args.runs; ++run) {
    const Timed replay = RunReplay(dir, out);
    replay_ok = replay_ok && replay.ok;
    replay_cpu.push_back(replay.cpu_s);
    replay_wall.push_back(replay.wall_s);
    last_stitcher = RunStitcher(files);
    stitcher_cpu.push_back(last_stitcher.time.cpu_s);
    stitcher_wall.push_back(last_stitcher.time.wall_s);
    fmt::print(
        "  run {}: replay {:.2f} s CPU ({:.2f} s wall){}, stitcher {:.2f} s CPU ({:.2f} s "
        "wall)\n",
        run + 1, replay.cpu_s, replay.wall_s, replay.ok ? "" : " FAILED", last_stitcher.time.cpu_s,
        last_stitcher.time.wall_s);
  }
  const nlohmann::json summary = ReadJson(out / "summary.json");
  std::error_code ec;
  fs::remove_all(out, ec);
  if (!replay_ok || !summary.is_object() || !summary.contains("perception_cost_ms")) {
    fmt::print("{}: the replay failed\n", name);
    return false;
  }
  const double ours = Median(replay_cpu);
  const double theirs = Median(stitcher_cpu);
  const bool faster = ours < theirs;
  fmt::print(
      "{:15} {:>3} frames: whole replay {:6.2f} s CPU, cv::Stitcher (SCANS, 1 thread) {:6.2f} s "
      "CPU ({} of {} frames kept, {}): replay/stitcher {:.2f} (target < 1) {}\n",
      name, files.size(), ours, theirs, last_stitcher.frames_kept, files.size(),
      last_stitcher.status, ours / theirs, faster ? "PASS" : "FAIL");
  const nlohmann::json& c = summary["perception_cost_ms"];
  const double per_frame = c["median_per_frame"].get<double>();
  const bool fast = per_frame <= kPerFrameTargetMs;
  fmt::print(
      "{:15} onboard perception per frame (median, thread CPU): {:6.1f} ms = navigation {:.1f} + "
      "mosaic {:.1f} + terrain {:.1f} (medians); target <= {:.0f} ms {}\n",
      name, per_frame, c["median_navigation"].get<double>(), c["median_mosaic"].get<double>(),
      c["median_terrain"].get<double>(), kPerFrameTargetMs, fast ? "PASS" : "FAIL");
  fmt::print(
      "{:15} after the last frame: mosaic {:.0f} ms, terrain {:.0f} ms; mean per frame with them "
      "{:.1f} ms; science {:.0f} ms per analysed frame (mean)\n",
      name, c["mosaic_finish"].get<double>(), c["terrain_finish"].get<double>(),
      c["mean_per_frame_with_finish"].get<double>(),
      c["science_total"].get<double>() /
          std::max(1, summary["science"]["frames_analysed"].get<int>()));
  return faster && fast;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--flight" && i + 1 < argc) {
      args.only = argv[++i];
    } else if (a == "--runs" && i + 1 < argc) {
      args.runs = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--data" && i + 1 < argc) {
      args.data = argv[++i];
    } else {
      fmt::print(stderr, "usage: perception_mosaic [--flight NAME|all] [--runs N] [--data DIR]\n");
      return 2;
    }
  }
  cv::setNumThreads(1);  // the stitcher on one thread, as the replay runs OpenCV
  bool all_pass = true;
  for (const char* name : kFlights) {
    if (args.only != "all" && args.only != name) continue;
    all_pass = RunFlight(name, args) && all_pass;
  }
  return all_pass ? 0 : 1;
}
