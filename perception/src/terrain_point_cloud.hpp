#pragma once
// The terrain reconstruction's PCL side (internal): writing the cloud as PLY. PCL's headers are
// heavy, so they are included by terrain_point_cloud.cpp alone.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis::terrain_internal {

// Binary little-endian PLY with float x, y, z (ENU metres) and uchar red, green, blue.
Status WritePly(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                const std::vector<std::array<std::uint8_t, 3>>& rgb);

}  // namespace aeroasis::terrain_internal
