#include "aeroasis/perception/terrain_reconstruction.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <time.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <optional>
#include <unordered_map>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/pose.hpp"
#include "ceres_solver.hpp"
#include "pose_priors.hpp"
#include "terrain_pair_geometry.hpp"
#include "terrain_point_cloud.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using perception_internal::CameraRay;
using perception_internal::OrientationPrior;
using terrain_internal::EpipolarSamplesToFind;
using terrain_internal::kEpipolarConfidence;

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

struct Observation {
  std::uint32_t frame;
  float x;  // full-resolution pixel
  float y;
};

struct Track {
  std::vector<Observation> observations;
  std::array<std::uint8_t, 3> rgb{};
};

// A camera as the adjustment sees it: ENU position and the rotation ENU-from-camera as a unit
// quaternion (Eigen's x, y, z, w order).
struct CameraState {
  std::array<double, 3> position{};
  std::array<double, 4> rotation{0, 0, 0, 1};
  bool initialised = false;
  bool adjusted = false;

  Eigen::Matrix3d RotationEnuFromCamera() const {
    return Eigen::Quaterniond(rotation[3], rotation[0], rotation[1], rotation[2])
        .normalized()
        .toRotationMatrix();
  }
  Eigen::Vector3d Position() const { return {position[0], position[1], position[2]}; }
};

CameraState StateOf(const FramePose& pose) {
  CameraState s;
  s.position = {pose.position_enu_m.x(), pose.position_enu_m.y(), pose.position_enu_m.z()};
  const Eigen::Quaterniond q(pose.RotationEnuFromCamera());
  s.rotation = {q.x(), q.y(), q.z(), q.w()};
  s.initialised = true;
  return s;
}

// The reprojection error of a point in one camera, over the pixel sigma.
struct ReprojectionCost {
  CameraIntrinsics k;
  Eigen::Vector2d observed;
  double inv_sigma_px;

  template <typename T>
  bool operator()(const T* position, const T* rotation, const T* point, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
    const Eigen::Matrix<T, 3, 1> d(point[0] - position[0], point[1] - position[1],
                                   point[2] - position[2]);
    const Eigen::Matrix<T, 3, 1> c = q.conjugate() * d;
    if (!(c.z() > T(1e-6))) return false;
    r[0] = (T(k.fx_px) * c.x() / c.z() + T(k.cx_px) - T(observed.x())) * inv_sigma_px;
    r[1] = (T(k.fy_px) * c.y() / c.z() + T(k.cy_px) - T(observed.y())) * inv_sigma_px;
    return true;
  }
};

// The altimeter: a point the camera sees near straight below it lies the measured height below
// the camera (in sigmas; a robust loss lets trees and roofs there be what they are).
struct AltimeterCost {
  double height_m;
  double inv_sigma_m;

  template <typename T>
  bool operator()(const T* position, const T* point, T* r) const {
    r[0] = (position[2] - point[2] - T(height_m)) * inv_sigma_m;
    return true;
  }
};

struct PositionPrior {
  Eigen::Vector3d prior;
  double inv_sigma_en;
  double inv_sigma_up;

  template <typename T>
  bool operator()(const T* position, T* r) const {
    r[0] = (position[0] - prior.x()) * inv_sigma_en;
    r[1] = (position[1] - prior.y()) * inv_sigma_en;
    r[2] = (position[2] - prior.z()) * inv_sigma_up;
    return true;
  }
};

struct Triangulated {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double parallax_deg = 0;
  double rms_px = 0;
  bool geometry_ok = false;  // in front of and below every camera
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const std::size_t i = std::min(
      v.size() - 1, static_cast<std::size_t>(std::floor(q * static_cast<double>(v.size()))));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

}  // namespace

int terrain_internal::EpipolarSamplesToFind(int min_inliers, std::size_t tracked) {
  assert(tracked > 0 && static_cast<std::size_t>(min_inliers) <= tracked);
  const double all_five = std::pow(static_cast<double>(min_inliers) / tracked, 5);
  if (all_five >= 1) return 1;
  const double samples = std::log(1 - kEpipolarConfidence) / std::log1p(-all_five);
  return static_cast<int>(std::clamp(std::ceil(samples), 1.0, double{kMaxEpipolarSamples}));
}

// --- Options
// --------------------------------------------------------------------------------------

const ParameterTable<TerrainOptions>& TerrainOptions::Parameters() {
  static const ParameterTable<TerrainOptions> table({
      {"max_side_px", &TerrainOptions::max_side_px, ParameterRange::Closed(64, 16384), "px",
       "frames are shrunk to this (longer side) first"},
      {"max_corners", &TerrainOptions::max_corners, ParameterRange::Closed(50, 100000), "",
       "corners tracked at once (new ones fill the gaps)"},
      {"min_corner_distance_px", &TerrainOptions::min_corner_distance_px,
       ParameterRange::Closed(1, 200), "px", "between corners, of the shrunk frame"},
      {"corner_quality", &TerrainOptions::corner_quality, ParameterRange::Open(0, 1), "",
       "Shi-Tomasi, relative to the strongest corner"},
      {"clahe_clip_limit", &TerrainOptions::clahe_clip_limit, ParameterRange::Closed(0, 100), "",
       "0: none"},
      {"klt_window_px", &TerrainOptions::klt_window_px, ParameterRange::Closed(5, 101), "px",
       "KLT window side"},
      {"klt_levels", &TerrainOptions::klt_levels, ParameterRange::Closed(0, 8), "",
       "KLT pyramid levels"},
      {"klt_max_iterations", &TerrainOptions::klt_max_iterations, ParameterRange::Closed(1, 100),
       "", "Lucas-Kanade iterations per pyramid level"},
      {"max_forward_backward_px", &TerrainOptions::max_forward_backward_px,
       ParameterRange::Above(0), "px", "a track whose forward-backward error is larger is dropped"},
      {"epipolar_threshold_px", &TerrainOptions::epipolar_threshold_px,
       ParameterRange::OpenClosed(0, 20), "px", "essential-matrix RANSAC, of the shrunk frame"},
      {"min_pair_inliers", &TerrainOptions::min_pair_inliers, ParameterRange::AtLeast(8), "",
       "fewer: the pair adds no observations"},
      {"min_parallax_deg", &TerrainOptions::min_parallax_deg, ParameterRange::Open(0, 90), "deg",
       "widest angle between a point's rays at least this"},
      {"max_reprojection_px", &TerrainOptions::max_reprojection_px, ParameterRange::Above(0), "px",
       "RMS over a point's observations, full resolution"},
      {"bundle_adjust", &TerrainOptions::bundle_adjust, {}, "", "refine points and poses together"},
      {"use_altimeter", &TerrainOptions::use_altimeter, {}, "", "the altimeter fixes the scale"},
      {"pixel_sigma_px", &TerrainOptions::pixel_sigma_px, ParameterRange::Above(0), "px",
       "observation noise"},
      {"huber_px", &TerrainOptions::huber_px, ParameterRange::Above(0), "px", "robust loss scale"},
      {"max_bundle_points", &TerrainOptions::max_bundle_points, ParameterRange::AtLeast(10), "",
       "points in the adjustment (the rest follow the refined poses)"},
      {"max_iterations", &TerrainOptions::max_iterations, ParameterRange::Closed(1, 10000), "",
       "of the adjustment"},
      {"max_solver_time_s", &TerrainOptions::max_solver_time_s, ParameterRange::OpenClosed(0, 3600),
       "s", "wall-clock limit of the adjustment",
       "none: the adjustment stops at max_iterations, so a run is reproducible at any load"},
      {"outlier_neighbours", &TerrainOptions::outlier_neighbours, ParameterRange::Closed(2, 1000),
       "", "PCL StatisticalOutlierRemoval mean-k"},
      {"outlier_stddev", &TerrainOptions::outlier_stddev, ParameterRange::Above(0), "",
       "and its standard-deviation multiplier"},
      {"max_pending_observations", &TerrainOptions::max_pending_observations,
       ParameterRange::AtLeast(1000), "", "observations held before triangulation"},
      {"max_points", &TerrainOptions::max_points, ParameterRange::AtLeast(1000), "", "points kept"},
      {"grid_resolution_m", &TerrainOptions::grid_resolution_m, ParameterRange::AtLeast(0), "m",
       "0: from the point density (about 4 points a cell)"},
      {"min_points_per_cell", &TerrainOptions::min_points_per_cell, ParameterRange::AtLeast(1), "",
       "a grid cell with fewer points is empty"},
  });
  return table;
}

Status TerrainOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  return Ok();
}

// --- The reconstructor
// ----------------------------------------------------------------------------

struct TerrainReconstructor::Impl {
  Impl(const LocalFrame& f, TerrainOptions o) : frame(f), options(std::move(o)) {
    if (options.clahe_clip_limit > 0) clahe = cv::createCLAHE(options.clahe_clip_limit, {8, 8});
  }

  LocalFrame frame;
  TerrainOptions options;
  cv::Ptr<cv::CLAHE> clahe;
  std::vector<FramePose> poses;
  std::vector<CameraState> cameras;
  std::vector<double> ground_ref;  // per frame: the ground level its camera starts above
  // The previous frame: shrunk grey copy, its scale (shrunk / full-resolution pixels), the
  // corners to track from it (shrunk pixels) and the open track of each (-1: a new corner).
  cv::Mat previous_grey;
  // Its KLT pyramid, built once when the frame came and reused when the next one is tracked
  // from it.
  std::vector<cv::Mat> previous_pyramid;
  double previous_sx = 1, previous_sy = 1;
  std::vector<cv::Point2f> previous_points;
  std::vector<int> previous_track;
  std::vector<Track> open;
  std::vector<Track> pending;
  std::size_t pending_observations = 0;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<std::uint8_t, 3>> colours;
  TerrainSummary summary;
  ElevationGrid grid;
  bool finished = false;
  double rms_before_sum = 0, rms_after_sum = 0;
  int bundle_runs = 0;

  // A frame's altitude is trusted when it is known about as well as the altimeter measures the
  // height (GPS, a barometer): the ground under it is then its altitude minus its height. An
  // altitude nothing observes (GPS-denied without a barometer) drifts, and says so by its sigma:
  // the camera then starts at the last trusted ground plus its own height (and the adjustment's
  // altimeter term keeps it there).
  bool AltitudeTrusted(const FramePose& p) const {
    return p.altitude_sigma_m <= std::max(3.0 * p.height_sigma_m, 5.0);
  }
  CameraState InitialState(std::size_t i) const {
    CameraState s = StateOf(poses[i]);
    if (!AltitudeTrusted(poses[i]) && i < ground_ref.size()) {
      s.position[2] = ground_ref[i] + poses[i].height_agl_m;
    }
    return s;
  }

  CameraState& Camera(std::size_t i) {
    if (!cameras[i].initialised) cameras[i] = InitialState(i);
    return cameras[i];
  }

  Triangulated Triangulate(const Track& track) {
    // Midpoint of the rays: the point nearest to all of them in the least-squares sense.
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> rays;
    rays.reserve(track.observations.size());
    for (const Observation& o : track.observations) {
      const CameraState& c = Camera(o.frame);
      const Eigen::Vector3d d =
          (c.RotationEnuFromCamera() * CameraRay(poses[o.frame].view.intrinsics, {o.x, o.y}))
              .normalized();
      const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
      a += p;
      b += p * c.Position();
      rays.push_back(d);
    }
    Triangulated t;
    double widest = 1;
    for (std::size_t i = 0; i < rays.size(); ++i)
      for (std::size_t j = i + 1; j < rays.size(); ++j)
        widest = std::min(widest, rays[i].dot(rays[j]));
    t.parallax_deg = RadToDeg(std::acos(std::clamp(widest, -1.0, 1.0)));
    if (std::abs(a.determinant()) < 1e-12) return t;
    t.point = a.ldlt().solve(b);
    double sum = 0;
    t.geometry_ok = true;
    for (const Observation& o : track.observations) {
      const CameraState& c = Camera(o.frame);
      const FramePose& pose = poses[o.frame];
      const Eigen::Vector3d in_camera =
          c.RotationEnuFromCamera().transpose() * (t.point - c.Position());
      // In front of the camera, and below it by a tenth of its height at least: a down-looking
      // camera sees nothing level with it.
      if (in_camera.z() <= 0 || t.point.z() > c.position[2] - 0.1 * pose.height_agl_m) {
        t.geometry_ok = false;
        t.rms_px = std::numeric_limits<double>::infinity();
        return t;
      }
      const CameraIntrinsics& k = pose.view.intrinsics;
      const double u = k.fx_px * in_camera.x() / in_camera.z() + k.cx_px;
      const double v = k.fy_px * in_camera.y() / in_camera.z() + k.cy_px;
      sum += (u - o.x) * (u - o.x) + (v - o.y) * (v - o.y);
    }
    t.rms_px = std::sqrt(sum / static_cast<double>(track.observations.size()));
    return t;
  }

  // Bundle adjustment over a subset of the tracks: points, and the positions and rotations of
  // the cameras that see them, under the pose estimates' priors.
  void BundleAdjust(const std::vector<const Track*>& tracks) {
    if (tracks.empty()) return;
    std::vector<std::array<double, 3>> xyz;
    xyz.reserve(tracks.size());
    std::vector<const Track*> used;
    for (const Track* t : tracks) {
      const Triangulated tri = Triangulate(*t);
      xyz.push_back({tri.point.x(), tri.point.y(), tri.point.z()});
      used.push_back(t);
    }
    ceres::EigenQuaternionManifold manifold;
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    ceres::LossFunction* loss = new ceres::HuberLoss(options.huber_px / options.pixel_sigma_px);
    std::vector<bool> in_problem(cameras.size(), false);
    double sum_before = 0;
    long long residuals = 0;
    for (std::size_t i = 0; i < used.size(); ++i) {
      for (const Observation& o : used[i]->observations) {
        CameraState& c = Camera(o.frame);
        if (!in_problem[o.frame]) {
          in_problem[o.frame] = true;
          problem.AddParameterBlock(c.position.data(), 3);
          problem.AddParameterBlock(c.rotation.data(), 4, &manifold);
          const FramePose& pose = poses[o.frame];
          // An untrusted altitude is replaced by the altimeter over the last trusted ground
          // (the ground taken as level in between: loosely, three altimeter sigmas).
          Eigen::Vector3d prior = pose.position_enu_m;
          double up_sigma = pose.altitude_sigma_m;
          if (!AltitudeTrusted(pose)) {
            prior.z() = ground_ref[o.frame] + pose.height_agl_m;
            up_sigma = std::max(3.0 * pose.height_sigma_m, 3.0);
          }
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<PositionPrior, 3, 3>(
                  new PositionPrior{prior, 1.0 / pose.position_sigma_m, 1.0 / up_sigma}),
              nullptr, c.position.data());
          const Eigen::Quaterniond q0(pose.RotationEnuFromCamera());
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<OrientationPrior, 3, 4>(
                  new OrientationPrior{q0.inverse(), 1.0 / DegToRad(pose.tilt_sigma_deg),
                                       1.0 / DegToRad(pose.heading_sigma_deg)}),
              nullptr, c.rotation.data());
        }
        auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3, 4, 3>(
            new ReprojectionCost{poses[o.frame].view.intrinsics, Eigen::Vector2d(o.x, o.y),
                                 1.0 / options.pixel_sigma_px});
        double r[2];
        const double* blocks[3] = {c.position.data(), c.rotation.data(), xyz[i].data()};
        if (cost->Evaluate(blocks, r, nullptr)) {
          sum_before += r[0] * r[0] + r[1] * r[1];
          ++residuals;
        }
        problem.AddResidualBlock(cost, loss, c.position.data(), c.rotation.data(), xyz[i].data());
      }
    }
    // The altimeter of each camera, on the points it sees within a tenth of the image near the
    // ground point straight below it. It ties the cameras' altitudes to the ground they see (a
    // navigation altitude may drift where nothing observes it: no GPS, no barometer).
    if (options.use_altimeter) {
      std::vector<std::vector<std::size_t>> nadir_points(cameras.size());
      for (std::size_t i = 0; i < used.size(); ++i) {
        for (const Observation& o : used[i]->observations) {
          const FramePose& pose = poses[o.frame];
          const CameraState& c = cameras[o.frame];
          const Eigen::Vector3d below =
              c.RotationEnuFromCamera().transpose() * Eigen::Vector3d(0, 0, -pose.height_agl_m);
          if (below.z() <= 0) continue;
          const CameraIntrinsics& k = pose.view.intrinsics;
          const Eigen::Vector2d nadir(k.fx_px * below.x() / below.z() + k.cx_px,
                                      k.fy_px * below.y() / below.z() + k.cy_px);
          if ((nadir - Eigen::Vector2d(o.x, o.y)).norm() <
              0.1 * std::max(k.width_px, k.height_px)) {
            nadir_points[o.frame].push_back(i);
          }
        }
      }
      ceres::LossFunction* altimeter_loss = new ceres::HuberLoss(2.0);
      bool loss_used = false;
      for (std::size_t f = 0; f < nadir_points.size(); ++f) {
        const auto& below_points = nadir_points[f];
        if (below_points.empty()) continue;
        // The points together weigh as one reading.
        const double sigma = std::hypot(poses[f].height_sigma_m, 0.3) *
                             std::sqrt(static_cast<double>(below_points.size()));
        for (std::size_t i : below_points) {
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AltimeterCost, 1, 3, 3>(
                                       new AltimeterCost{poses[f].height_agl_m, 1.0 / sigma}),
                                   altimeter_loss, cameras[f].position.data(), xyz[i].data());
          loss_used = true;
        }
      }
      if (!loss_used) delete altimeter_loss;
    }
    const int camera_count =
        static_cast<int>(std::count(in_problem.begin(), in_problem.end(), true));
    const ceres::Solver::Options solver_options = perception_internal::QuietSolverOptions(
        camera_count <= 100 ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR, options.max_iterations,
        options.max_solver_time_s.value_or(perception_internal::kNoSolverTimeLimit));
    std::vector<CameraState> before = cameras;
    ceres::Solver::Summary s;
    ceres::Solve(solver_options, &problem, &s);
    summary.bundle_iterations += static_cast<int>(s.iterations.size());
    if (s.termination_type == ceres::CONVERGENCE) {
      summary.bundle_termination = "converged";
    } else if (s.termination_type == ceres::NO_CONVERGENCE) {
      summary.bundle_termination = "budget";
    } else {
      summary.bundle_termination = "failed: " + s.message;
      cameras = before;  // keep the estimates
      return;
    }
    summary.bundle_adjusted = true;
    double sum_after = 0;
    long long after = 0;
    for (std::size_t i = 0; i < used.size(); ++i) {
      for (const Observation& o : used[i]->observations) {
        const CameraState& c = cameras[o.frame];
        ReprojectionCost cost{poses[o.frame].view.intrinsics, Eigen::Vector2d(o.x, o.y), 1.0};
        double r[2];
        if (cost(c.position.data(), c.rotation.data(), xyz[i].data(), r)) {
          sum_after += r[0] * r[0] + r[1] * r[1];
          ++after;
        }
      }
    }
    double moved = 0;
    int moved_count = 0;
    for (std::size_t f = 0; f < cameras.size(); ++f) {
      if (!in_problem[f]) continue;
      cameras[f].adjusted = true;
      moved += (cameras[f].Position() - before[f].Position()).norm();
      ++moved_count;
    }
    summary.mean_camera_move_m = moved_count ? moved / moved_count : 0.0;
    rms_before_sum += residuals ? std::sqrt(sum_before / residuals) * options.pixel_sigma_px : 0;
    rms_after_sum += after ? std::sqrt(sum_after / after) : 0;
    ++bundle_runs;
  }

  // Triangulates the pending tracks (after adjusting the cameras on the best of them) and adds
  // the points that pass to the cloud.
  void Flush() {
    if (pending.empty()) return;
    if (options.bundle_adjust) {
      // Candidates: tracks whose first triangulation is plausible; the longest go in.
      std::vector<std::pair<const Track*, std::size_t>> candidates;
      for (const Track& t : pending) {
        const Triangulated tri = Triangulate(t);
        if (tri.geometry_ok && tri.parallax_deg >= options.min_parallax_deg &&
            tri.rms_px < 10 * options.max_reprojection_px) {
          candidates.push_back({&t, t.observations.size()});
        }
      }
      std::stable_sort(candidates.begin(), candidates.end(),
                       [](const auto& a, const auto& b) { return a.second > b.second; });
      std::vector<const Track*> chosen;
      const std::size_t n =
          std::min(candidates.size(), static_cast<std::size_t>(options.max_bundle_points));
      for (std::size_t i = 0; i < n; ++i) chosen.push_back(candidates[i].first);
      BundleAdjust(chosen);
    }
    for (const Track& t : pending) {
      const Triangulated tri = Triangulate(t);
      ++summary.tracks;
      if (!tri.geometry_ok) {
        ++summary.rejected_geometry;
      } else if (tri.parallax_deg < options.min_parallax_deg) {
        ++summary.rejected_parallax;
      } else if (!(tri.rms_px <= options.max_reprojection_px)) {
        ++summary.rejected_reprojection;
      } else {
        points.push_back(tri.point);
        colours.push_back(t.rgb);
        ++summary.points_triangulated;
      }
    }
    pending.clear();
    pending_observations = 0;
    if (points.size() > options.max_points) {
      // Thinned evenly: every k-th point stays.
      const std::size_t k = (points.size() + options.max_points - 1) / options.max_points;
      std::size_t w = 0;
      for (std::size_t i = 0; i < points.size(); i += k, ++w) {
        points[w] = points[i];
        colours[w] = colours[i];
      }
      points.resize(w);
      colours.resize(w);
    }
  }
};

TerrainReconstructor::TerrainReconstructor() = default;
TerrainReconstructor::~TerrainReconstructor() = default;
TerrainReconstructor::TerrainReconstructor(TerrainReconstructor&&) noexcept = default;
TerrainReconstructor& TerrainReconstructor::operator=(TerrainReconstructor&&) noexcept = default;

Result<TerrainReconstructor> TerrainReconstructor::Create(const LocalFrame& frame,
                                                          TerrainOptions options) {
  if (auto s = options.Validate(); !s) return tl::unexpected(s.error());
  TerrainReconstructor r;
  r.impl_ = std::make_unique<Impl>(frame, std::move(options));
  return r;
}

const TerrainOptions& TerrainReconstructor::options() const { return impl_->options; }
std::size_t TerrainReconstructor::frame_count() const { return impl_->poses.size(); }
bool TerrainReconstructor::finished() const { return impl_->finished; }
const ElevationGrid& TerrainReconstructor::elevation() const { return impl_->grid; }
std::vector<Eigen::Vector3d> TerrainReconstructor::Points() const { return impl_->points; }
const TerrainSummary& TerrainReconstructor::summary() const { return impl_->summary; }

bool TerrainReconstructor::UpdatePose(std::size_t index, const FramePose& pose) {
  Impl& m = *impl_;
  if (index >= m.poses.size() || m.finished) return false;
  m.poses[index] = pose;
  if (!m.cameras[index].adjusted) m.cameras[index] = m.InitialState(index);
  return true;
}

Result<TerrainFrameReport> TerrainReconstructor::AddFrame(
    const Image& image, const FramePose& pose, const Eigen::Matrix3d* homography_from_previous) {
  Impl& m = *impl_;
  const double start = ThreadCpuMs();
  if (m.finished) return Fail(fmt::format("{}: the terrain is finished already", pose.frame_name));
  if (auto s = CheckFrame(image, pose); !s) return tl::unexpected(s.error());
  const std::size_t index = m.poses.size();
  m.poses.push_back(pose);
  // The ground under the last frame whose altitude is trusted (the first frame's when none is).
  const double ground = m.AltitudeTrusted(pose) || index == 0
                            ? pose.position_enu_m.z() - pose.height_agl_m
                            : m.ground_ref.back();
  m.ground_ref.push_back(ground);
  m.cameras.push_back(m.InitialState(index));
  TerrainFrameReport report;
  report.index = index;

  // --- A shrunk, equalised grey copy -----------------------------------------------------------
  const cv::Mat wrapped(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
                        const_cast<std::uint8_t*>(image.pixels.data()));
  const double scale = std::min(
      1.0, static_cast<double>(m.options.max_side_px) / std::max(image.width, image.height));
  cv::Mat colour;
  if (scale < 1) {
    cv::resize(wrapped, colour, cv::Size(), scale, scale, cv::INTER_AREA);
  } else {
    colour = wrapped;
  }
  cv::Mat grey;
  if (colour.channels() == 3) {
    cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = colour.clone();
  }
  if (m.clahe) m.clahe->apply(grey, grey);
  const double sx = static_cast<double>(colour.cols) / image.width;
  const double sy = static_cast<double>(colour.rows) / image.height;
  // Shrunk <-> full-resolution pixels (centres of pixels map onto centres).
  const auto to_full = [](const cv::Point2f& p, double fx, double fy) {
    return cv::Point2f(static_cast<float>((p.x + 0.5) / fx - 0.5),
                       static_cast<float>((p.y + 0.5) / fy - 0.5));
  };
  const auto colour_at = [&](const cv::Point2f& p) {
    const int x = std::clamp(static_cast<int>(std::lround(p.x)), 0, colour.cols - 1);
    const int y = std::clamp(static_cast<int>(std::lround(p.y)), 0, colour.rows - 1);
    if (colour.channels() == 3) {
      const cv::Vec3b bgr = colour.at<cv::Vec3b>(y, x);
      return std::array<std::uint8_t, 3>{bgr[2], bgr[1], bgr[0]};
    }
    const std::uint8_t g = colour.at<std::uint8_t>(y, x);
    return std::array<std::uint8_t, 3>{g, g, g};
  };

  const cv::Size window(m.options.klt_window_px, m.options.klt_window_px);
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(grey, pyramid, window, m.options.klt_levels, true);
  std::vector<cv::Point2f> points;  // corners in this frame (shrunk), to track into the next
  std::vector<int> track_of;
  std::vector<Track> still_open;

  // --- Track the previous frame's corners into this one ----------------------------------------
  if (index > 0 && !m.previous_points.empty() && !m.previous_grey.empty()) {
    report.corners = static_cast<int>(m.previous_points.size());
    // Where the ground plane puts them: full-resolution homography, moved to shrunk pixels.
    Eigen::Matrix3d h_full = homography_from_previous
                                 ? *homography_from_previous
                                 : Eigen::Matrix3d(pose.GroundFromPixel().inverse() *
                                                   m.poses[index - 1].GroundFromPixel());
    const auto shrink = [](double fx, double fy) {
      Eigen::Matrix3d t;
      t << fx, 0, 0.5 * fx - 0.5, 0, fy, 0.5 * fy - 0.5, 0, 0, 1;
      return t;
    };
    const Eigen::Matrix3d h =
        shrink(sx, sy) * h_full * shrink(m.previous_sx, m.previous_sy).inverse();
    std::vector<cv::Point2f> predicted;
    predicted.reserve(m.previous_points.size());
    for (const cv::Point2f& p : m.previous_points) {
      const Eigen::Vector3d q = h * Eigen::Vector3d(p.x, p.y, 1);
      predicted.emplace_back(static_cast<float>(q.x() / q.z()), static_cast<float>(q.y() / q.z()));
    }
    std::vector<cv::Point2f> forward = predicted;
    std::vector<std::uint8_t> ok_forward, ok_backward;
    std::vector<float> error;
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                    m.options.klt_max_iterations, 0.01);
    cv::calcOpticalFlowPyrLK(m.previous_pyramid, pyramid, m.previous_points, forward, ok_forward,
                             error, window, m.options.klt_levels, criteria,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    // Back only what was found in this frame (each corner is tracked on its own, so the others
    // do not change what these find).
    std::vector<std::size_t> in_frame;
    std::vector<cv::Point2f> from_here, back_there;
    for (std::size_t i = 0; i < forward.size(); ++i) {
      const cv::Point2f& f = forward[i];
      if (!ok_forward[i] || f.x < 0 || f.y < 0 || f.x > grey.cols - 1 || f.y > grey.rows - 1) {
        continue;
      }
      in_frame.push_back(i);
      from_here.push_back(f);
      back_there.push_back(m.previous_points[i]);
    }
    if (!from_here.empty()) {
      cv::calcOpticalFlowPyrLK(pyramid, m.previous_pyramid, from_here, back_there, ok_backward,
                               error, window, m.options.klt_levels, criteria,
                               cv::OPTFLOW_USE_INITIAL_FLOW);
    }
    std::vector<std::size_t> found;
    const double fb2 = m.options.max_forward_backward_px * m.options.max_forward_backward_px;
    for (std::size_t k = 0; k < in_frame.size(); ++k) {
      if (!ok_backward[k]) continue;
      const std::size_t i = in_frame[k];
      const cv::Point2f d = back_there[k] - m.previous_points[i];
      if (d.dot(d) > fb2) continue;
      found.push_back(i);
    }
    report.tracked = static_cast<int>(found.size());
    // A new corner was tracked from where the detector put it, to the pixel; refined now, once it
    // is known to track (most do not: a few hundred of the frame's thousands). The window
    // followed moves the same from one frame to the next (it moves as a whole: a shift small
    // against the window), so the refinement moves the corner's place in this frame with it.
    std::vector<std::size_t> unrefined;
    std::vector<cv::Point2f> refined;
    for (std::size_t i : found) {
      if (m.previous_track[i] >= 0) continue;  // a tracked place: sub-pixel already
      unrefined.push_back(i);
      refined.push_back(m.previous_points[i]);
    }
    if (!refined.empty()) {
      cv::cornerSubPix(m.previous_grey, refined, cv::Size(3, 3), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.03));
      for (std::size_t k = 0; k < unrefined.size(); ++k) {
        const std::size_t i = unrefined[k];
        forward[i] += refined[k] - m.previous_points[i];
        m.previous_points[i] = refined[k];
      }
    }
    // The epipolar geometry of the pair, from the tracks themselves.
    if (static_cast<int>(found.size()) >= m.options.min_pair_inliers) {
      const CameraIntrinsics& ka = m.poses[index - 1].view.intrinsics;
      const CameraIntrinsics& kb = pose.view.intrinsics;
      std::vector<cv::Point2d> na, nb;
      for (std::size_t i : found) {
        const cv::Point2f pa = to_full(m.previous_points[i], m.previous_sx, m.previous_sy);
        const cv::Point2f pb = to_full(forward[i], sx, sy);
        na.emplace_back((pa.x - ka.cx_px) / ka.fx_px, (pa.y - ka.cy_px) / ka.fy_px);
        nb.emplace_back((pb.x - kb.cx_px) / kb.fx_px, (pb.y - kb.cy_px) / kb.fy_px);
      }
      // The threshold is in pixels of the shrunk frame; in normalised coordinates it is that
      // over the shrunk focal length.
      const double threshold = m.options.epipolar_threshold_px / (kb.fx_px * sx);
      cv::Mat inlier_mask;
      const cv::Mat e = cv::findEssentialMat(
          na, nb, 1.0, cv::Point2d(0, 0), cv::RANSAC, kEpipolarConfidence, threshold,
          EpipolarSamplesToFind(m.options.min_pair_inliers, found.size()), inlier_mask);
      if (!e.empty() && !inlier_mask.empty()) {
        report.epipolar_inliers = cv::countNonZero(inlier_mask);
      }
      if (report.epipolar_inliers >= m.options.min_pair_inliers) {
        std::vector<bool> continued(m.open.size(), false);
        for (std::size_t k = 0; k < found.size(); ++k) {
          if (!inlier_mask.at<std::uint8_t>(static_cast<int>(k))) continue;
          const std::size_t i = found[k];
          const cv::Point2f pb = to_full(forward[i], sx, sy);
          const Observation obs{static_cast<std::uint32_t>(index), pb.x, pb.y};
          const int open_index = m.previous_track[i];
          track_of.push_back(static_cast<int>(still_open.size()));
          points.push_back(forward[i]);
          if (open_index >= 0) {
            Track& t = m.open[static_cast<std::size_t>(open_index)];
            t.observations.push_back(obs);
            continued[static_cast<std::size_t>(open_index)] = true;
            still_open.push_back(std::move(t));
            ++report.tracks_continued;
          } else {
            Track t;
            const cv::Point2f pa = to_full(m.previous_points[i], m.previous_sx, m.previous_sy);
            t.observations.push_back({static_cast<std::uint32_t>(index - 1), pa.x, pa.y});
            t.observations.push_back(obs);
            t.rgb = colour_at(forward[i]);
            still_open.push_back(std::move(t));
          }
        }
        for (std::size_t i = 0; i < m.open.size(); ++i) {
          if (continued[i]) continue;
          m.pending_observations += m.open[i].observations.size();
          m.pending.push_back(std::move(m.open[i]));
        }
        m.open.clear();
      }
    }
  }
  // Tracks not continued by this frame end here.
  for (Track& t : m.open) {
    m.pending_observations += t.observations.size();
    m.pending.push_back(std::move(t));
  }
  m.open = std::move(still_open);
  report.tracks_open = static_cast<int>(m.open.size());

  // --- New corners where there are none --------------------------------------------------------
  const int wanted = m.options.max_corners - static_cast<int>(points.size());
  if (wanted > 0) {
    cv::Mat mask(grey.size(), CV_8U, cv::Scalar(255));
    for (const cv::Point2f& p : points) {
      cv::circle(mask, p, m.options.min_corner_distance_px, cv::Scalar(0), cv::FILLED);
    }
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(grey, corners, wanted, m.options.corner_quality,
                            m.options.min_corner_distance_px, mask);
    report.new_corners = static_cast<int>(corners.size());
    for (const cv::Point2f& c : corners) {
      points.push_back(c);
      track_of.push_back(-1);
    }
  }
  m.previous_grey = grey;
  m.previous_pyramid = std::move(pyramid);
  m.previous_sx = sx;
  m.previous_sy = sy;
  m.previous_points = std::move(points);
  m.previous_track = std::move(track_of);
  if (m.pending_observations > m.options.max_pending_observations) m.Flush();
  ++m.summary.frames;
  report.ms = ThreadCpuMs() - start;
  m.summary.cpu_ms += report.ms;
  return report;
}

Result<TerrainSummary> TerrainReconstructor::Finish() {
  Impl& m = *impl_;
  if (m.finished) return m.summary;
  const double start = ThreadCpuMs();
  for (Track& t : m.open) {
    m.pending_observations += t.observations.size();
    m.pending.push_back(std::move(t));
  }
  m.open.clear();
  m.Flush();
  TerrainSummary& s = m.summary;
  if (m.bundle_runs > 0) {
    s.reprojection_rms_before_px = m.rms_before_sum / m.bundle_runs;
    s.reprojection_rms_after_px = m.rms_after_sum / m.bundle_runs;
  } else if (s.bundle_termination.empty()) {
    s.bundle_termination = m.options.bundle_adjust ? "not-run (no tracks)" : "off";
  }
  // --- Outliers ---------------------------------------------------------------------------------
  const std::vector<bool> keep =
      StatisticalInliers(m.points, m.options.outlier_neighbours, m.options.outlier_stddev);
  std::size_t w = 0;
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    if (!keep[i]) continue;
    m.points[w] = m.points[i];
    m.colours[w] = m.colours[i];
    ++w;
  }
  s.outliers_removed = static_cast<long long>(m.points.size() - w);
  m.points.resize(w);
  m.colours.resize(w);
  s.points = static_cast<long long>(w);

  // --- The grid and its figures -----------------------------------------------------------------
  m.grid = BuildElevationGrid(m.points, m.options.grid_resolution_m, m.options.min_points_per_cell);
  s.grid_resolution_m = m.grid.resolution_m;
  s.grid_cols = m.grid.cols;
  s.grid_rows = m.grid.rows;
  s.grid_filled_cells = m.grid.filled_cells();
  std::vector<double> z, slope, rough;
  for (std::size_t c = 0; c < m.grid.elevation_m.size(); ++c) {
    if (std::isnan(m.grid.elevation_m[c])) continue;
    z.push_back(m.grid.elevation_m[c]);
    if (!std::isnan(m.grid.slope_deg[c])) slope.push_back(m.grid.slope_deg[c]);
    if (!std::isnan(m.grid.roughness_m[c])) rough.push_back(m.grid.roughness_m[c]);
  }
  if (!z.empty()) {
    s.elevation_min_m = *std::min_element(z.begin(), z.end());
    s.elevation_max_m = *std::max_element(z.begin(), z.end());
    s.elevation_p5_m = Percentile(z, 0.05);
    s.elevation_median_m = Percentile(z, 0.5);
    s.elevation_p95_m = Percentile(z, 0.95);
  }
  s.slope_median_deg = Percentile(slope, 0.5);
  s.roughness_median_m = Percentile(rough, 0.5);
  if (!m.poses.empty() && !m.points.empty()) {
    std::vector<double> ground;
    for (std::size_t i = 0; i < m.poses.size(); ++i) {
      const double up =
          m.cameras[i].initialised ? m.cameras[i].position[2] : m.poses[i].position_enu_m.z();
      ground.push_back(up - m.poses[i].height_agl_m);
    }
    const double ground_m = Percentile(ground, 0.5);
    std::vector<double> heights;
    heights.reserve(m.points.size());
    for (const auto& p : m.points) heights.push_back(p.z() - ground_m);
    s.height_above_altimeter_ground_p5_m = Percentile(heights, 0.05);
    s.height_above_altimeter_ground_median_m = Percentile(heights, 0.5);
    s.height_above_altimeter_ground_p95_m = Percentile(heights, 0.95);
  }
  s.cpu_ms += ThreadCpuMs() - start;
  m.finished = true;
  return s;
}

// --- Products
// -------------------------------------------------------------------------------------

std::string TerrainSummaryJson(const TerrainSummary& s) {
  const nlohmann::json j = {
      {"frames", s.frames},
      {"tracks", s.tracks},
      {"points_triangulated", s.points_triangulated},
      {"rejected",
       {{"parallax", s.rejected_parallax},
        {"reprojection", s.rejected_reprojection},
        {"geometry", s.rejected_geometry},
        {"statistical_outliers", s.outliers_removed}}},
      {"points", s.points},
      {"bundle_adjustment",
       {{"adjusted", s.bundle_adjusted},
        {"termination", s.bundle_termination},
        {"iterations", s.bundle_iterations},
        {"reprojection_rms_before_px", s.reprojection_rms_before_px},
        {"reprojection_rms_after_px", s.reprojection_rms_after_px},
        {"mean_camera_move_m", s.mean_camera_move_m}}},
      {"grid",
       {{"resolution_m", s.grid_resolution_m},
        {"cols", s.grid_cols},
        {"rows", s.grid_rows},
        {"filled_cells", s.grid_filled_cells}}},
      {"elevation_m",
       {{"min", s.elevation_min_m},
        {"p5", s.elevation_p5_m},
        {"median", s.elevation_median_m},
        {"p95", s.elevation_p95_m},
        {"max", s.elevation_max_m},
        {"datum", "ENU up of the mission frame (metres above the origin's tangent plane)"}}},
      {"slope_median_deg", s.slope_median_deg},
      {"roughness_median_m", s.roughness_median_m},
      {"height_above_altimeter_ground_m",
       {{"p5", s.height_above_altimeter_ground_p5_m},
        {"median", s.height_above_altimeter_ground_median_m},
        {"p95", s.height_above_altimeter_ground_p95_m},
        {"definition",
         "point elevation minus the median over frames of camera altitude minus height above "
         "ground"}}},
      {"cpu_ms", s.cpu_ms},
  };
  return JsonText(j);
}

Status TerrainReconstructor::WriteProducts(const std::string& out_dir,
                                           const std::string& prefix) const {
  const Impl& m = *impl_;
  if (!m.finished) return Fail(fmt::format("{}: the terrain is not finished yet", out_dir));
  const fs::path dir(out_dir);
  if (auto s = terrain_internal::WritePly((dir / (prefix + ".ply")).string(), m.points, m.colours);
      !s) {
    return s;
  }
  const ElevationGrid& g = m.grid;
  // --- The grid as CSV
  // ----------------------------------------------------------------------------
  std::string csv = "east_m,north_m,lat_deg,lon_deg,elevation_m,slope_deg,roughness_m,points\n";
  const auto number = [](float v) {
    return std::isnan(v) ? std::string() : fmt::format("{:.3f}", v);
  };
  for (int row = 0; row < g.rows; ++row) {
    for (int col = 0; col < g.cols; ++col) {
      const std::size_t i = g.Index(col, row);
      if (std::isnan(g.elevation_m[i])) continue;
      const Eigen::Vector2d c = g.CellCentre(col, row);
      const GeoPoint geo = m.frame.ToGeo(Eigen::Vector3d(c.x(), c.y(), g.elevation_m[i]));
      csv += fmt::format("{:.3f},{:.3f},{:.9f},{:.9f},{},{},{},{}\n", c.x(), c.y(), geo.lat_deg,
                         geo.lon_deg, number(g.elevation_m[i]), number(g.slope_deg[i]),
                         number(g.roughness_m[i]), g.points[i]);
    }
  }
  if (auto s = WriteFileAtomically((dir / (prefix + "_grid.csv")).string(), csv); !s) return s;

  // --- The grid as a picture: colour by elevation, shaded by slope ------------------------------
  double lo = m.summary.elevation_p5_m, hi = m.summary.elevation_p95_m;
  if (!(hi > lo)) hi = lo + 1;
  if (g.cols > 0 && g.rows > 0) {
    cv::Mat level(g.rows, g.cols, CV_8U, cv::Scalar(0));
    cv::Mat shade(g.rows, g.cols, CV_32F, cv::Scalar(1));
    cv::Mat alpha(g.rows, g.cols, CV_8U, cv::Scalar(0));
    for (int row = 0; row < g.rows; ++row) {
      for (int col = 0; col < g.cols; ++col) {
        const std::size_t i = g.Index(col, row);
        if (std::isnan(g.elevation_m[i])) continue;
        level.at<std::uint8_t>(row, col) = cv::saturate_cast<std::uint8_t>(
            255.0 * std::clamp((g.elevation_m[i] - lo) / (hi - lo), 0.0, 1.0));
        const float slope = std::isnan(g.slope_deg[i]) ? 0.0F : g.slope_deg[i];
        shade.at<float>(row, col) = 0.55F + 0.45F * std::cos(static_cast<float>(DegToRad(slope)));
        alpha.at<std::uint8_t>(row, col) = 255;
      }
    }
    cv::Mat coloured;
    cv::applyColorMap(level, coloured, cv::COLORMAP_VIRIDIS);
    std::vector<cv::Mat> channels;
    cv::split(coloured, channels);
    for (auto& c : channels) {
      cv::Mat f;
      c.convertTo(f, CV_32F);
      f = f.mul(shade);
      f.convertTo(c, CV_8U);
    }
    channels.push_back(alpha);
    cv::Mat bgra;
    cv::merge(channels, bgra);
    const int up = std::max(1, 512 / std::max(g.cols, g.rows));
    if (up > 1) cv::resize(bgra, bgra, cv::Size(), up, up, cv::INTER_NEAREST);
    std::vector<std::uint8_t> png;
    if (!cv::imencode(".png", bgra, png)) {
      return Fail(fmt::format("{}: cannot encode the elevation picture",
                              (dir / (prefix + "_elevation.png")).string()));
    }
    if (auto s = WriteFileAtomically((dir / (prefix + "_elevation.png")).string(), png.data(),
                                     png.size());
        !s) {
      return s;
    }
  }

  // --- Georeference and summary
  // -------------------------------------------------------------------
  const nlohmann::json j = {
      {"point_cloud", prefix + ".ply"},
      {"point_cloud_frame", "ENU metres of the mission frame (origin below)"},
      {"grid_csv", prefix + "_grid.csv"},
      {"elevation_png", prefix + "_elevation.png"},
      {"elevation_png_range_m", {lo, hi}},
      {"elevation_png_colour_map", "viridis from the 5th to the 95th percentile, shaded by slope"},
      {"origin",
       {{"lat_deg", m.frame.origin().lat_deg},
        {"lon_deg", m.frame.origin().lon_deg},
        {"alt_m", m.frame.origin().alt_m}}},
      {"grid",
       {{"west_m", g.west_m},
        {"north_m", g.north_m},
        {"resolution_m", g.resolution_m},
        {"cols", g.cols},
        {"rows", g.rows},
        {"cell_centre",
         "east = west_m + (col + 0.5) * resolution_m, north = north_m - (row + 0.5) * "
         "resolution_m"}}},
      {"summary", nlohmann::json::parse(TerrainSummaryJson(m.summary))},
  };
  return WriteFileAtomically((dir / (prefix + ".json")).string(), JsonText(j, 2) + "\n");
}

}  // namespace aeroasis
