// `aeroasis sim`: flies a scenario's scripted route on the simulated aerobot through the same
// onboard loop as `fly` and writes the flight as a recorded-flight folder (the format of
// ../shared/data/aerial/*), so a simulated flight replays exactly like a real one.
#include <spdlog/spdlog.h>

#include "aeroasis/core/run_folder.hpp"
#include "aeroasis/mission/flight_recording.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct SimArgs {
  std::string scenario = "field-demo";
  double duration_s = 0;  // 0: the scenario's own
  std::string out_dir = "out/sim";
  bool overwrite = false;
  std::optional<std::uint64_t> seed;
};

int RunSim(const SimArgs& args) {
  auto scenario = LoadScenario(args.scenario);
  if (!scenario) {
    spdlog::error("{}", scenario.error().message);
    return 2;
  }
  if (args.duration_s > 0) scenario->duration_s = args.duration_s;
  if (args.seed) scenario->seed = *args.seed;
  spdlog::info("scenario {} ({}), vehicle {}, seed {}, {:.0f} s", scenario->name, scenario->source,
               scenario->vehicle_profile, scenario->seed, scenario->duration_s);
  auto run_folder = RunFolder::Claim(args.out_dir, "sim", args.overwrite);
  if (!run_folder) {
    spdlog::error("{}", run_folder.error().message);
    return 2;
  }
  auto recorded = RecordSimulatedFlight(*scenario, args.out_dir, true);
  if (!recorded) {
    spdlog::error("{}", recorded.error().message);
    return 1;
  }
  spdlog::info(
      "recorded flight written to {} ({} frames: poses.csv, truth.csv, camera.yaml); summary in "
      "{}/sim_summary.json",
      args.out_dir, recorded->frames, args.out_dir);
  return 0;
}

}  // namespace

void RegisterSimCommand(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sim", "Fly a scenario's scripted route on the simulated aerobot and record the flight");
  cmd->add_option("--scenario", args->scenario,
                  "embedded scenario name (field-demo, titan-huygens) or a scenario YAML file")
      ->capture_default_str();
  cmd->add_option("--duration", args->duration_s,
                  "mission seconds to fly (default: the scenario's)")
      ->check(NumberIn(kMinMissionDurationS, kMaxMissionDurationS, "s"));
  cmd->add_option("--out", args->out_dir, "output folder for the recorded flight")
      ->capture_default_str();
  AddOverwriteFlag(cmd, &args->overwrite);
  cmd->add_option("--seed", args->seed, "override the scenario's seed (wind, sensors, cameras)")
      ->check(SeedNumber());
  cmd->callback([args] { SetExitCode(RunSim(*args)); });
}

}  // namespace aeroasis::apps
