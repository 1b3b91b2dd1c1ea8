#include "terrain_point_cloud.hpp"

#include <fmt/format.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/perception/terrain_reconstruction.hpp"

namespace aeroasis {

std::vector<bool> StatisticalInliers(const std::vector<Eigen::Vector3d>& points, int neighbours,
                                     double stddev_mult) {
  std::vector<bool> keep(points.size(), true);
  if (points.size() <= static_cast<std::size_t>(std::max(neighbours, 1))) return keep;
  // PCL's points are float: centre them so that metre-scale coordinates keep their precision.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : points) centre += p;
  centre /= static_cast<double>(points.size());
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& p : points) {
    const Eigen::Vector3f q = (p - centre).cast<float>();
    cloud->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  }
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> filter(/*extract_removed_indices=*/true);
  filter.setInputCloud(cloud);
  filter.setMeanK(neighbours);
  filter.setStddevMulThresh(stddev_mult);
  pcl::Indices inliers;
  filter.filter(inliers);
  std::fill(keep.begin(), keep.end(), false);
  for (const auto i : inliers) keep[static_cast<std::size_t>(i)] = true;
  return keep;
}

namespace terrain_internal {

Status WritePly(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                const std::vector<std::array<std::uint8_t, 3>>& rgb) {
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  cloud.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    pcl::PointXYZRGB p;
    p.x = static_cast<float>(points[i].x());
    p.y = static_cast<float>(points[i].y());
    p.z = static_cast<float>(points[i].z());
    p.r = rgb[i][0];
    p.g = rgb[i][1];
    p.b = rgb[i][2];
    cloud.push_back(p);
  }
  std::string bytes;
  if (cloud.empty()) {
    // PCL refuses an empty cloud; an empty PLY is still a valid answer.
    bytes =
        "ply\nformat binary_little_endian 1.0\ncomment aeroasis terrain (empty)\nelement vertex "
        "0\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty "
        "uchar green\nproperty uchar blue\nend_header\n";
  } else {
    // PCL writes to a file: a scratch one, whose bytes then go through the atomic writer (temp,
    // fsync, rename) so that a reader never sees half a cloud.
    const std::string scratch = path + ".pcl-scratch";
    // Binary, and without PCL's "camera" element (a viewpoint some viewers do not expect).
    pcl::PLYWriter writer;
    if (writer.write(scratch, cloud, /*binary=*/true, /*use_camera=*/false) != 0) {
      return Fail(fmt::format("{}: cannot write the point cloud", path));
    }
    std::ifstream in(scratch, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    const bool read_ok = !in.bad();
    in.close();
    std::error_code ec;
    std::filesystem::remove(scratch, ec);
    if (!read_ok) return Fail(fmt::format("{}: cannot write the point cloud", path));
  }
  return WriteFileAtomically(path, bytes);
}

}  // namespace terrain_internal
}  // namespace aeroasis
