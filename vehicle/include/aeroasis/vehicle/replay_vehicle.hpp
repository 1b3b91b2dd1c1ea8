#pragma once
#include <optional>
#include <string>

#include "aeroasis/vehicle/recorded_flight.hpp"
#include "aeroasis/vehicle/vehicle.hpp"

namespace aeroasis {

// A recorded flight behind the Vehicle interface. Mission time 0 is the first frame; AdvanceTo(t)
// releases every frame recorded at or before t, and the telemetry and the navigation-camera image
// are those of the latest released frame. It cannot be commanded: commands are rejected with a
// reason, and the science camera does not exist in a recording.
class ReplayVehicle final : public Vehicle {
 public:
  static Result<ReplayVehicle> Open(const std::string& directory);

  CommandAck GoTo(const GoToCommand& command) override;
  CommandAck StationKeep(const StationKeepCommand& command) override;
  CommandAck ChangeAltitude(const AltitudeCommand& command) override;
  CommandAck Hold() override;
  // The latest released frame, decoded; an error names the file when it is missing or corrupt.
  Result<CapturedImage> Capture(CameraId camera) override;
  Telemetry GetTelemetry() const override;
  void AdvanceTo(MissionTime t) override;
  const LocalFrame& frame() const override { return frame_; }

  const RecordedFlight& flight() const { return flight_; }
  std::size_t frame_count() const { return flight_.frames.size(); }
  // Mission time of frame i (its timestamp minus the first frame's).
  MissionTime FrameTime(std::size_t i) const;
  // The mission time of the next frame not yet released, if any.
  std::optional<MissionTime> NextFrameTime() const;
  // Index of the latest released frame, nullopt before the first one.
  std::optional<std::size_t> current_frame() const;

 private:
  ReplayVehicle(RecordedFlight flight, LocalFrame frame);
  RecordedFlight flight_;
  LocalFrame frame_;  // ENU origin at the first frame's GPS position
  std::size_t released_ = 0;
  MissionTime now_ = 0;
};

}  // namespace aeroasis
