#pragma once
// Writing the mosaic's products (internal to mosaic.cpp): the overview PNG, its georeference
// (JSON), a GeoJSON of the footprints and track, and a KML GroundOverlay.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/mosaic.hpp"

namespace aeroasis::mosaic_internal {

struct FrameFootprint {
  std::string name;
  bool rendered = false;
  std::string reason;
  int pairs = 0;
  double gain = 1;
  Eigen::Vector3d camera_enu_m = Eigen::Vector3d::Zero();
  std::optional<std::vector<Eigen::Vector2d>> corners_en;  // ground corners, when projectable
};

Status WriteMosaicProducts(const std::string& out_dir, const std::string& prefix,
                           const LocalFrame& frame, const cv::Mat& bgra,
                           const MosaicGeoreference& georeference, const MosaicSummary& summary,
                           const std::vector<FrameFootprint>& footprints);

}  // namespace aeroasis::mosaic_internal
