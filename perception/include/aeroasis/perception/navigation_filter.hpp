#pragma once
// Onboard navigation.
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
//
// VisualNavigator: the pipeline that feeds it frame by frame -- keypoints, registration to the
// previous keyframe with the quality gate, IBME, the filter, loop closures against older
// keyframes that see the same ground, and the sliding-window pose-graph smoother whose result
// is fed back into the filter. The replay command and the benchmarks drive it the same way.
#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/image_registration.hpp"
#include "aeroasis/perception/motion_estimation.hpp"
#include "aeroasis/perception/place_recognition.hpp"
#include "aeroasis/perception/trajectory_smoother.hpp"
#include "aeroasis/vehicle/image.hpp"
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

// --- The pipeline --------------------------------------------------------------------------------

struct VisualNavigatorOptions {
  RegistrationOptions registration;
  MotionEstimationOptions motion;
  NavigationFilterOptions filter;
  SmootherOptions smoother;
  // GPS is used only for the first `gps_frames_when_denied` frames (position and the initial
  // heading), never after.
  bool gps_denied = false;
  int gps_frames_when_denied = 2;
  // The camera sits on a stabilising gimbal: the vehicle's pitch and roll do not tilt it.
  bool camera_stabilized = false;
  // The recorded heading may be used as a compass.
  bool use_compass = true;
  // Overrides the camera intrinsics of every frame (the recording's are missing or wrong).
  std::optional<CameraIntrinsics> intrinsics;
  // Loop closures: up to this many older keyframes whose ground footprint may overlap the new
  // frame's are registered against it, nearest first (0: none); more when the frame did not
  // register to its predecessor (coasting: that is when a closure is worth most). A footprint
  // centre within loop_closure_overlap times the footprint's shorter side, widened by twice the
  // horizontal position sigma, counts as possibly overlapping.
  int max_loop_closures_per_frame = 2;
  int max_loop_closures_when_coasting = 6;
  double loop_closure_overlap = 0.7;
  // Closure attempts register with ORB and coarse SIFT (never fine SIFT). On faint fields
  // the coarse SIFT tier is what finds most closures (Seneca: 47 closures with it, 17 without,
  // and half the error) at about 50 ms more a frame; these trade that back for time.
  bool loop_closure_orb_only = false;
  bool loop_closure_orb_only_when_tracked = false;
  // When the pair to the previous keyframe failed but loop closures placed the frame, register
  // that pair again (RegisterFramesGuided) around the homography composed of OTHER
  // registrations: this frame's closure to an older keyframe and the shortest chain of stored
  // registrations (consecutive pairs, closures) from the previous keyframe to that one. The
  // guided match recovers faint pairs whose true matches the ratio test lost among repeated
  // patterns (Seneca's IMG_0483 -> IMG_0484: 5 inliers unguided, 14 guided, within 2 deg of the
  // GPS course; 35 of its 36 overlapping pairs registered instead of 34). The result enters the
  // smoother as an image-motion factor (not the filter, which the closures already corrected).
  // The smoothed poses are no such prediction: they put that pair hundreds of pixels off. On by
  // default: it runs only on failed pairs, so it costs nothing on a tracked frame.
  bool guided_reregistration = true;
  // Recovery after an imaging gap or a lost track. Loop-closure candidates come from
  // the position estimate, which dead reckoning through a long gap (a turn no frame saw) can
  // leave hundreds of metres off, further than its uncertainty says. So when a frame registers
  // neither to the previous keyframe nor to any keyframe near the estimate, the place index
  // (place_recognition.hpp) over every keyframe in the store proposes those that look like it,
  // wherever they are; the first max_place_candidates (not tried already) are registered as loop
  // closures are, and the quality gate verifies them. Verified matches enter the smoother as loop
  // closures. When the best has at least relocalization_min_inliers, the filter is re-anchored
  // at the pose it implies (the older keyframe's smoothed pose and the registered motion) before
  // the frame becomes a keyframe, and the dead reckoning across the gap enters the smoother with
  // its covariance inflated until the match lies within its gate.
  bool place_recognition = true;
  PlaceRecognitionOptions places;
  int max_place_candidates = 3;
  int relocalization_min_inliers = 30;
  // Keypoints kept for closure candidates, at most this many MiB (the oldest go first); the
  // smoother's window bounds the count as well.
  double max_keyframe_store_mb = 128;
  // The height above ground of the first frame when the recording has no altimeter and GPS is
  // not there to measure it (0: take it from the first two GPS fixes and the first registration).
  double initial_height_agl_m = 0;

  static const ParameterTable<VisualNavigatorOptions>& Parameters();
  Status Validate(std::string_view source = "navigator") const;
  // "name=value ..." of the effective values, then each nested struct's, for the caller to log.
  std::string Describe() const;
};

// A loop closure the navigator registered (for diagnostics).
struct LoopClosureReport {
  int keyframe_id = 0;  // the older keyframe (its index among processed frames)
  int inliers = 0;
  GroundMotion motion;  // from the older keyframe to this frame
};

// What happened to one frame.
struct FrameReport {
  std::string frame_name;
  MissionTime t = 0;
  NavigationSolution solution;  // causal: what the vehicle knew right after this frame
  Registration registration;    // against the previous keyframe (status and reason if rejected)
  bool registered = false;      // accepted and turned into an IBME update
  std::optional<GroundMotion> motion;
  UpdateOutcome motion_outcome = UpdateOutcome::kUnavailable;
  int loop_closures = 0;                    // accepted registrations against older keyframes
  std::vector<LoopClosureReport> closures;  // the same, with their motions
  bool gps_used = false;
  double height_agl_m = 0;   // used for scaling (altimeter, or carried)
  double processing_ms = 0;  // thread CPU time spent on this frame (IBME, filter, smoother)
  double ibme_ms = 0;        // the part spent on keypoints, registration and motion estimation
  // Place recognition (asked when the frame did not register to the previous keyframe): the
  // keyframes the index proposed, those whose registration verified them (they are among
  // `closures`), whether the best one re-anchored the estimate, and the thread CPU time of the
  // query, the verifications and the indexing of this frame.
  int place_candidates = 0;
  int place_matches = 0;
  bool relocalized = false;
  double place_recognition_ms = 0;
  std::vector<std::string> notes;  // measurements rejected, heading resets, fallbacks
};

// A frame's final smoothed estimate (after all frames so far).
struct TrajectoryPoint {
  std::string frame_name;
  MissionTime t = 0;
  GeoPoint position;
  Eigen::Vector3d position_enu_m = Eigen::Vector3d::Zero();
  double heading_deg = 0;
  NavigationStatus status = NavigationStatus::kLost;
  int inliers = 0;
};

class VisualNavigator {
 public:
  // Errors: invalid options (naming the field).
  static Result<VisualNavigator> Create(const LocalFrame& frame, VisualNavigatorOptions options);
  ~VisualNavigator();
  VisualNavigator(VisualNavigator&&) noexcept;
  VisualNavigator& operator=(VisualNavigator&&) noexcept;

  // Telemetry between frames (a simulated vehicle's IMU, compass, baro, anemometer, GPS).
  void ProcessTelemetry(const Telemetry& telemetry);
  // One navigation-camera frame with the telemetry at its time. An error means the frame could
  // not be used at all (no intrinsics, unusable image); the caller reports it and goes on.
  Result<FrameReport> ProcessFrame(const CapturedImage& image, const Telemetry& telemetry);

  const NavigationFilter& filter() const;
  // Every frame processed so far, with the smoothed estimates (the last solve's values for the
  // frames still in the window, the values they left it with for older ones).
  std::vector<TrajectoryPoint> Trajectory() const;
  const SmootherSummary& last_smoother_summary() const;

 private:
  VisualNavigator();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aeroasis
