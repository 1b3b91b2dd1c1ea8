#pragma once
// The supervisory control interface of the aerobot: what the executive can ask of the vehicle and
// what it gets back. Implemented by SimulatedAerobot (flight dynamics, wind, sensors, cameras) and
// by ReplayVehicle (a recorded flight), so the same onboard stack runs on both.
#include <string>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/vehicle/image.hpp"
#include "aeroasis/vehicle/telemetry.hpp"

namespace aeroasis {

struct GoToCommand {
  GeoPoint target;          // alt_m is the altitude to fly at
  double airspeed_mps = 0;  // commanded airspeed; 0 flies at the profile's cruise airspeed
};

struct StationKeepCommand {
  GeoPoint center;
  double radius_m = 0;
};

struct AltitudeCommand {
  double altitude_m = 0;
  double climb_rate_mps = 0;  // 0: the vehicle's default climb rate
};

struct CommandAck {
  bool accepted = false;
  std::string reason;  // why a command was rejected; empty when accepted
};

class Vehicle {
 public:
  virtual ~Vehicle() = default;

  virtual CommandAck GoTo(const GoToCommand& command) = 0;
  virtual CommandAck StationKeep(const StationKeepCommand& command) = 0;
  virtual CommandAck ChangeAltitude(const AltitudeCommand& command) = 0;
  // Keeps the current heading, airspeed and altitude, dropping any navigation target.
  virtual CommandAck Hold() = 0;
  virtual Result<CapturedImage> Capture(CameraId camera) = 0;
  virtual Telemetry GetTelemetry() const = 0;

  // Brings the vehicle up to mission time t: a simulation integrates its dynamics, a replay
  // releases the recorded frames up to t. Time never goes backwards.
  virtual void AdvanceTo(MissionTime t) = 0;
  // The mission's local ENU frame.
  virtual const LocalFrame& frame() const = 0;
};

}  // namespace aeroasis
