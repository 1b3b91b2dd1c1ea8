#include "aeroasis/vehicle/replay_vehicle.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>
#include <vector>

#include "aeroasis/vehicle/camera_mount.hpp"
#include "aeroasis/vehicle/image_io.hpp"

namespace aeroasis {
namespace {

constexpr const char* kNotCommandable = "replay vehicle: a recorded flight cannot be commanded";
// Consumer GPS receivers quote a few metres horizontally; the recordings carry no per-fix sigma.
constexpr double kGpsHorizontalSigmaM = 3.0;

// The position of each frame at its exposure (see FramePosition).
std::vector<GeoPoint> PositionsAtExposures(const RecordedFlight& flight) {
  std::vector<GeoPoint> positions;
  positions.reserve(flight.frames.size());
  if (!flight.timed_by_exposure) {
    for (const RecordedFrame& f : flight.frames) positions.push_back(f.position);
    return positions;
  }
  // The fixes in time order, one per time stamp (a repeated stamp repeats the fix).
  std::vector<const RecordedFrame*> fixes;
  for (const RecordedFrame& f : flight.frames) fixes.push_back(&f);
  std::stable_sort(fixes.begin(), fixes.end(), [](const RecordedFrame* a, const RecordedFrame* b) {
    return a->timestamp_s < b->timestamp_s;
  });
  fixes.erase(std::unique(fixes.begin(), fixes.end(),
                          [](const RecordedFrame* a, const RecordedFrame* b) {
                            return a->timestamp_s == b->timestamp_s;
                          }),
              fixes.end());
  for (const RecordedFrame& f : flight.frames) {
    assert(f.exposure_time_s);  // timed_by_exposure says every frame has one
    const double t = *f.exposure_time_s + flight.exposure_offset_s;
    const auto after = std::lower_bound(
        fixes.begin(), fixes.end(), t,
        [](const RecordedFrame* fix, double time) { return fix->timestamp_s < time; });
    if (after == fixes.begin()) {
      positions.push_back(fixes.front()->position);
    } else if (after == fixes.end()) {
      positions.push_back(fixes.back()->position);
    } else {
      const GeoPoint& a = (*(after - 1))->position;
      const GeoPoint& b = (*after)->position;
      const double ta = (*(after - 1))->timestamp_s;
      const double w = (t - ta) / ((*after)->timestamp_s - ta);
      positions.push_back(GeoPoint{a.lat_deg + w * (b.lat_deg - a.lat_deg),
                                   a.lon_deg + w * (b.lon_deg - a.lon_deg),
                                   a.alt_m + w * (b.alt_m - a.alt_m)});
    }
  }
  return positions;
}

}  // namespace

ReplayVehicle::ReplayVehicle(RecordedFlight flight, std::vector<GeoPoint> positions)
    : flight_(std::move(flight)), positions_(std::move(positions)), frame_(positions_.front()) {}

Result<ReplayVehicle> ReplayVehicle::Open(const std::string& directory,
                                          const RecordedFlightOptions& options) {
  auto flight = ReadRecordedFlight(directory, options);
  if (!flight) return tl::unexpected(flight.error());
  assert(!flight->frames.empty());  // ReadRecordedFlight rejects a flight without frames
  std::vector<GeoPoint> positions = PositionsAtExposures(*flight);
  return ReplayVehicle(std::move(*flight), std::move(positions));
}

CommandAck ReplayVehicle::GoTo(const GoToCommand& /*command*/) { return {false, kNotCommandable}; }

CommandAck ReplayVehicle::StationKeep(const StationKeepCommand& /*command*/) {
  return {false, kNotCommandable};
}

CommandAck ReplayVehicle::ChangeAltitude(const AltitudeCommand& /*command*/) {
  return {false, kNotCommandable};
}

CommandAck ReplayVehicle::Hold() { return {false, kNotCommandable}; }
CommandAck ReplayVehicle::Land() { return {false, kNotCommandable}; }

MissionTime ReplayVehicle::FrameTime(std::size_t i) const {
  assert(i < flight_.frames.size());
  if (flight_.timed_by_exposure) {
    return *flight_.frames[i].exposure_time_s - *flight_.frames.front().exposure_time_s;
  }
  return flight_.frames[i].timestamp_s - flight_.frames.front().timestamp_s;
}

const GeoPoint& ReplayVehicle::FramePosition(std::size_t i) const {
  assert(i < positions_.size());
  return positions_[i];
}

std::optional<MissionTime> ReplayVehicle::NextFrameTime() const {
  if (released_ >= flight_.frames.size()) return std::nullopt;
  return FrameTime(released_);
}

std::optional<std::size_t> ReplayVehicle::current_frame() const {
  if (released_ == 0) return std::nullopt;
  return current_;
}

void ReplayVehicle::AdvanceTo(MissionTime t) {
  assert(std::isfinite(t) && t >= now_);
  now_ = t;
  const std::size_t before = released_;
  while (released_ < flight_.frames.size() && FrameTime(released_) <= t) ++released_;
  if (released_ == before) return;
  // A new time stamp is due (later than any released before, so all frames at it are among
  // the new ones): the current frame is the first at it, frames being sorted by time with equal
  // times in file order.
  current_ = released_ - 1;
  while (current_ > before && FrameTime(current_ - 1) == FrameTime(released_ - 1)) --current_;
  current_delivered_ = false;
}

Telemetry ReplayVehicle::GetTelemetry() const {
  Telemetry telemetry;
  telemetry.t = now_;
  telemetry.mode = GuidanceMode::kIdle;
  telemetry.sondes_remaining = 0;
  const auto index = current_frame();
  if (!index) return telemetry;
  const RecordedFrame& f = flight_.frames[*index];
  SensorReadings& s = telemetry.sensors;

  GpsFix gps;
  gps.position = FramePosition(*index);
  gps.horizontal_sigma_m = kGpsHorizontalSigmaM;
  // The recording has positions only. A central difference over the neighbours estimates the
  // velocity at this frame (the replay may look one frame ahead: it stands in for the receiver's
  // own Doppler velocity at the fix); at either end a one-sided difference is the best estimate.
  const std::size_t before = *index > 0 ? *index - 1 : *index;
  const std::size_t after = *index + 1 < flight_.frames.size() ? *index + 1 : *index;
  const double dt_s = FrameTime(after) - FrameTime(before);
  // dt is 0 for a single frame, or when the neighbours share a time stamp (a GPS slower than the
  // camera): no velocity is better than a division by zero.
  if (after != before && dt_s > 0) {
    gps.velocity_enu_mps =
        (frame_.ToEnu(FramePosition(after)) - frame_.ToEnu(FramePosition(before))) / dt_s;
  }
  s.gps = gps;
  s.compass_heading_deg = f.yaw_deg;
  s.inclinometer_pitch_deg = f.pitch_deg;
  s.inclinometer_roll_deg = f.roll_deg;
  s.laser_height_agl_m = f.height_agl_m;
  if (f.airspeed_mps) s.anemometer = AnemometerReading{*f.airspeed_mps, 0.0};
  return telemetry;
}

Result<SondeDescent> ReplayVehicle::ReleaseSonde() {
  return Fail("replay vehicle: a recorded flight carries no sondes");
}

Result<CapturedImage> ReplayVehicle::Capture(CameraId camera) {
  if (camera != CameraId::kNavigation) {
    return Fail("replay vehicle: recorded flight has no science camera");
  }
  if (released_ == 0) {
    return Fail(fmt::format(
        "replay vehicle ({}): no frame recorded yet at t={:.3f} s (advance to t >= 0 first)",
        flight_.directory, now_));
  }
  // The next frame at the same time stamp once this one was delivered; the last one again when
  // every frame at it has been.
  if (current_delivered_ && current_ + 1 < released_) ++current_;
  current_delivered_ = true;
  const std::size_t index = current_;
  const RecordedFrame& f = flight_.frames[index];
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
  m.t = FrameTime(index);
  m.frame_name = f.filename;
  m.intrinsics = flight_.intrinsics;
  m.rotation_body_from_camera = NadirRotationBodyFromCamera();
  m.gps_position = FramePosition(index);
  m.height_agl_m = f.height_agl_m;
  // Only a full attitude: a zero standing in for an unrecorded pitch or roll would look measured.
  if (f.yaw_deg && f.pitch_deg && f.roll_deg) {
    m.attitude = Attitude{*f.yaw_deg, *f.pitch_deg, *f.roll_deg};
  }
  return captured;
}

}  // namespace aeroasis
