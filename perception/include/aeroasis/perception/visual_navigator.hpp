#pragma once
// VisualNavigator: the onboard navigation pipeline that feeds the navigation filter
// (navigation_filter.hpp) frame by frame -- keypoints, registration to the previous keyframe with
// the quality gate, IBME, the filter, loop closures against older keyframes that see the same
// ground, place recognition after an imaging gap, and the sliding-window pose-graph smoother whose
// result is fed back into the filter. The replay command, the mission loop and the benchmarks
// drive it the same way.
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
#include "aeroasis/perception/image_registration.hpp"
#include "aeroasis/perception/motion_estimation.hpp"
#include "aeroasis/perception/navigation_filter.hpp"
#include "aeroasis/perception/place_recognition.hpp"
#include "aeroasis/perception/trajectory_smoother.hpp"
#include "aeroasis/vehicle/image.hpp"
#include "aeroasis/vehicle/telemetry.hpp"

namespace aeroasis {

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
  // One closure a tracked frame bounds the drift as well as two did on the real flights
  // (bench/RESULTS.md), for one coarse-SIFT match less.
  int max_loop_closures_per_frame = 1;
  int max_loop_closures_when_coasting = 6;
  double loop_closure_overlap = 0.7;
  // Closure attempts register with ORB and coarse SIFT (never fine SIFT). On faint fields
  // the coarse SIFT tier is what finds most closures (on Seneca, about three times as many as
  // ORB alone, and half the error; bench/RESULTS.md), at a coarse-SIFT extraction and match a
  // frame; these trade that back for time.
  bool loop_closure_orb_only = false;
  bool loop_closure_orb_only_when_tracked = false;
  // The coarse SIFT tier is left out where it does not earn its cost: once it has tried
  // coarse_tier_window pairs that ORB rejected and rescued fewer than coarse_tier_min_rescue_rate
  // of the latest that many, it is tried only on every coarse_tier_probe_every-th such pair,
  // until its rate is back above the floor. Frame-to-frame registration (which then goes on to
  // fine SIFT) and loop closures keep separate records. The real flights never leave it out;
  // over a simulated mission's ground, where ORB fails on frames that barely overlap or show no
  // texture, it rescued 24 of the 765 pairs it tried (3 %).
  // 0: the tier is always tried.
  double coarse_tier_min_rescue_rate = 0.1;
  int coarse_tier_window = 32;
  int coarse_tier_probe_every = 8;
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
  std::string keyframe_name;
  int inliers = 0;
  GroundMotion motion;        // from the older keyframe to this frame
  Registration registration;  // the older keyframe to this frame (the mosaic's overlap pairs)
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
