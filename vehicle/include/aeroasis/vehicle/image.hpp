#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/pose.hpp"

namespace aeroasis {

enum class CameraId {
  kNavigation,  // down-looking, narrow, for image-based motion estimation
  kScience,     // down-looking wide-angle, colour, for feature extraction and analysis
};
const char* CameraIdName(CameraId id);

// Pinhole intrinsics, pixels; (0,0) is the centre of the top-left pixel. No distortion model.
struct CameraIntrinsics {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0;
  double fy_px = 0;
  double cx_px = 0;
  double cy_px = 0;

  // What a focal length alone gives: square pixels, the principal point at the image centre,
  // (w-1)/2 and (h-1)/2 since pixel centres are at integer coordinates.
  static CameraIntrinsics Centred(int width, int height, double focal_length_px) {
    return {width, height, focal_length_px, focal_length_px, (width - 1) / 2.0, (height - 1) / 2.0};
  }
};

// Row-major interleaved 8-bit pixels; 3-channel images are in OpenCV's BGR order so perception can
// wrap them in a cv::Mat without copying.
struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<std::uint8_t> pixels;

  bool empty() const { return pixels.empty(); }
  std::uint8_t at(int x, int y, int c = 0) const {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
};

// What is known about a frame when it is taken: from the vehicle's own sensors, never the truth.
struct ImageMetadata {
  CameraId camera = CameraId::kNavigation;
  MissionTime t = 0;
  std::string frame_name;  // file name in a recorded flight, if any
  std::optional<CameraIntrinsics> intrinsics;
  Eigen::Matrix3d rotation_body_from_camera = Eigen::Matrix3d::Identity();
  std::optional<GeoPoint> gps_position;
  std::optional<double> height_agl_m;
  std::optional<Attitude> attitude;
};

struct CapturedImage {
  Image image;
  ImageMetadata metadata;
};

}  // namespace aeroasis
