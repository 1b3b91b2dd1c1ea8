// `aeroasis sim`: flies a scenario's scripted route on the simulated aerobot through the executive
// and writes the flight as a recorded-flight folder (the format of ../shared/data/aerial/*), so a
// simulated flight replays exactly like a real one.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "aeroasis/core/event_log.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/run_folder.hpp"
#include "aeroasis/core/scenario.hpp"
#include "aeroasis/core/time_format.hpp"
#include "aeroasis/exec/executive.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "aeroasis/vehicle/recorded_flight.hpp"
#include "aeroasis/vehicle/simulated_aerobot.hpp"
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

CommittedActivity ToCommitted(const ScriptedActivity& s) {
  CommittedActivity a;
  a.id = s.id;
  a.observation_id = s.kind == ScriptedActivity::Kind::kImage ? s.id : "";
  a.target = s.target;
  a.tolerance_m = s.tolerance_m;
  a.airspeed_mps = s.airspeed_mps;
  a.duration_s = s.duration_s;
  a.radius_m = s.radius_m;
  switch (s.kind) {
    case ScriptedActivity::Kind::kTraverse:
      a.kind = ActivityKind::kTraverse;
      break;
    case ScriptedActivity::Kind::kImage:
      a.kind = ActivityKind::kImage;
      a.camera = CameraId::kScience;
      break;
    case ScriptedActivity::Kind::kStationKeep:
      a.kind = ActivityKind::kStationKeep;
      break;
    case ScriptedActivity::Kind::kAltitudeChange:
      a.kind = ActivityKind::kAltitudeChange;
      break;
  }
  return a;
}

int RunSim(const SimArgs& args) {
  auto scenario = LoadScenario(args.scenario);
  if (!scenario) {
    spdlog::error("{}", scenario.error().message);
    return 2;
  }
  if (args.duration_s > 0) scenario->duration_s = args.duration_s;
  if (args.seed) scenario->seed = *args.seed;
  auto start_utc = ParseIso8601(scenario->start_utc);
  if (!start_utc) {
    spdlog::error("{}: start_utc: {}", scenario->source, start_utc.error().message);
    return 2;
  }
  spdlog::info("scenario {} ({}), vehicle {}, seed {}, {:.0f} s", scenario->name, scenario->source,
               scenario->vehicle_profile, scenario->seed, scenario->duration_s);

  const LocalFrame frame(scenario->origin, scenario->body);
  spdlog::info("building terrain: {} {:.0f} m at {:.1f} m/cell", scenario->terrain.style,
               scenario->terrain.extent_m, scenario->terrain.resolution_m);
  auto terrain = MakeTerrain(scenario->terrain, frame, scenario->source);
  if (!terrain) {
    spdlog::error("{}", terrain.error().message);
    return 2;
  }
  auto shared_terrain = std::make_shared<const Terrain>(std::move(*terrain));
  auto aerobot = SimulatedAerobot::FromScenario(*scenario, shared_terrain);
  if (!aerobot) {
    spdlog::error("{}", aerobot.error().message);
    return 2;
  }
  SimulatedAerobot& vehicle = **aerobot;

  const std::filesystem::path out(args.out_dir);
  auto run_folder = RunFolder::Claim(args.out_dir, "sim", args.overwrite);
  if (!run_folder) {
    spdlog::error("{}", run_folder.error().message);
    return 2;
  }
  auto recorder =
      FlightRecorder::Create(out.string(), vehicle.camera(CameraId::kNavigation).intrinsics);
  if (!recorder) {
    spdlog::error("{}", recorder.error().message);
    return 2;
  }
  std::filesystem::create_directories(out / "science");
  auto events = EventLog::Open((out / "events.jsonl").string());
  if (!events) {
    spdlog::error("{}", events.error().message);
    return 2;
  }

  // Truth at each capture, to score the executive against what really happened.
  nlohmann::json captures = nlohmann::json::array();
  Executive executive({}, [&](const CommittedActivity& a, const CapturedImage& img) {
    const TrueVehicleState& truth = vehicle.truth();
    const double miss = (truth.position_enu_m - frame.ToEnu(a.target)).head<2>().norm();
    const std::string name = fmt::format("science/{}.jpg", a.id);
    if (auto s = WriteImageFile(img.image, (out / name).string()); !s) {
      spdlog::warn("{}", s.error().message);
    }
    captures.push_back({{"activity", a.id},
                        {"t", img.metadata.t},
                        {"file", name},
                        {"true_miss_distance_m", miss},
                        {"tolerance_m", a.tolerance_m}});
    events->Write(img.metadata.t, "capture",
                  {{"id", a.id},
                   {"camera", CameraIdName(img.metadata.camera)},
                   {"true_miss_distance_m", miss},
                   {"file", name}});
  });
  for (const ScriptedActivity& s : scenario->route) executive.Commit(ToCommitted(s));

  TelemetryNavigator navigator(frame);
  const double dt = 1.0 / executive.options().tick_rate_hz;
  const auto ticks = static_cast<long>(std::ceil(scenario->duration_s / dt));
  const long ticks_per_frame = std::max(1L, std::lround(scenario->nav_frame_interval_s / dt));
  long next_progress = 0;
  nlohmann::json activities = nlohmann::json::object();
  bool depleted_reported = false;
  for (long k = 0; k <= ticks; ++k) {
    const MissionTime t = k * dt;
    vehicle.AdvanceTo(t);
    const Telemetry tm = vehicle.GetTelemetry();
    const auto nav = navigator.Update(tm);
    if (nav) executive.Tick(t, vehicle, *nav);
    for (const ExecutiveMessage& m : executive.TakeMessages()) {
      if (const auto* st = std::get_if<ActivityStatus>(&m)) {
        nlohmann::json fields = {
            {"id", st->id}, {"state", ActivityStateName(st->state)}, {"reason", st->reason}};
        if (st->miss_distance_m) fields["estimated_miss_distance_m"] = *st->miss_distance_m;
        events->Write(st->t, "activity_status", fields);
        activities[st->id]["state"] = ActivityStateName(st->state);
        activities[st->id][std::string(ActivityStateName(st->state)) + "_at"] = st->t;
        if (!st->reason.empty()) activities[st->id]["reason"] = st->reason;
      }
    }
    if (vehicle.truth().battery_depleted && !depleted_reported) {
      depleted_reported = true;
      events->Write(t, "fault", {{"what", "battery depleted"}});
      spdlog::warn("t={:.0f} s: battery depleted", t);
    }
    if (k % ticks_per_frame == 0) {
      auto image = vehicle.Capture(CameraId::kNavigation);
      if (!image) {
        spdlog::error("navigation capture at t={:.1f} s: {}", t, image.error().message);
        return 1;
      }
      const TrueVehicleState& truth = vehicle.truth();
      RecordedFrame row;
      row.filename = fmt::format("NAV_{:05d}.jpg", recorder->frames_written());
      // The recorder logs the onboard navigation solution, as a real flight's EXIF/telemetry
      // does; the truth goes to truth.csv.
      row.position = nav ? nav->position : frame.ToGeo(truth.position_enu_m);
      row.timestamp_s = start_utc->seconds + t;
      row.yaw_deg = tm.sensors.compass_heading_deg;
      row.height_agl_m = tm.sensors.laser_height_agl_m;
      row.pitch_deg = tm.sensors.inclinometer_pitch_deg;
      row.roll_deg = tm.sensors.inclinometer_roll_deg;
      if (nav) row.groundspeed_mps = nav->velocity_enu_mps.head<2>().norm();
      if (tm.sensors.anemometer) row.airspeed_mps = tm.sensors.anemometer->airspeed_mps;
      row.width_px = image->image.width;
      row.height_px = image->image.height;
      TruthRecord tr;
      tr.filename = row.filename;
      tr.t_s = t;
      tr.position = frame.ToGeo(truth.position_enu_m);
      tr.position_enu_m = truth.position_enu_m;
      tr.velocity_enu_mps = truth.velocity_enu_mps;
      tr.attitude = truth.attitude;
      tr.airspeed_mps = truth.airspeed_mps;
      tr.height_agl_m = truth.height_agl_m;
      tr.wind_enu_mps = truth.wind_enu_mps;
      tr.battery_soc = truth.battery_soc;
      if (auto s = recorder->Record(*image, row, tr); !s) {
        spdlog::error("{}", s.error().message);
        return 1;
      }
    }
    if (k >= next_progress) {
      spdlog::info("t={:6.0f}/{:.0f} s  frames {}  battery {:.0f}%  flown {:.0f} m", t,
                   scenario->duration_s, recorder->frames_written(),
                   100 * vehicle.truth().battery_soc, vehicle.truth().distance_flown_m);
      next_progress += std::max(1L, ticks / 10);
    }
  }

  const TrueVehicleState& truth = vehicle.truth();
  nlohmann::json summary = {
      {"scenario", scenario->name},
      {"seed", scenario->seed},
      {"vehicle", scenario->vehicle_profile},
      {"mission_s", scenario->duration_s},
      {"frames", recorder->frames_written()},
      {"distance_m", truth.distance_flown_m},
      {"energy_used_wh", truth.energy_used_wh},
      {"battery_soc", truth.battery_soc},
      {"activities", activities},
      {"captures", captures},
  };
  std::ofstream(out / "sim_summary.json") << JsonText(summary, 2) << "\n";
  spdlog::info(
      "recorded flight written to {} ({} frames: poses.csv, truth.csv, camera.yaml); "
      "summary in {}",
      out.string(), recorder->frames_written(), (out / "sim_summary.json").string());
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
