#include "aeroasis/perception/frame_pose.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "aeroasis/core/pose.hpp"

namespace aeroasis {

Eigen::Matrix3d FramePose::RotationEnuFromCamera() const {
  return RotationEnuFromBody(Attitude{heading_deg, view.pitch_deg, view.roll_deg}) *
         view.rotation_body_from_camera;
}

Eigen::Matrix3d FramePose::GroundFromPixel() const {
  const CameraIntrinsics& k = view.intrinsics;
  Eigen::Matrix3d k_inv = Eigen::Matrix3d::Identity();
  k_inv(0, 0) = 1.0 / k.fx_px;
  k_inv(1, 1) = 1.0 / k.fy_px;
  k_inv(0, 2) = -k.cx_px / k.fx_px;
  k_inv(1, 2) = -k.cy_px / k.fy_px;
  // A pixel's ray d = M u meets the plane h below the camera at c + h d / (-d_z):
  // east = (c_e d_z - h d_x) / d_z, north = (c_n d_z - h d_y) / d_z.
  const Eigen::Matrix3d m = RotationEnuFromCamera() * k_inv;
  Eigen::Matrix3d h;
  h.row(0) = position_enu_m.x() * m.row(2) - height_agl_m * m.row(0);
  h.row(1) = position_enu_m.y() * m.row(2) - height_agl_m * m.row(1);
  h.row(2) = m.row(2);
  return h;
}

std::optional<Eigen::Vector2d> FramePose::GroundPoint(const Eigen::Vector2d& pixel,
                                                      double min_depression_deg) const {
  const CameraIntrinsics& k = view.intrinsics;
  const Eigen::Vector3d ray_camera((pixel.x() - k.cx_px) / k.fx_px, (pixel.y() - k.cy_px) / k.fy_px,
                                   1.0);
  const Eigen::Vector3d d = RotationEnuFromCamera() * ray_camera;
  if (std::atan2(-d.z(), d.head<2>().norm()) < DegToRad(min_depression_deg)) return std::nullopt;
  return position_enu_m.head<2>() + height_agl_m * d.head<2>() / -d.z();
}

double FramePose::GroundSampleDistanceM() const {
  const CameraIntrinsics& k = view.intrinsics;
  const Eigen::Vector2d c(k.cx_px, k.cy_px);
  const auto a = GroundPoint(c, 1);
  const auto b = GroundPoint(c + Eigen::Vector2d(1, 0), 1);
  const auto d = GroundPoint(c + Eigen::Vector2d(0, 1), 1);
  if (!a || !b || !d) return height_agl_m / std::max(k.fx_px, 1e-9);
  return std::sqrt((*b - *a).norm() * (*d - *a).norm());
}

bool FramePose::CornersBelowHorizon(double min_depression_deg) const {
  const CameraIntrinsics& k = view.intrinsics;
  for (const Eigen::Vector2d& c :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(k.width_px - 1, 0),
        Eigen::Vector2d(k.width_px - 1, k.height_px - 1), Eigen::Vector2d(0, k.height_px - 1)}) {
    if (!GroundPoint(c, min_depression_deg)) return false;
  }
  return true;
}

Status FramePose::Validate() const {
  const CameraIntrinsics& k = view.intrinsics;
  const auto bad = [&](const char* field, const std::string& what) {
    return Fail(fmt::format("{}: frame pose: {}: expected {}", frame_name, field, what));
  };
  if (!(k.width_px > 0 && k.height_px > 0 && k.fx_px > 0 && k.fy_px > 0)) {
    return bad("view.intrinsics", "positive size and focal lengths");
  }
  if (!(height_agl_m > 0 && std::isfinite(height_agl_m))) {
    return bad("height_agl_m", fmt::format("> 0, got {}", height_agl_m));
  }
  if (!position_enu_m.allFinite()) return bad("position_enu_m", "finite values");
  if (!std::isfinite(heading_deg) || !std::isfinite(view.pitch_deg) ||
      !std::isfinite(view.roll_deg)) {
    return bad("heading_deg/view.pitch_deg/view.roll_deg", "finite angles");
  }
  for (const auto& [name, v] : {std::pair{"position_sigma_m", position_sigma_m},
                                {"heading_sigma_deg", heading_sigma_deg},
                                {"tilt_sigma_deg", tilt_sigma_deg},
                                {"height_sigma_m", height_sigma_m},
                                {"altitude_sigma_m", altitude_sigma_m}}) {
    if (!(v > 0 && std::isfinite(v))) return bad(name, fmt::format("> 0, got {}", v));
  }
  return Ok();
}

Status CheckFrame(const Image& image, const FramePose& pose) {
  if (auto s = pose.Validate(); !s) return s;
  if (image.empty() || (image.channels != 1 && image.channels != 3) ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * image.height *
                                 static_cast<std::size_t>(image.channels)) {
    return Fail(fmt::format("{}: image: expected 8-bit grey or BGR pixels, got {}x{}x{}",
                            pose.frame_name, image.width, image.height, image.channels));
  }
  if (image.width != pose.view.intrinsics.width_px ||
      image.height != pose.view.intrinsics.height_px) {
    return Fail(fmt::format("{}: image is {}x{} but the intrinsics are for {}x{}", pose.frame_name,
                            image.width, image.height, pose.view.intrinsics.width_px,
                            pose.view.intrinsics.height_px));
  }
  return Ok();
}

namespace {

// The pose without the height check; FramePoseFromReport validates.
Result<FramePose> PoseOfReport(const CapturedImage& image, const FrameReport& report,
                               const VisualNavigatorOptions& options, double height_agl_m) {
  const ImageMetadata& meta = image.metadata;
  FramePose pose;
  pose.frame_name = report.frame_name;
  pose.t = report.t;
  const std::optional<CameraIntrinsics> intrinsics =
      options.intrinsics ? options.intrinsics : meta.intrinsics;
  if (!intrinsics) return Fail(fmt::format("{}: no camera intrinsics", report.frame_name));
  pose.view.intrinsics = *intrinsics;
  pose.view.rotation_body_from_camera = meta.rotation_body_from_camera;
  if (report.motion && report.motion->tilt_estimated) {
    pose.view.pitch_deg = report.motion->pitch_b_deg;
    pose.view.roll_deg = report.motion->roll_b_deg;
    // The fit's tilt is better than its prior, but not by much where the baseline is short.
    pose.tilt_sigma_deg = std::max(0.5 * options.motion.tilt_prior_sigma_deg, 0.2);
  } else {
    if (!options.camera_stabilized && meta.attitude) {
      pose.view.pitch_deg = meta.attitude->pitch_deg;
      pose.view.roll_deg = meta.attitude->roll_deg;
    }
    pose.tilt_sigma_deg = options.motion.tilt_prior_sigma_deg;
  }
  const NavigationSolution& s = report.solution;
  pose.heading_deg = s.heading_deg;
  pose.position_enu_m = s.position_enu_m;
  pose.height_agl_m = height_agl_m;
  pose.position_sigma_m = std::max({s.position_sigma_m.x(), s.position_sigma_m.y(), 0.1});
  pose.heading_sigma_deg = std::max(s.heading_sigma_deg, 0.2);
  pose.altitude_sigma_m = std::max(s.position_sigma_m.z(), 0.5);
  pose.height_sigma_m = std::max(options.motion.height_sigma_fraction * height_agl_m, 0.05);
  if (auto v = pose.Validate(); !v) return tl::unexpected(v.error());
  return pose;
}

}  // namespace

Result<FramePose> FramePoseFromReport(const CapturedImage& image, const FrameReport& report,
                                      const VisualNavigatorOptions& options) {
  return PoseOfReport(image, report, options, report.height_agl_m);
}

std::vector<FramePoseStream::Ready> FramePoseStream::Push(const CapturedImage& image,
                                                          const FrameReport& report,
                                                          std::vector<std::string>* dropped) {
  std::vector<Ready> ready;
  // Whether the frame before this one was handed out: a registration to a frame that was not
  // must not be taken for one to the frame handed out before it.
  bool previous_out = previous_out_;
  if (held_) {
    // The height this report's IBME measured for its keyframe -- the held frame -- or, failing
    // that, this frame's own.
    double height = 0;
    if (report.motion && report.motion->height_a_m > 0) {
      height = report.motion->height_a_m;
    } else if (report.height_agl_m > 0) {
      height = report.height_agl_m;
    }
    if (height > 0) {
      auto pose = PoseOfReport(held_->image, *held_report_, options_, height);
      previous_out = pose.has_value();
      if (pose) {
        held_->pose = *pose;
        ready.push_back(std::move(*held_));
      } else {
        dropped->push_back(pose.error().message);
      }
    } else {
      previous_out = false;
      dropped->push_back(fmt::format(
          "{}: no height above ground (no altimeter, and the next frame did not measure it)",
          held_report_->frame_name));
    }
    held_.reset();
    held_report_.reset();
  }
  Ready r;
  r.image = image;
  r.to_previous = report.registration;
  r.closures = report.closures;
  r.previous_handed_out = previous_out;
  if (!(report.height_agl_m > 0)) {
    held_ = std::move(r);
    held_report_ = report;
    return ready;
  }
  auto pose = FramePoseFromReport(image, report, options_);
  previous_out_ = pose.has_value();
  if (!pose) {
    dropped->push_back(pose.error().message);
    return ready;
  }
  r.pose = *pose;
  ready.push_back(std::move(r));
  return ready;
}

void FramePoseStream::Finish(std::vector<std::string>* dropped) {
  if (held_) {
    dropped->push_back(fmt::format("{}: no height above ground (no altimeter, last frame)",
                                   held_report_->frame_name));
  }
  held_.reset();
  held_report_.reset();
  previous_out_ = false;
}

void ApplyTrajectoryPoint(const TrajectoryPoint& point, FramePose* pose) {
  pose->position_enu_m = point.position_enu_m;
  pose->heading_deg = point.heading_deg;
}

}  // namespace aeroasis
