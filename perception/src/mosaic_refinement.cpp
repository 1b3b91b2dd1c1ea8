#include "mosaic_refinement.hpp"

#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>

#include "aeroasis/core/pose.hpp"
#include "ceres_solver.hpp"
#include "pose_priors.hpp"

namespace aeroasis::mosaic_internal {
namespace {

using perception_internal::CameraRay;
using perception_internal::OrientationPrior;

// The ground point (east, north) of a camera ray on the plane pos[2] below the camera at
// (pos[0], pos[1]); false when the ray does not point down.
template <typename T>
bool GroundOf(const T* pos, const T* q, const Eigen::Vector3d& ray, T* ground) {
  const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
  const Eigen::Matrix<T, 3, 1> d = rotation * ray.cast<T>();
  if (!(d.z() < T(-1e-3))) return false;
  ground[0] = pos[0] - pos[2] * d.x() / d.z();
  ground[1] = pos[1] - pos[2] * d.y() / d.z();
  return true;
}

// Both ground points of one correspondence coincide.
struct PairCost {
  Eigen::Vector3d ray_a;
  Eigen::Vector3d ray_b;
  double inv_sigma_m;

  template <typename T>
  bool operator()(const T* pos_a, const T* q_a, const T* pos_b, const T* q_b, T* r) const {
    T ga[2];
    T gb[2];
    if (!GroundOf(pos_a, q_a, ray_a, ga) || !GroundOf(pos_b, q_b, ray_b, gb)) return false;
    r[0] = (ga[0] - gb[0]) * inv_sigma_m;
    r[1] = (ga[1] - gb[1]) * inv_sigma_m;
    return true;
  }
};

// Position (east, north) and height above ground near their estimates.
struct PositionPrior {
  Eigen::Vector3d prior;
  double inv_sigma_en;
  double inv_sigma_height;

  template <typename T>
  bool operator()(const T* pos, T* r) const {
    r[0] = (pos[0] - prior.x()) * inv_sigma_en;
    r[1] = (pos[1] - prior.y()) * inv_sigma_en;
    r[2] = (pos[2] - prior.z()) * inv_sigma_height;
    return true;
  }
};

}  // namespace

void SetRotationEnuFromCamera(const Eigen::Matrix3d& enu_from_camera, FramePose* pose) {
  // enu_from_body = Rz(90 deg - yaw) Ry(-pitch) Rx(roll), see RotationEnuFromBody.
  const Eigen::Matrix3d r = enu_from_camera * pose->view.rotation_body_from_camera.transpose();
  const double pitch = std::asin(std::clamp(r(2, 0), -1.0, 1.0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double enu_yaw = std::atan2(r(1, 0), r(0, 0));
  pose->heading_deg = WrapDeg360(90.0 - RadToDeg(enu_yaw));
  pose->view.pitch_deg = RadToDeg(pitch);
  pose->view.roll_deg = RadToDeg(roll);
}

double PairRmsM(const std::vector<FramePose>& poses, const std::vector<PairConstraint>& pairs) {
  double sum = 0;
  long long n = 0;
  for (const PairConstraint& p : pairs) {
    for (std::size_t i = 0; i < p.points_a.size(); ++i) {
      const auto ga = poses[p.a].GroundPoint(p.points_a[i], 1);
      const auto gb = poses[p.b].GroundPoint(p.points_b[i], 1);
      if (!ga || !gb) continue;
      sum += (*ga - *gb).squaredNorm();
      ++n;
    }
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

RefinementResult RefinePoses(const std::vector<FramePose>& priors,
                             const std::vector<PairConstraint>& pairs,
                             const MosaicOptions& options) {
  RefinementResult result;
  result.poses = priors;
  result.rms_before_m = PairRmsM(priors, pairs);
  result.rms_after_m = result.rms_before_m;
  result.termination = "not-run";
  if (pairs.empty()) {
    result.message = "no registered pairs: every frame stays at its pose estimate";
    return result;
  }
  const std::size_t n = priors.size();
  std::vector<std::array<double, 3>> position(n);
  std::vector<std::array<double, 4>> rotation(n);  // Eigen's order: x, y, z, w
  std::vector<bool> used(n, false);
  for (const PairConstraint& p : pairs) used[p.a] = used[p.b] = true;

  // Declared before the problem, which does not own it, so that it outlives the problem.
  ceres::EigenQuaternionManifold quaternion_manifold;
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (std::size_t i = 0; i < n; ++i) {
    if (!used[i]) continue;
    const FramePose& f = priors[i];
    position[i] = {f.position_enu_m.x(), f.position_enu_m.y(), f.height_agl_m};
    const Eigen::Quaterniond q(f.RotationEnuFromCamera());
    rotation[i] = {q.x(), q.y(), q.z(), q.w()};
    problem.AddParameterBlock(position[i].data(), 3);
    problem.AddParameterBlock(rotation[i].data(), 4, &quaternion_manifold);
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PositionPrior, 3, 3>(new PositionPrior{
                                 Eigen::Vector3d(position[i][0], position[i][1], position[i][2]),
                                 1.0 / f.position_sigma_m, 1.0 / f.height_sigma_m}),
                             nullptr, position[i].data());
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<OrientationPrior, 3, 4>(new OrientationPrior{
            q.inverse(), 1.0 / DegToRad(f.tilt_sigma_deg), 1.0 / DegToRad(f.heading_sigma_deg)}),
        nullptr, rotation[i].data());
  }
  // One loss for every correspondence; the problem owns it and deletes it once.
  ceres::LossFunction* loss = new ceres::HuberLoss(options.huber_sigmas);
  for (const PairConstraint& p : pairs) {
    const FramePose& fa = priors[p.a];
    const FramePose& fb = priors[p.b];
    const double sigma_m =
        options.pixel_sigma_px *
        std::max(0.5 * (fa.GroundSampleDistanceM() + fb.GroundSampleDistanceM()), 1e-4);
    for (std::size_t i = 0; i < p.points_a.size(); ++i) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<PairCost, 2, 3, 4, 3, 4>(
              new PairCost{CameraRay(fa.view.intrinsics, p.points_a[i]),
                           CameraRay(fb.view.intrinsics, p.points_b[i]), 1.0 / sigma_m}),
          loss, position[p.a].data(), rotation[p.a].data(), position[p.b].data(),
          rotation[p.b].data());
    }
  }
  const ceres::Solver::Options solver_options = perception_internal::QuietSolverOptions(
      ceres::SPARSE_NORMAL_CHOLESKY, options.max_iterations,
      options.max_solver_time_s.value_or(perception_internal::kNoSolverTimeLimit));
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  result.message = summary.BriefReport();
  result.iterations = static_cast<int>(summary.iterations.size());
  if (summary.termination_type == ceres::CONVERGENCE) {
    result.termination = "converged";
  } else if (summary.termination_type == ceres::NO_CONVERGENCE ||
             summary.termination_type == ceres::USER_SUCCESS) {
    result.termination = "budget";
  } else {
    result.termination = "failed";
    return result;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!used[i]) continue;
    FramePose& f = result.poses[i];
    f.position_enu_m.x() = position[i][0];
    f.position_enu_m.y() = position[i][1];
    f.height_agl_m = position[i][2];
    const Eigen::Quaterniond q(rotation[i][3], rotation[i][0], rotation[i][1], rotation[i][2]);
    SetRotationEnuFromCamera(q.normalized().toRotationMatrix(), &f);
  }
  result.rms_after_m = PairRmsM(result.poses, pairs);
  return result;
}

std::vector<double> FitGains(const std::vector<FramePose>& poses,
                             const std::vector<BlockMeans>& blocks,
                             const std::vector<PairConstraint>& pairs) {
  const int n = static_cast<int>(poses.size());
  std::vector<double> gains(static_cast<std::size_t>(n), 1.0);
  if (n == 0) return gains;
  // Unknowns: log gain per frame. Each overlapping block gives log g_a - log g_b =
  // log m_b - log m_a (sigma kObsSigma); each gain has the prior log g = 0 (sigma kPriorSigma).
  constexpr double kObsSigma = 0.05;
  constexpr double kPriorSigma = 0.3;
  constexpr double kMinMean = 8.0;  // darker blocks say little about the exposure
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  const double w_obs = 1.0 / (kObsSigma * kObsSigma);
  const double w_prior = 1.0 / (kPriorSigma * kPriorSigma);
  for (int i = 0; i < n; ++i) triplets.emplace_back(i, i, w_prior);
  int observations = 0;
  for (const PairConstraint& p : pairs) {
    const FramePose& fa = poses[p.a];
    const FramePose& fb = poses[p.b];
    const BlockMeans& ma = blocks[p.a];
    const BlockMeans& mb = blocks[p.b];
    if (ma.empty() || mb.empty()) continue;
    const Eigen::Matrix3d b_from_a = fb.GroundFromPixel().inverse() * fa.GroundFromPixel();
    const double wa = fa.view.intrinsics.width_px, ha = fa.view.intrinsics.height_px;
    const double wb = fb.view.intrinsics.width_px, hb = fb.view.intrinsics.height_px;
    const double bw_b = wb / kGainBlocksX, bh_b = hb / kGainBlocksY;
    for (int by = 0; by < kGainBlocksY; ++by) {
      for (int bx = 0; bx < kGainBlocksX; ++bx) {
        const double mean_a = ma[static_cast<std::size_t>(by * kGainBlocksX + bx)];
        if (mean_a < kMinMean) continue;
        const Eigen::Vector3d u((bx + 0.5) * wa / kGainBlocksX, (by + 0.5) * ha / kGainBlocksY,
                                1.0);
        const Eigen::Vector3d v = b_from_a * u;
        if (!(std::abs(v.z()) > 1e-12)) continue;
        // Block-grid coordinates in b, interpolated between block centres.
        const double gx = v.x() / v.z() / bw_b - 0.5;
        const double gy = v.y() / v.z() / bh_b - 0.5;
        if (!(gx >= 0 && gy >= 0 && gx <= kGainBlocksX - 1 && gy <= kGainBlocksY - 1)) continue;
        const int x0 = std::min(static_cast<int>(gx), kGainBlocksX - 2);
        const int y0 = std::min(static_cast<int>(gy), kGainBlocksY - 2);
        const double fx = gx - x0, fy = gy - y0;
        const auto at = [&](int x, int y) {
          return static_cast<double>(mb[static_cast<std::size_t>(y * kGainBlocksX + x)]);
        };
        const double mean_b = (1 - fx) * (1 - fy) * at(x0, y0) + fx * (1 - fy) * at(x0 + 1, y0) +
                              (1 - fx) * fy * at(x0, y0 + 1) + fx * fy * at(x0 + 1, y0 + 1);
        if (mean_b < kMinMean) continue;
        const double d = std::log(mean_b) - std::log(mean_a);
        const int a = static_cast<int>(p.a), b = static_cast<int>(p.b);
        triplets.emplace_back(a, a, w_obs);
        triplets.emplace_back(b, b, w_obs);
        triplets.emplace_back(a, b, -w_obs);
        triplets.emplace_back(b, a, -w_obs);
        rhs[a] += w_obs * d;
        rhs[b] -= w_obs * d;
        ++observations;
      }
    }
  }
  if (observations == 0) return gains;
  Eigen::SparseMatrix<double> normal(n, n);
  normal.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal);
  if (solver.info() != Eigen::Success) return gains;
  const Eigen::VectorXd log_gain = solver.solve(rhs);
  if (solver.info() != Eigen::Success) return gains;
  for (int i = 0; i < n; ++i)
    gains[static_cast<std::size_t>(i)] = std::clamp(std::exp(log_gain[i]), 0.5, 2.0);
  return gains;
}

std::optional<RadialVignetting> FitVignetting(const std::vector<BlockMeans>& blocks,
                                              int min_frames) {
  constexpr int kBlocks = kGainBlocksX * kGainBlocksY;
  std::vector<std::vector<double>> relative(kBlocks);
  int frames = 0;
  for (const BlockMeans& b : blocks) {
    if (static_cast<int>(b.size()) != kBlocks) continue;
    double mean = 0;
    for (float v : b) mean += v;
    mean /= kBlocks;
    if (mean < 8) continue;  // a dark frame says little
    for (int i = 0; i < kBlocks; ++i) relative[static_cast<std::size_t>(i)].push_back(b[i] / mean);
    ++frames;
  }
  if (frames < min_frames) return std::nullopt;
  // v = a + b r^2 + c r^4 through the per-block medians, then normalised to v(0) = 1.
  Eigen::Matrix<double, kBlocks, 3> a;
  Eigen::Matrix<double, kBlocks, 1> y;
  for (int by = 0; by < kGainBlocksY; ++by) {
    for (int bx = 0; bx < kGainBlocksX; ++bx) {
      const int i = by * kGainBlocksX + bx;
      auto& v = relative[static_cast<std::size_t>(i)];
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      const double dx = (bx + 0.5) / kGainBlocksX * 2 - 1;
      const double dy = (by + 0.5) / kGainBlocksY * 2 - 1;
      const double r2 = (dx * dx + dy * dy) / 2;  // 1 at the corners
      a.row(i) << 1.0, r2, r2 * r2;
      y[i] = v[v.size() / 2];
    }
  }
  const Eigen::Vector3d fit = a.colPivHouseholderQr().solve(y);
  if (!(fit[0] > 0.1)) return std::nullopt;
  RadialVignetting v{fit[1] / fit[0], fit[2] / fit[0]};
  // A fall-off that a camera could have: not below 0.3 nor above 1.5 anywhere in the frame.
  for (double r = 0; r <= 1.0001; r += 0.1) {
    if (!(v.At(r) > 0.3 && v.At(r) < 1.5)) return std::nullopt;
  }
  return v;
}

}  // namespace aeroasis::mosaic_internal
