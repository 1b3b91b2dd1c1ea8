#include "aeroasis/mission/flight_recording.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/time_format.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "aeroasis/vehicle/recorded_flight.hpp"

namespace aeroasis {
namespace {

// Writes each navigation frame with its pose and truth, and each activity's image.
class FlightRecordingObserver final : public FlightObserver {
 public:
  FlightRecordingObserver(std::filesystem::path out, const Scenario& scenario, double start_utc_s)
      : out_(std::move(out)), frame_(scenario.origin, scenario.body), start_utc_s_(start_utc_s) {}

  Status OnNavigationFrame(const CapturedImage& image, const Telemetry& tm,
                           const std::optional<NavigationEstimate>& nav,
                           const TrueVehicleState& truth) override {
    if (!recorder_) {
      if (!image.metadata.intrinsics) {
        return Fail(fmt::format("{}: camera.yaml: the navigation camera gave no intrinsics",
                                out_.string()));
      }
      auto made = FlightRecorder::Create(out_.string(), *image.metadata.intrinsics);
      if (!made) return tl::unexpected(made.error());
      recorder_ = std::move(*made);
    }
    RecordedFrame row;
    row.filename = fmt::format("NAV_{:05d}.jpg", recorder_->frames_written());
    // The onboard navigation solution, as a real flight's EXIF/telemetry logs; the truth goes to
    // truth.csv.
    row.position = nav ? nav->position : frame_.ToGeo(truth.position_enu_m);
    row.timestamp_s = start_utc_s_ + image.metadata.t;
    row.yaw_deg = tm.sensors.compass_heading_deg;
    row.height_agl_m = tm.sensors.laser_height_agl_m;
    row.pitch_deg = tm.sensors.inclinometer_pitch_deg;
    row.roll_deg = tm.sensors.inclinometer_roll_deg;
    if (nav) row.groundspeed_mps = nav->velocity_enu_mps.head<2>().norm();
    if (tm.sensors.anemometer) row.airspeed_mps = tm.sensors.anemometer->airspeed_mps;
    row.width_px = image.image.width;
    row.height_px = image.image.height;
    TruthRecord tr;
    tr.filename = row.filename;
    tr.t_s = image.metadata.t;
    tr.position = frame_.ToGeo(truth.position_enu_m);
    tr.position_enu_m = truth.position_enu_m;
    tr.velocity_enu_mps = truth.velocity_enu_mps;
    tr.attitude = truth.attitude;
    tr.airspeed_mps = truth.airspeed_mps;
    tr.height_agl_m = truth.height_agl_m;
    tr.wind_enu_mps = truth.wind_enu_mps;
    tr.battery_soc = truth.battery_soc;
    return recorder_->Record(image, row, tr);
  }

  Status OnActivityImage(const CommittedActivity& a, const CapturedImage& image,
                         const TrueVehicleState& truth) override {
    const std::string name = fmt::format("science/{}.jpg", a.id);
    std::error_code ec;
    std::filesystem::create_directories(out_ / "science", ec);
    if (ec) return Fail(fmt::format("{}: {}", (out_ / "science").string(), ec.message()));
    if (Status s = WriteImageFile(image.image, (out_ / name).string()); !s) return s;
    captures_.push_back(
        {{"activity", a.id},
         {"t", image.metadata.t},
         {"file", name},
         {"true_miss_distance_m", (truth.position_enu_m - frame_.ToEnu(a.target)).head<2>().norm()},
         {"tolerance_m", a.tolerance_m}});
    return {};
  }

  int frames() const { return recorder_ ? recorder_->frames_written() : 0; }
  const nlohmann::json& captures() const { return captures_; }

 private:
  std::filesystem::path out_;
  LocalFrame frame_;
  double start_utc_s_ = 0;
  std::optional<FlightRecorder> recorder_;
  nlohmann::json captures_ = nlohmann::json::array();
};

}  // namespace

Result<RecordedSimulation> RecordSimulatedFlight(const Scenario& scenario,
                                                 const std::string& out_dir, bool progress) {
  auto start_utc = ParseIso8601(scenario.start_utc);
  if (!start_utc) {
    return Fail(fmt::format("{}: start_utc: {}", scenario.source, start_utc.error().message));
  }
  const std::filesystem::path out(out_dir);
  FlightRecordingObserver recording(out, scenario, start_utc->seconds);
  MemoryEventSink statuses;
  MissionOptions options;
  options.out_dir = out_dir;
  options.progress = progress;
  options.navigation = MissionNavigation::kTelemetry;
  options.fly_scripted_route = true;
  options.onboard_science = false;
  options.observer = &recording;
  options.event_sink = &statuses;
  auto mission = RunMission(scenario, options);
  if (!mission) return tl::unexpected(mission.error());

  nlohmann::json activities = nlohmann::json::object();
  for (const EventRecord& r : statuses.records()) {
    const auto* st = std::get_if<ActivityStatusEvent>(&r.event);
    if (!st) continue;
    activities[st->id]["state"] = st->state;
    activities[st->id][st->state + "_at"] = r.t;
    if (!st->reason.empty()) activities[st->id]["reason"] = st->reason;
  }
  const nlohmann::json summary = {
      {"scenario", scenario.name},
      {"seed", scenario.seed},
      {"vehicle", scenario.vehicle_profile},
      {"mission_s", scenario.duration_s},
      {"frames", recording.frames()},
      {"distance_m", mission->distance_m},
      {"energy_used_wh", mission->energy_used_wh},
      {"battery_soc", mission->end_battery_soc},
      {"activities", activities},
      {"captures", recording.captures()},
  };
  if (Status s =
          WriteFileAtomically((out / "sim_summary.json").string(), JsonText(summary, 2) + "\n");
      !s) {
    return tl::unexpected(s.error());
  }
  return RecordedSimulation{recording.frames(), std::move(*mission)};
}

}  // namespace aeroasis
