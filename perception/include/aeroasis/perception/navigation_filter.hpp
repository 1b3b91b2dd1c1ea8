#pragma once
// The onboard navigation filter (visual_navigator.hpp feeds it frame by frame).
//
// NavigationFilter: an extended Kalman filter over position, velocity, the horizontal wind, the
// heading, and the scale error of image-based motion estimation, fusing the gyro (or a process
// model when there is none), compass, barometric altitude, anemometer airspeed, GPS when it is
// there, and IBME displacements. An IBME displacement is RELATIVE -- from the keyframe it was
// registered against -- so the filter carries a stochastic clone of the keyframe's position and
// heading and updates the pair jointly. Wind is what makes dead reckoning work: ground velocity
// minus air velocity, observed whenever IBME or GPS gives the ground velocity while the
// anemometer gives the air velocity; through a turn with no overlap, position then coasts on
// airspeed, heading and the last wind, and the solution says so (status kCoasting).

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/motion_estimation.hpp"
#include "aeroasis/vehicle/telemetry.hpp"

namespace aeroasis {

// What the navigation solution rests on right now.
enum class NavigationStatus {
  kTracked,   // an absolute (GPS) or image-based position update was applied within the last
              // tracked_timeout_s
  kCoasting,  // dead reckoning (airspeed, heading, wind, or the velocity process model) since
              // then, with the position uncertainty still below lost_position_sigma_m
  kLost,      // the position uncertainty exceeds lost_position_sigma_m, or no fix yet
};
const char* NavigationStatusName(NavigationStatus status);

struct NavigationSolution {
  MissionTime t = 0;
  GeoPoint position;
  Eigen::Vector3d position_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d::Zero();
  Eigen::Vector2d wind_en_mps = Eigen::Vector2d::Zero();  // the air's velocity over the ground
  double heading_deg = 0;                                 // clockwise from north
  double ibme_scale = 1;  // true displacement / IBME displacement, as estimated
  // One-sigma uncertainties (square roots of the covariance diagonal).
  Eigen::Vector3d position_sigma_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_sigma_mps = Eigen::Vector3d::Zero();
  Eigen::Vector2d wind_sigma_mps = Eigen::Vector2d::Zero();
  double heading_sigma_deg = 0;
  double ibme_scale_sigma = 0;
  NavigationStatus status = NavigationStatus::kLost;
  double seconds_since_tracked = 0;
};

// Every tunable of the filter with its default; sigmas are one standard deviation.
struct NavigationFilterOptions {
  // --- Process model ---------------------------------------------------------------------------
  // Velocity random walk, m/s per sqrt(s). Without an accelerometer in the loop this stands for
  // every manoeuvre: it must let a turn through a gap happen (a U-turn changes the velocity by
  // twice the ground speed in 15-20 s).
  double horizontal_accel_sigma_mps2 = 1.5;
  double vertical_accel_sigma_mps2 = 0.3;
  double wind_walk_sigma_mps = 0.05;  // wind random walk, m/s per sqrt(s)
  // Heading random walk without a gyro, deg per sqrt(s): turns of 40-100 degrees between frames
  // 2 s apart are ordinary (Caliterra), and the IBME heading change is what measures them.
  double heading_walk_sigma_dps = 20.0;
  double gyro_noise_sigma_dps = 0.2;  // with a gyro
  double scale_walk_sigma = 0.0005;   // IBME log-scale random walk per sqrt(s)
  // --- Initial uncertainty ---------------------------------------------------------------------
  double initial_velocity_sigma_mps = 5.0;
  double initial_wind_sigma_mps = 5.0;
  double initial_scale_sigma = 0.15;  // of the IBME log-scale (intrinsics and altimeter scale)
  // --- Measurements ----------------------------------------------------------------------------
  double compass_sigma_deg = 5.0;
  double baro_sigma_m = 2.0;
  double airspeed_sigma_mps = 0.5;
  double sideslip_sigma_deg = 5.0;
  double gps_velocity_sigma_mps = 0.5;
  bool use_gps_velocity = true;
  // Innovation gates (chi-square of the normalised innovation): beyond them a measurement is
  // rejected as an outlier (a compass fooled by the frame, a false registration).
  double gate_chi2_1dof = 10.8;  // 99.9 %
  double gate_chi2_2dof = 13.8;
  double gate_chi2_3dof = 16.3;
  // IBME has passed the registration's quality gate already; against a prediction that knows
  // no manoeuvre this gate only catches gross disagreement (about 7 sigma).
  double gate_chi2_motion = 60.0;
  // Without a gyro, a turn during a gap is seen only by the compass: when the heading is this
  // uncertain, a compass reading outside the gate resets the heading instead of being rejected.
  double heading_reset_sigma_deg = 15.0;
  // --- Status ----------------------------------------------------------------------------------
  double tracked_timeout_s = 0.5;
  double lost_position_sigma_m = 50.0;

  static const ParameterTable<NavigationFilterOptions>& Parameters();
  Status Validate(std::string_view source = "navigation_filter") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// How a measurement was used.
enum class UpdateOutcome {
  kApplied,
  kRejected,      // outside its innovation gate
  kHeadingReset,  // compass reading adopted outright (heading too uncertain to gate it)
  kUnavailable,   // the filter is not initialised, or the measurement was not finite
};
const char* UpdateOutcomeName(UpdateOutcome outcome);

class NavigationFilter {
 public:
  NavigationFilter(const LocalFrame& frame, NavigationFilterOptions options = {});
  ~NavigationFilter();
  NavigationFilter(NavigationFilter&&) noexcept;
  NavigationFilter& operator=(NavigationFilter&&) noexcept;

  const NavigationFilterOptions& options() const { return options_; }
  bool initialized() const;
  // Starts the filter at a position (ENU) with its horizontal sigma, and a heading with its sigma
  // (180 deg: unknown). The keyframe clone starts here too.
  void Initialize(MissionTime t, const Eigen::Vector3d& position_enu_m, double position_sigma_m,
                  double heading_deg, double heading_sigma_deg);

  // Propagates to time t (never backwards; an earlier t is a no-op), using the gyro's yaw rate
  // when given.
  void Predict(MissionTime t, const std::optional<ImuReading>& imu = std::nullopt);

  UpdateOutcome UpdateGps(const GpsFix& fix);
  UpdateOutcome UpdateCompass(double heading_deg);
  UpdateOutcome UpdateBaro(double altitude_m);
  UpdateOutcome UpdateAirspeed(const AnemometerReading& reading);
  // An IBME displacement from the current keyframe (the clone) to now.
  UpdateOutcome UpdateMotion(const GroundMotion& motion);
  // A horizontal position from outside (a loop closure: an older keyframe's smoothed position
  // plus the IBME displacement from it), with its covariance; counts as an image-based fix.
  UpdateOutcome UpdatePosition(MissionTime t, const Eigen::Vector2d& position_en_m,
                               const Eigen::Matrix2d& covariance);

  // Makes the current state the keyframe later IBME displacements refer to.
  void CloneKeyframe();
  // The filter's own estimate of the motion since the keyframe, in the keyframe's level frame
  // (forward, left) and heading change, with its covariance: the dead-reckoning "odometry" the
  // smoother uses across gaps.
  struct RelativeMotion {
    Eigen::Vector2d displacement_level_m = Eigen::Vector2d::Zero();
    double heading_change_deg = 0;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // (forward, left, dpsi rad)
  };
  RelativeMotion MotionSinceKeyframe() const;
  // Re-anchors the heading of the keyframe and of now (used once, when the first registered pair
  // and GPS fix the initial heading), keeping their difference.
  void SetHeading(double keyframe_heading_deg, double heading_deg, double sigma_deg);
  // Moves the position and heading estimates (now and keyframe) by a correction from the
  // smoother, leaving the covariance as it is.
  void ApplyCorrection(const Eigen::Vector2d& delta_en_m, double delta_heading_deg);
  // Sets the IBME scale estimate (a flight whose scale was fixed from a known baseline).
  void SetScale(double scale, double sigma);

  NavigationSolution Solution() const;

 private:
  LocalFrame frame_;
  NavigationFilterOptions options_;
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace aeroasis
