// Cost of the simulated cameras' frames on the shipped renderer (TerrainRenderer, one per
// simulator): a scenario's navigation and science cameras render frames along a straight pass at
// the scenario's start altitude over its terrain, with the small tilts and heading changes a
// flight gives, alternating the two cameras as a mission does. Figures: the median thread CPU
// time per frame of each camera beside its target, and a digest of every frame's pixels, so two
// builds' frames can be compared for identity (`--dump DIR` writes them as PGM/PPM files).
// Targets: field-demo's navigation frame <= 3.0 ms, science frame <= 30 ms of CPU.
#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/core/statistics.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/sim/camera.hpp"
#include "aeroasis/sim/terrain.hpp"

namespace {

using namespace aeroasis;

constexpr double kTargetNavFrameMs = 3.0;
constexpr double kTargetScienceFrameMs = 30.0;

double ThreadCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// FNV-1a over the pixels, chained across frames.
std::uint64_t Digest(std::uint64_t h, const Image& image) {
  for (const std::uint8_t p : image.pixels) {
    h ^= p;
    h *= 0x100000001b3ULL;
  }
  return h;
}

void Dump(const std::filesystem::path& dir, const std::string& name, const Image& image) {
  std::ofstream out(dir / name, std::ios::binary);
  out << (image.channels == 3 ? "P6" : "P5") << "\n"
      << image.width << " " << image.height << "\n255\n";
  out.write(reinterpret_cast<const char*>(image.pixels.data()),
            static_cast<std::streamsize>(image.pixels.size()));
}

int Usage(const std::string& why) {
  fmt::print(stderr,
             "{}\nusage: sim_render [--scenario NAME|PATH] [--frames N] [--dump DIR]\n"
             "  renders N frames of each camera (default 40) along a pass over the terrain\n",
             why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario_name = "field-demo";
  int frames = 40;
  std::string dump_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (i + 1 >= argc) return Usage("missing value after " + arg);
    if (arg == "--scenario") {
      scenario_name = argv[++i];
    } else if (arg == "--frames") {
      frames = std::atoi(argv[++i]);
      if (frames < 1 || frames > 10000) return Usage("--frames must be in [1, 10000]");
    } else if (arg == "--dump") {
      dump_dir = argv[++i];
    } else {
      return Usage("unknown option " + arg);
    }
  }
  auto scenario = LoadScenario(scenario_name);
  if (!scenario) {
    fmt::print(stderr, "{}\n", scenario.error().message);
    return 1;
  }
  const Scenario& s = *scenario;
  const LocalFrame frame(s.origin, s.body);
  auto terrain = MakeTerrain(s.terrain, frame, s.source);
  if (!terrain) {
    fmt::print(stderr, "{}\n", terrain.error().message);
    return 1;
  }
  if (!dump_dir.empty()) std::filesystem::create_directories(dump_dir);
  const CameraModel nav = CameraModel::DownLooking(s.nav_camera);
  const CameraModel science = CameraModel::DownLooking(s.science_camera);
  TerrainRenderer renderer(*terrain);
  Rng rng(s.seed);
  Rng noise = rng.Fork("camera-noise");

  // A pass across the middle 60 % of the map from west to east, heading wandering +-20 deg,
  // pitch and roll within 3 deg: where and how a mission's cameras look.
  const double altitude_m = s.start_altitude_m - s.origin.alt_m;
  const double half_m = 0.3 * (terrain->east_m() - terrain->west_m());
  std::vector<double> nav_s, science_s;
  std::uint64_t nav_digest = 0xcbf29ce484222325ULL;
  std::uint64_t science_digest = nav_digest;
  for (int f = 0; f < frames; ++f) {
    const double along = frames > 1 ? static_cast<double>(f) / (frames - 1) : 0.5;
    Pose pose;
    pose.position_enu_m = {-half_m + 2.0 * half_m * along, 0.2 * half_m * std::sin(7.0 * along),
                           altitude_m};
    pose.attitude = {90.0 + 20.0 * std::sin(5.0 * along), 3.0 * std::sin(11.0 * along),
                     3.0 * std::cos(13.0 * along)};
    for (const bool is_nav : {true, false}) {
      const double start = ThreadCpuS();
      const Image image = renderer.Render(is_nav ? nav : science, pose, &noise);
      (is_nav ? nav_s : science_s).push_back(ThreadCpuS() - start);
      std::uint64_t& digest = is_nav ? nav_digest : science_digest;
      digest = Digest(digest, image);
      if (!dump_dir.empty()) {
        Dump(dump_dir,
             fmt::format("{}_{:04d}.{}", is_nav ? "nav" : "science", f, is_nav ? "pgm" : "ppm"),
             image);
      }
    }
  }
  fmt::print("scenario {}: {} frames per camera at {:.0f} m over the terrain's plains\n", s.name,
             frames, s.start_altitude_m - s.terrain.base_elevation_m);
  bool pass = true;
  auto report = [&](const char* name, const CameraSpec& spec, const std::vector<double>& times,
                    double target_ms, std::uint64_t digest) {
    const double ms = 1e3 * Median(times);
    const bool ok = ms <= target_ms;
    pass = pass && ok;
    fmt::print(
        "  {:<10} {}x{}x{}: median {:7.2f} ms CPU per frame  target <= {:.1f} ms  {}  "
        "(frames digest {:016x})\n",
        name, spec.width_px, spec.height_px, spec.channels, ms, target_ms, ok ? "PASS" : "FAIL",
        digest);
  };
  report("navigation", s.nav_camera, nav_s, kTargetNavFrameMs, nav_digest);
  report("science", s.science_camera, science_s, kTargetScienceFrameMs, science_digest);
  return pass ? 0 : 1;
}
