#pragma once
// The camera pose of one navigation frame as the mosaic and the terrain reconstruction use it:
// where the camera was (ENU), which way it looked (heading, and the tilt relative to
// the ground plane), how high above the ground it was, and how well each is known. These are
// ESTIMATES -- the navigator's solution or the recorded telemetry -- and the sigmas are the
// priors the global refinements weigh them with.
//
// The camera's rotation is RotationEnuFromBody({heading, pitch, roll}) times the mount
// (view.rotation_body_from_camera), the same convention as motion_estimation.hpp's level frame.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/motion_estimation.hpp"
#include "aeroasis/perception/visual_navigator.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

struct FramePose {
  std::string frame_name;
  MissionTime t = 0;
  // Intrinsics, mount, and the camera tilt (view.pitch_deg, view.roll_deg) relative to the
  // ground plane under it.
  ViewGeometry view;
  double heading_deg = 0;  // vehicle heading, clockwise from north
  // Camera position in the mission's ENU frame; up is the navigation altitude (baro/GPS).
  Eigen::Vector3d position_enu_m = Eigen::Vector3d::Zero();
  // Height of the camera above the ground under it (altimeter, or carried by IBME).
  double height_agl_m = 0;
  // One-sigma uncertainties of the estimate: horizontal position, heading, tilt (each of
  // pitch/roll), height above ground and altitude.
  double position_sigma_m = 5;
  double heading_sigma_deg = 5;
  double tilt_sigma_deg = 3;
  double height_sigma_m = 2;
  double altitude_sigma_m = 3;

  // Columns: the camera axes (x right, y down, z optical) in ENU.
  Eigen::Matrix3d RotationEnuFromCamera() const;
  // The homography taking full-resolution pixels to (east, north, 1) on the plane height_agl_m
  // below the camera. Valid for pixels whose ray points below the horizon.
  Eigen::Matrix3d GroundFromPixel() const;
  // The ground point (east, north) of a pixel; nullopt when its ray is less than
  // min_depression_deg below the horizon.
  std::optional<Eigen::Vector2d> GroundPoint(const Eigen::Vector2d& pixel,
                                             double min_depression_deg = 10) const;
  // Ground sample distance at the image centre, metres per pixel (height over focal length for a
  // nadir view).
  double GroundSampleDistanceM() const;
  // Whether all four image corners look at least min_depression_deg below the horizon: the
  // ground-plane projection of the whole frame is then well defined.
  bool CornersBelowHorizon(double min_depression_deg) const;
  // Bad values (no intrinsics, non-positive height, non-finite numbers), naming the frame.
  Status Validate() const;
};

// A frame and its pose fit together: a valid pose, 8-bit grey or BGR pixels of the size its
// intrinsics are for. The error names the frame.
Status CheckFrame(const Image& image, const FramePose& pose);

// The pose of a frame as the navigator knew it right after processing it: position, heading and
// their sigmas from the solution, the height the navigator scaled IBME with, and the camera tilt
// from IBME's fit where the frame registered (else the attitude the navigator assumed: zero on a
// gimbal, the recorded pitch and roll otherwise). `options` are the navigator's (intrinsics
// override, gimbal, tilt prior). An error names the frame when it has no intrinsics or height.
Result<FramePose> FramePoseFromReport(const CapturedImage& image, const FrameReport& report,
                                      const VisualNavigatorOptions& options);

// FramePoseFromReport for a stream of frames, keeping every frame it can: a frame whose height
// above ground the navigator does not know yet (the first frame of a flight without an
// altimeter: the navigator measures it when the second frame registers) is held back until the
// next report, and takes the height that report's IBME measured for it (else the next frame's
// own height, a close approximation between successive frames).
class FramePoseStream {
 public:
  struct Ready {
    CapturedImage image;
    FramePose pose;
    Registration to_previous;          // the navigator's registration to the frame before
    bool previous_handed_out = false;  // the frame before was handed out just before this one
    // The navigator's registrations of older keyframes to this frame (its loop closures and
    // place matches), naming the keyframes.
    std::vector<LoopClosureReport> closures;
    // What a consumer registering the pair (this frame, the one handed out before it) is told of
    // it: the navigator's registration, accepted or rejected (it tried the pair with stronger
    // keypoints than a consumer would: a rejected pair is not worth trying again); nullptr when
    // the frame before this one was dropped, so the registration is not about that pair.
    const Registration* PairRegistration() const {
      return previous_handed_out ? &to_previous : nullptr;
    }
    // The navigator registered this frame to the one handed out before it.
    bool RegisteredToPrevious() const { return previous_handed_out && to_previous.accepted(); }
  };
  explicit FramePoseStream(VisualNavigatorOptions options) : options_(std::move(options)) {}
  // The frames that are ready now, in order (none, this one, or the held one and this one).
  // A frame that cannot be given a pose is named in *dropped with the reason.
  std::vector<Ready> Push(const CapturedImage& image, const FrameReport& report,
                          std::vector<std::string>* dropped);
  // A frame still held at the end of the flight has no height: it is dropped.
  void Finish(std::vector<std::string>* dropped);

 private:
  VisualNavigatorOptions options_;
  std::optional<Ready> held_;
  std::optional<FrameReport> held_report_;
  bool previous_out_ = false;  // the last frame pushed was handed out at once
};

// Replaces the position and heading with a later (smoothed) estimate of the same frame.
void ApplyTrajectoryPoint(const TrajectoryPoint& point, FramePose* pose);

}  // namespace aeroasis
