// `aeroasis fly`: the full onboard autonomy on a simulated mission (see mission.hpp).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/run_folder.hpp"
#include "aeroasis/mission/mission.hpp"
#include "aeroasis/uplink/keys.hpp"
#include "cli_checks.hpp"
#include "commands.hpp"

namespace aeroasis::apps {
namespace {

struct FlyArgs {
  std::string scenario = "field-demo";
  std::optional<std::uint64_t> seed;
  std::string out_dir;
  bool overwrite = false;
  bool realtime = false;
  double duration_s = 0;  // 0: the scenario's
  double gps_outage_at_s = 0;
  double gps_outage_s = 0;
  double battery_loss_at_s = 0;
  double battery_loss_fraction = 0;
  double camera_failure_at_s = 0;
  double camera_failure_s = 0;
  std::string failed_camera = "both";
  double gust_at_s = 0;
  double gust_s = 0;
  double gust_speed_mps = MissionOptions{}.gust_speed_mps;
  std::optional<double> gust_from_deg;
  std::optional<double> storage_full_at_s;
  std::string uplink_dir;
  std::string uplink_key;
  std::string uplink_state;
};

int RunFly(const FlyArgs& args) {
  auto scenario = LoadScenario(args.scenario);
  if (!scenario) {
    spdlog::error("{}", scenario.error().message);
    return 2;
  }
  if (args.seed) scenario->seed = *args.seed;
  if (args.duration_s > 0) scenario->duration_s = args.duration_s;
  for (const auto& [flag, at_s] :
       {std::pair{"--gps-outage-at", args.gps_outage_at_s},
        std::pair{"--battery-loss-at", args.battery_loss_at_s},
        std::pair{"--camera-failure-at", args.camera_failure_at_s},
        std::pair{"--gust-at", args.gust_at_s},
        std::pair{"--storage-full-at", args.storage_full_at_s.value_or(0)}}) {
    if (at_s > scenario->duration_s) {
      spdlog::error(
          "{}: {:g} s is after the end of the mission ({:g} s): the fault would never happen", flag,
          at_s, scenario->duration_s);
      return 2;
    }
  }
  MissionOptions options;
  options.out_dir = args.out_dir.empty() ? fmt::format("out/{}", scenario->name) : args.out_dir;
  options.realtime = args.realtime;
  options.gps_outage_at_s = args.gps_outage_at_s;
  options.gps_outage_s = args.gps_outage_s;
  options.battery_loss_at_s = args.battery_loss_at_s;
  options.battery_loss_fraction = args.battery_loss_fraction;
  options.camera_failure_at_s = args.camera_failure_at_s;
  // A failure that lasts to the mission's end is one for good.
  options.camera_failure_s = args.camera_failure_s;
  if (args.camera_failure_s > 0 &&
      args.camera_failure_at_s + args.camera_failure_s >= scenario->duration_s) {
    options.camera_failure_s = std::numeric_limits<double>::infinity();
  }
  options.failed_cameras.clear();
  if (args.failed_camera != "science") options.failed_cameras.push_back(CameraId::kNavigation);
  if (args.failed_camera != "navigation") options.failed_cameras.push_back(CameraId::kScience);
  options.gust_at_s = args.gust_at_s;
  options.gust_s = args.gust_s;
  options.gust_speed_mps = args.gust_speed_mps;
  options.gust_from_deg = args.gust_from_deg;
  options.storage_full_at_s = args.storage_full_at_s;
  if (!args.uplink_dir.empty()) {
    auto key = LoadPublicKey(args.uplink_key);
    if (!key) {
      spdlog::error("{}", key.error().message);
      return 2;
    }
    if (key->mission != scenario->name) {
      spdlog::error("{}: mission: expected {} (the scenario flown), got {}", args.uplink_key,
                    scenario->name, key->mission);
      return 2;
    }
    options.uplink = UplinkSettings{args.uplink_dir, *key, {}, args.uplink_state};
  }
  // Claimed before anything is flown, and held to the end: the folder is this run's alone.
  auto run_folder = RunFolder::Claim(options.out_dir, "fly", args.overwrite);
  if (!run_folder) {
    spdlog::error("{}", run_folder.error().message);
    return 2;
  }
  spdlog::info("fly {} ({}), seed {}, {:.0f} s of mission, output {}", scenario->name,
               scenario->source, scenario->seed, scenario->duration_s, options.out_dir);
  spdlog::info("options: {}", DescribeMissionOptions(*scenario, options));
  auto result = RunMission(*scenario, options);
  if (!result) {
    spdlog::error("{}", result.error().message);
    return 2;
  }
  const std::filesystem::path out(options.out_dir);
  if (auto s = WriteFileAtomically((out / "summary.json").string(),
                                   JsonText(MissionSummaryJson(*result), 2) + "\n");
      !s) {
    spdlog::error("{}", s.error().message);
    return 1;
  }
  spdlog::info(
      "{} of {} goals achieved, science value {:.1f}, {:.0f} m flown, {:.1f} Wh, {:.1f} s "
      "wall ({:.0f}x real time)",
      result->goals_achieved, result->goals.size(), result->science_value, result->distance_m,
      result->energy_used_wh, result->wall_s, result->mission_s / std::max(1e-9, result->wall_s));
  spdlog::info("report: {}", (out / "report.html").string());
  return 0;
}

}  // namespace

void RegisterFlyCommand(CLI::App& app) {
  auto args = std::make_shared<FlyArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fly",
      "Fly a simulated mission with the full onboard autonomy (perception, analysis, "
      "planning, execution)");
  cmd->add_option("--scenario", args->scenario,
                  "embedded scenario name (field-demo, titan-huygens) or a scenario YAML file")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "override the scenario's seed (wind, sensors, cameras)")
      ->check(SeedNumber());
  cmd->add_option("--out", args->out_dir, "output folder (default: out/<scenario>)");
  AddOverwriteFlag(cmd, &args->overwrite);
  cmd->add_option("--duration", args->duration_s,
                  "mission seconds to fly (default: the scenario's)")
      ->check(NumberIn(kMinMissionDurationS, kMaxMissionDurationS, "s"));
  cmd->add_flag("--realtime", args->realtime, "pace the simulated clock to the wall clock");
  // A fault time after the mission's end is refused in RunFly, where the duration is known.
  CLI::Option* outage_at =
      cmd->add_option("--gps-outage-at", args->gps_outage_at_s,
                      "fault injection: start a GPS outage at this mission time (s)")
          ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  CLI::Option* outage =
      cmd->add_option("--gps-outage", args->gps_outage_s, "fault injection: outage length (s)")
          ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  CLI::Option* loss_at =
      cmd->add_option("--battery-loss-at", args->battery_loss_at_s,
                      "fault injection: lose battery capacity at this mission time (s)")
          ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  CLI::Option* loss =
      cmd->add_option("--battery-loss", args->battery_loss_fraction,
                      "fault injection: the fraction of the battery's capacity lost (0..1)")
          ->check(NumberIn(0, 1));
  CLI::Option* camera_at =
      cmd->add_option("--camera-failure-at", args->camera_failure_at_s,
                      "fault injection: the cameras stop giving frames at this mission time (s)")
          ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  CLI::Option* camera =
      cmd->add_option("--camera-failure", args->camera_failure_s,
                      "fault injection: how long the cameras give no frames (s); to the "
                      "mission's end or past it: for good")
          ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  cmd->add_option("--camera-failure-camera", args->failed_camera,
                  "fault injection: which camera fails (navigation, science, both)")
      ->check(OneOf({"navigation", "science", "both"}))
      ->capture_default_str()
      ->needs(camera);
  CLI::Option* gust_at = cmd->add_option("--gust-at", args->gust_at_s,
                                         "fault injection: a gust starts at this mission time (s)")
                             ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  CLI::Option* gust = cmd->add_option("--gust", args->gust_s, "fault injection: gust length (s)")
                          ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  cmd->add_option("--gust-speed", args->gust_speed_mps,
                  "fault injection: the gust's speed, added to the wind (m/s; the field "
                  "aerobot's maximum airspeed is 13)")
      ->check(NumberIn(0, 100, "m/s"))
      ->capture_default_str()
      ->needs(gust);
  cmd->add_option("--gust-from", args->gust_from_deg,
                  "fault injection: where the gust blows from (compass deg; default: the "
                  "scenario wind's direction)")
      ->check(NumberIn(0, 360, "deg"))
      ->needs(gust);
  cmd->add_option("--storage-full-at", args->storage_full_at_s,
                  "fault injection: the product store is full from this mission time (s): its "
                  "capacity becomes what it holds then")
      ->check(NumberIn(0, kMaxMissionDurationS, "s"));
  // A fault time without its size would inject nothing, silently.
  outage_at->needs(outage);
  loss_at->needs(loss);
  camera_at->needs(camera);
  gust_at->needs(gust);
  CLI::Option* uplink_key = cmd->add_option(
      "--uplink-key", args->uplink_key,
      "the ground's public key (aeroasis uplink keygen's uplink.pub) that verifies --uplink");
  cmd->add_option("--uplink", args->uplink_dir,
                  "a folder of signed uplink messages (aeroasis uplink sign), each taking effect "
                  "at its time")
      ->needs(uplink_key);
  uplink_key->needs("--uplink");
  cmd->add_option("--uplink-state", args->uplink_state,
                  "the uplink's sequence-window state file (default: OUT/uplink_window.state); "
                  "kept outside OUT it carries on from one flight to the next")
      ->needs("--uplink");
  cmd->callback([args] { SetExitCode(RunFly(*args)); });
}

}  // namespace aeroasis::apps
