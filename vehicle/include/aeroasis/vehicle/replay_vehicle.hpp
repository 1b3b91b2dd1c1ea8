#pragma once
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/vehicle/recorded_flight.hpp"
#include "aeroasis/vehicle/vehicle.hpp"

namespace aeroasis {

// A recorded flight behind the Vehicle interface. Mission time 0 is the first frame; AdvanceTo(t)
// releases every frame recorded at or before t, and the telemetry and the navigation-camera image
// are those of the latest released frame. Frames that share the latest released time stamp (a
// GPS clock slower than the camera: Caliterra's IMG_9370 and IMG_9371) are all delivered, one
// per capture in file order: the first capture at that time returns the first of them, each
// further one the next, and once all are delivered a capture returns the last again. Telemetry
// follows the frame delivered. A capture after an advance past several time stamps sees only the
// newest, as a camera not triggered in between would. It cannot be commanded: commands are
// rejected with a reason, and the science camera does not exist in a recording.
class ReplayVehicle final : public Vehicle {
 public:
  static Result<ReplayVehicle> Open(const std::string& directory,
                                    const RecordedFlightOptions& options = {});

  CommandAck GoTo(const GoToCommand& command) override;
  CommandAck StationKeep(const StationKeepCommand& command) override;
  CommandAck ChangeAltitude(const AltitudeCommand& command) override;
  CommandAck Hold() override;
  CommandAck Land() override;
  // The current frame (see above), decoded; an error names the file when it is missing or
  // corrupt (the frame still counts as delivered, so the next capture moves on).
  Result<CapturedImage> Capture(CameraId camera) override;
  Result<SondeDescent> ReleaseSonde() override;
  Telemetry GetTelemetry() const override;
  void AdvanceTo(MissionTime t) override;
  const LocalFrame& frame() const override { return frame_; }

  const RecordedFlight& flight() const { return flight_; }
  std::size_t frame_count() const { return flight_.frames.size(); }
  // Mission time of frame i: its time stamp minus the first frame's, or its exposure time minus
  // the first frame's when the flight is timed by its exposures (RecordedFlight).
  MissionTime FrameTime(std::size_t i) const;
  // The GPS position at frame i's exposure: the recorded one, or when the recorded positions are
  // timed apart from the exposures (GPS fixes that lag them), the fixes interpolated linearly at
  // the exposure (held at the first or last fix outside them). GPS telemetry reports this.
  const GeoPoint& FramePosition(std::size_t i) const;
  // The mission time of the next frame not yet released, if any. Frames released together (one
  // time stamp) are not counted: a loop over FrameTime(i) captures each of them.
  std::optional<MissionTime> NextFrameTime() const;
  // Index of the frame the telemetry and the next capture are of: among the frames at the latest
  // released time stamp, the one being delivered; nullopt before the first frame.
  std::optional<std::size_t> current_frame() const;

 private:
  ReplayVehicle(RecordedFlight flight, std::vector<GeoPoint> positions);
  RecordedFlight flight_;
  std::vector<GeoPoint> positions_;  // FramePosition of each frame
  LocalFrame frame_;                 // ENU origin at the first frame's GPS position
  std::size_t released_ = 0;         // frames recorded at or before now_
  std::size_t current_ = 0;          // valid when released_ > 0
  bool current_delivered_ = false;   // whether a capture returned frame current_
  MissionTime now_ = 0;
};

}  // namespace aeroasis
