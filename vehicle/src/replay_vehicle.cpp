#include "aeroasis/vehicle/replay_vehicle.hpp"

#include <fmt/format.h>

#include <cassert>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>
#include <vector>

#include "aeroasis/vehicle/camera.hpp"
#include "aeroasis/vehicle/image_io.hpp"

namespace aeroasis {
namespace {

constexpr const char* kNotCommandable = "replay vehicle: a recorded flight cannot be commanded";
// Consumer GPS receivers quote a few metres horizontally; the recordings carry no per-fix sigma.
constexpr double kGpsHorizontalSigmaM = 3.0;

}  // namespace

ReplayVehicle::ReplayVehicle(RecordedFlight flight, LocalFrame frame)
    : flight_(std::move(flight)), frame_(std::move(frame)) {}

Result<ReplayVehicle> ReplayVehicle::Open(const std::string& directory) {
  auto flight = ReadRecordedFlight(directory);
  if (!flight) return tl::unexpected(flight.error());
  assert(!flight->frames.empty());  // ReadRecordedFlight rejects a flight without frames
  LocalFrame local_frame(flight->frames.front().position);
  return ReplayVehicle(std::move(*flight), std::move(local_frame));
}

CommandAck ReplayVehicle::GoTo(const GoToCommand& /*command*/) { return {false, kNotCommandable}; }

CommandAck ReplayVehicle::StationKeep(const StationKeepCommand& /*command*/) {
  return {false, kNotCommandable};
}

CommandAck ReplayVehicle::ChangeAltitude(const AltitudeCommand& /*command*/) {
  return {false, kNotCommandable};
}

CommandAck ReplayVehicle::Hold() { return {false, kNotCommandable}; }

MissionTime ReplayVehicle::FrameTime(std::size_t i) const {
  assert(i < flight_.frames.size());
  return flight_.frames[i].timestamp_s - flight_.frames.front().timestamp_s;
}

std::optional<MissionTime> ReplayVehicle::NextFrameTime() const {
  if (released_ >= flight_.frames.size()) return std::nullopt;
  return FrameTime(released_);
}

std::optional<std::size_t> ReplayVehicle::current_frame() const {
  if (released_ == 0) return std::nullopt;
  return released_ - 1;
}

void ReplayVehicle::AdvanceTo(MissionTime t) {
  assert(std::isfinite(t) && t >= now_);
  now_ = t;
  while (released_ < flight_.frames.size() && FrameTime(released_) <= t) ++released_;
}

Telemetry ReplayVehicle::GetTelemetry() const {
  Telemetry telemetry;
  telemetry.t = now_;
  telemetry.mode = GuidanceMode::kIdle;
  const auto index = current_frame();
  if (!index) return telemetry;
  const RecordedFrame& f = flight_.frames[*index];
  SensorReadings& s = telemetry.sensors;

  GpsFix gps;
  gps.position = f.position;
  gps.horizontal_sigma_m = kGpsHorizontalSigmaM;
  // The recording has positions only. A central difference over the neighbours estimates the
  // velocity at this frame (the replay may look one frame ahead: it stands in for the receiver's
  // own Doppler velocity at the fix); at either end a one-sided difference is the best estimate.
  const std::size_t before = *index > 0 ? *index - 1 : *index;
  const std::size_t after = *index + 1 < flight_.frames.size() ? *index + 1 : *index;
  const double dt_s = flight_.frames[after].timestamp_s - flight_.frames[before].timestamp_s;
  // dt is 0 for a single frame, or when the neighbours share a time stamp (a GPS slower than the
  // camera): no velocity is better than a division by zero.
  if (after != before && dt_s > 0) {
    gps.velocity_enu_mps = (frame_.ToEnu(flight_.frames[after].position) -
                            frame_.ToEnu(flight_.frames[before].position)) /
                           dt_s;
  }
  s.gps = gps;
  s.compass_heading_deg = f.yaw_deg;
  s.inclinometer_pitch_deg = f.pitch_deg;
  s.inclinometer_roll_deg = f.roll_deg;
  s.laser_height_agl_m = f.height_agl_m;
  if (f.airspeed_mps) s.anemometer = AnemometerReading{*f.airspeed_mps, 0.0};
  return telemetry;
}

Result<CapturedImage> ReplayVehicle::Capture(CameraId camera) {
  if (camera != CameraId::kNavigation) {
    return Fail("replay vehicle: recorded flight has no science camera");
  }
  const auto index = current_frame();
  if (!index) {
    return Fail(fmt::format(
        "replay vehicle ({}): no frame recorded yet at t={:.3f} s (advance to t >= 0 first)",
        flight_.directory, now_));
  }
  const RecordedFrame& f = flight_.frames[*index];
  const std::filesystem::path path = std::filesystem::path(flight_.directory) / f.filename;
  auto image = ReadImageFile(path.string());
  if (!image) return tl::unexpected(image.error());
  if (f.width_px > 0 && f.height_px > 0 &&
      (image->width != f.width_px || image->height != f.height_px)) {
    return Fail(fmt::format("{}: decoded {}x{} but {} gives {}x{}", path.string(), image->width,
                            image->height, flight_.pose_source, f.width_px, f.height_px));
  }
  if (flight_.intrinsics && (image->width != flight_.intrinsics->width_px ||
                             image->height != flight_.intrinsics->height_px)) {
    return Fail(fmt::format("{}: decoded {}x{} but the camera intrinsics are for {}x{}",
                            path.string(), image->width, image->height,
                            flight_.intrinsics->width_px, flight_.intrinsics->height_px));
  }

  CapturedImage captured;
  captured.image = std::move(*image);
  ImageMetadata& m = captured.metadata;
  m.camera = CameraId::kNavigation;
  m.t = FrameTime(*index);
  m.frame_name = f.filename;
  m.intrinsics = flight_.intrinsics;
  m.rotation_body_from_camera = NadirRotationBodyFromCamera();
  m.gps_position = f.position;
  m.height_agl_m = f.height_agl_m;
  // Only a full attitude: a zero standing in for an unrecorded pitch or roll would look measured.
  if (f.yaw_deg && f.pitch_deg && f.roll_deg) {
    m.attitude = Attitude{*f.yaw_deg, *f.pitch_deg, *f.roll_deg};
  }
  return captured;
}

}  // namespace aeroasis
