#pragma once
// Pinhole cameras fixed to the gondola, and rendering of what they see of the terrain.
#include <Eigen/Core>
#include <memory>
#include <optional>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "aeroasis/sim/world_spec.hpp"
#include "aeroasis/vehicle/camera_mount.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

struct CameraModel {
  CameraIntrinsics intrinsics;
  // Columns are the camera axes (x right, y down, z optical) expressed in the body FLU frame.
  Eigen::Matrix3d rotation_body_from_camera = Eigen::Matrix3d::Identity();
  int channels = 1;
  double noise_stddev = 0;

  // A nadir-looking camera whose image top points forward, from a scenario's camera spec.
  static CameraModel DownLooking(const CameraSpec& spec);

  // Pixel of a world point seen from the vehicle pose; nullopt behind the camera or off the image.
  std::optional<Eigen::Vector2d> Project(const Pose& vehicle_pose,
                                         const Eigen::Vector3d& point_enu_m) const;
  // Unit ray (ENU) through a pixel from the vehicle pose.
  Eigen::Vector3d RayEnu(const Pose& vehicle_pose, const Eigen::Vector2d& pixel) const;
};

// Renders one terrain for any number of cameras, keeping what their frames share: the surface's
// elevation, slope and albedo interleaved per cell, filled tile by tile the first time a frame
// sees the tile (tiles no frame sees take no memory). One per simulator, used from one thread;
// the terrain must outlive it.
class TerrainRenderer {
 public:
  explicit TerrainRenderer(const Terrain& terrain);
  ~TerrainRenderer();
  TerrainRenderer(TerrainRenderer&&) noexcept;
  TerrainRenderer& operator=(TerrainRenderer&&) = delete;

  // The terrain as seen by the camera from the vehicle's true pose: ray-cast per pixel onto the
  // elevation, albedo with slope shading, plus Gaussian pixel noise from `noise` when given.
  // Pixels whose ray misses the map are black.
  Image Render(const CameraModel& camera, const Pose& vehicle_pose, Rng* noise);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// One frame without keeping anything for the next (tests, benchmarks): TerrainRenderer::Render.
Image RenderView(const Terrain& terrain, const CameraModel& camera, const Pose& vehicle_pose,
                 Rng* noise);

}  // namespace aeroasis
