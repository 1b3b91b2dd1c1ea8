#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "terrain_generator.hpp"

namespace aeroasis {

namespace {

// An orthophoto larger than this would need gigabytes of map; refuse it rather than exhaust memory.
constexpr std::size_t kMaxOrthophotoCells = 64'000'000;

}  // namespace

Result<Terrain> LoadOrthophotoTerrain(const TerrainSpec& spec, const LocalFrame& frame,
                                      const std::string& source_name) {
  const double resolution_m = spec.orthophoto_resolution_m;
  if (!std::isfinite(resolution_m) || resolution_m <= 0.0) {
    return Fail(source_name +
                ": terrain.orthophoto_resolution_m: expected metres per pixel > 0, got " +
                std::to_string(resolution_m));
  }
  if (!std::isfinite(spec.base_elevation_m)) {
    return Fail(source_name + ": terrain.base_elevation_m: expected a finite height");
  }
  const std::string& path = spec.orthophoto_path;
  if (path.empty()) {
    return Fail(source_name + ": terrain.orthophoto_path: cannot read image '': no path given");
  }

  // Checked first so a wrong path gets a plain answer instead of OpenCV's decoder warnings.
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    return Fail(source_name + ": terrain.orthophoto_path: cannot read image '" + path +
                "': no such file");
  }
  cv::Mat image;
  try {
    // ANYDEPTH keeps 16-bit orthophotos at full precision; COLOR gives 3 bands even for grey ones.
    image = cv::imread(path, cv::IMREAD_COLOR | cv::IMREAD_ANYDEPTH);
  } catch (const cv::Exception& e) {
    return Fail(source_name + ": terrain.orthophoto_path: cannot read image '" + path +
                "': " + e.what());
  }
  if (image.empty()) {
    return Fail(source_name + ": terrain.orthophoto_path: cannot read image '" + path +
                "' (missing, unreadable or not an image)");
  }
  if (image.channels() != 3) {
    return Fail(source_name + ": terrain.orthophoto_path: image '" + path +
                "': expected 3 colour bands, got " + std::to_string(image.channels()));
  }
  const std::size_t cells = static_cast<std::size_t>(image.cols) * image.rows;
  if (cells > kMaxOrthophotoCells) {
    return Fail(source_name + ": terrain.orthophoto_path: image '" + path + "' has " +
                std::to_string(cells) + " pixels; at most " + std::to_string(kMaxOrthophotoCells) +
                " are supported");
  }

  double scale = 1.0;
  switch (image.depth()) {
    case CV_8U:
      scale = 1.0 / 255.0;
      break;
    case CV_16U:
      scale = 1.0 / 65535.0;
      break;
    case CV_32F:
    case CV_64F:
      scale = 1.0;
      break;
    default:
      return Fail(source_name + ": terrain.orthophoto_path: image '" + path +
                  "': unsupported pixel depth (expected 8- or 16-bit integer or float)");
  }
  cv::Mat bgr;
  image.convertTo(bgr, CV_32FC3, scale);

  const double west_m = -0.5 * image.cols * resolution_m;
  const double north_m = 0.5 * image.rows * resolution_m;
  Terrain terrain(frame, west_m, north_m, resolution_m, image.cols, image.rows, 3);
  // Elevations are ENU z: heights above the frame origin's tangent plane.
  const auto base = static_cast<float>(spec.base_elevation_m - frame.origin().alt_m);
  for (int row = 0; row < bgr.rows; ++row) {
    const auto* pixel = bgr.ptr<cv::Vec3f>(row);
    for (int col = 0; col < bgr.cols; ++col) {
      terrain.elevation(col, row) = base;
      terrain.unit(col, row) = TerrainUnit::kPlains;
      for (int band = 0; band < 3; ++band) {
        const float v = pixel[col][band];
        // NaN from a float image would poison every render; treat it as black.
        terrain.albedo(col, row, band) = std::isfinite(v) ? std::clamp(v, 0.0F, 1.0F) : 0.0F;
      }
    }
  }
  return terrain;
}

}  // namespace aeroasis
