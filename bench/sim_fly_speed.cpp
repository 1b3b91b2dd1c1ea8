// Speed of a whole simulated mission on the shipped path: the built `aeroasis fly` (the CLI's
// own wiring of the loop) flies a scenario pinned to one core, three times, and the figures are
// its real-time factor (mission seconds per wall second, and per CPU second of the process: the
// reliable one on a shared machine) beside the target, with the simulated cameras' share of the
// loop from its summary.json. `--baseline PATH` flies another build (say main's) in the same
// runs, alternating with this one, so both see the same machine.
// Target: field-demo >= 120x real time on one core, median of 3; the floor it must keep while
// the onboard stack grows: 60x.
#include <fmt/format.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/statistics.hpp"

namespace {

using aeroasis::Median;

namespace fs = std::filesystem;

constexpr double kTargetRealTimeFactor = 120.0;
constexpr double kFloorRealTimeFactor = 60.0;

struct Run {
  double mission_s = 0;
  double wall_s = 0;
  double cpu_s = 0;         // user + system of the process, all its threads
  double render_share = 0;  // the cameras' share of the loop's stages (summary.json)
};

// One `fly` in a child pinned to `core`; nullopt (with the reason printed) if it fails.
std::optional<Run> Fly(const std::string& binary, const std::string& scenario, int core,
                       const fs::path& out) {
  fs::remove_all(out);
  std::fflush(stdout);  // or the child's freopen would print what is buffered a second time
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    std::perror("fork");
    return std::nullopt;
  }
  if (pid == 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(core, &set);
    if (sched_setaffinity(0, sizeof(set), &set) != 0) {
      std::perror("sched_setaffinity");
      _exit(126);
    }
    if (std::freopen("/dev/null", "w", stdout) == nullptr ||
        std::freopen("/dev/null", "w", stderr) == nullptr) {
      _exit(126);
    }
    const std::string out_dir = out.string();
    execl(binary.c_str(), binary.c_str(), "fly", "--scenario", scenario.c_str(), "--out",
          out_dir.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    fmt::print(stderr, "{} fly --scenario {} failed (status {})\n", binary, scenario, status);
    return std::nullopt;
  }
  Run run;
  run.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  auto seconds = [](const timeval& tv) { return tv.tv_sec + 1e-6 * tv.tv_usec; };
  run.cpu_s = seconds(usage.ru_utime) + seconds(usage.ru_stime);
  std::ifstream in(out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(in, nullptr, false);
  if (summary.is_discarded() || !summary.contains("mission_s")) {
    fmt::print(stderr, "{}: no readable summary.json\n", out.string());
    return std::nullopt;
  }
  run.mission_s = summary["mission_s"].get<double>();
  double stages = 0, cameras = 0;
  for (const auto& [stage, s] : summary["wall_breakdown_s"].items()) {
    stages += s.get<double>();
    if (stage == "navigation camera" || stage == "science camera") cameras += s.get<double>();
  }
  run.render_share = stages > 0 ? cameras / stages : 0.0;
  fs::remove_all(out);
  return run;
}

void Report(const std::string& label, const std::vector<Run>& runs) {
  std::vector<double> wall_rtf, cpu_rtf, share, cpu;
  for (const Run& r : runs) {
    wall_rtf.push_back(r.mission_s / r.wall_s);
    cpu_rtf.push_back(r.mission_s / r.cpu_s);
    share.push_back(r.render_share);
    cpu.push_back(r.cpu_s);
  }
  const double w = Median(wall_rtf), c = Median(cpu_rtf);
  fmt::print("{}: median of {}: {:.0f} s mission, CPU {:.1f} s, rendering {:.0f} % of the loop\n",
             label, runs.size(), runs.front().mission_s, Median(cpu), 100 * Median(share));
  for (const auto& [what, x] : {std::pair{"wall", w}, std::pair{"CPU", c}}) {
    fmt::print(
        "  real-time factor per {:4} second  {:6.1f}x  target >= {:.0f}x  {}  floor >= {:.0f}x  "
        "{}\n",
        what, x, kTargetRealTimeFactor, x >= kTargetRealTimeFactor ? "PASS" : "FAIL",
        kFloorRealTimeFactor, x >= kFloorRealTimeFactor ? "PASS" : "FAIL");
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string binary = AEROASIS_CLI_PATH;
  std::string baseline;
  std::string scenario = "field-demo";
  int runs = 3;
  int core = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const std::string value = argv[i + 1];
    if (flag == "--aeroasis") {
      binary = value;
    } else if (flag == "--baseline") {
      baseline = value;
    } else if (flag == "--scenario") {
      scenario = value;
    } else if (flag == "--runs") {
      runs = std::max(1, std::atoi(value.c_str()));
    } else if (flag == "--core") {
      core = std::max(0, std::atoi(value.c_str()));
    } else {
      fmt::print(stderr,
                 "usage: {} [--aeroasis PATH] [--baseline PATH] [--scenario NAME] [--runs N] "
                 "[--core K]\n",
                 argv[0]);
      return 2;
    }
  }
  const fs::path scratch = fs::temp_directory_path() / fmt::format("sim_fly_speed_{}", getpid());
  fmt::print("fly --scenario {} pinned to core {}, {} runs each\n", scenario, core, runs);
  std::vector<Run> these, baselines;
  for (int i = 0; i < runs; ++i) {
    if (!baseline.empty()) {
      const auto b = Fly(baseline, scenario, core, scratch / "baseline");
      if (!b) return 1;
      baselines.push_back(*b);
      fmt::print("  baseline run {}: wall {:.1f} s, CPU {:.1f} s\n", i + 1, b->wall_s, b->cpu_s);
    }
    const auto r = Fly(binary, scenario, core, scratch / "this");
    if (!r) return 1;
    these.push_back(*r);
    fmt::print("  this build run {}: wall {:.1f} s, CPU {:.1f} s\n", i + 1, r->wall_s, r->cpu_s);
  }
  fs::remove_all(scratch);
  if (!baselines.empty()) Report("baseline " + baseline, baselines);
  Report("this build " + binary, these);
  if (!baselines.empty()) {
    std::vector<double> b_cpu, t_cpu;
    for (const Run& r : baselines) b_cpu.push_back(r.cpu_s);
    for (const Run& r : these) t_cpu.push_back(r.cpu_s);
    fmt::print("speed-up in CPU time (medians): {:.2f}x\n", Median(b_cpu) / Median(t_cpu));
  }
  return 0;
}
