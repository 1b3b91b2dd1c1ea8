#pragma once
// The supervisory control interface of the aerobot: what the executive can ask of the vehicle and
// what it gets back. Implemented by SimulatedAerobot (flight dynamics, wind, sensors, cameras) and
// by ReplayVehicle (a recorded flight), so the same onboard stack runs on both.
#include <Eigen/Core>
#include <string>
#include <vector>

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

// One reading of a sonde on its way down.
struct SondeSample {
  double since_release_s = 0;
  double alt_m = 0;
  Eigen::Vector2d wind_en_mps = Eigen::Vector2d::Zero();  // from its drift
  double air_density_kgpm3 = 0;
};

// A sonde's descent from the gondola to the surface, as it radios it up: where it landed, and a
// profile of the atmosphere below the aerobot -- the in-situ data no camera gives.
struct SondeDescent {
  MissionTime released_at_s = 0;
  GeoPoint release_position;
  GeoPoint landing_position;
  double descent_s = 0;
  double surface_elevation_m = 0;  // of the landing site, as the sonde's last altitude
  std::vector<SondeSample> profile;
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
  // Lands where it is and powers down (propulsion, payload and avionics): the least-power state,
  // which ends the mission. Every later command is refused.
  virtual CommandAck Land() = 0;
  virtual Result<CapturedImage> Capture(CameraId camera) = 0;
  // Drops one sonde where the vehicle is now. Errors: none left, or a vehicle that carries none.
  virtual Result<SondeDescent> ReleaseSonde() = 0;
  virtual Telemetry GetTelemetry() const = 0;

  // Brings the vehicle up to mission time t: a simulation integrates its dynamics, a replay
  // releases the recorded frames up to t. Time never goes backwards.
  virtual void AdvanceTo(MissionTime t) = 0;
  // The mission's local ENU frame.
  virtual const LocalFrame& frame() const = 0;
};

}  // namespace aeroasis
