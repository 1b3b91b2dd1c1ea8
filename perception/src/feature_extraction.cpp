#include "aeroasis/perception/feature_extraction.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <unordered_map>
#include <utility>

#include "aeroasis/core/pose.hpp"
#include "aeroasis/core/random.hpp"
#include "segmentation.hpp"
#include "texture_features.hpp"

namespace aeroasis {

namespace {

// Images smaller than this leave too few pixels for the texture filters and the pyramid.
constexpr int kMinImageSidePx = 16;
// Rays closer to the horizon than this (sine of the depression angle, about 3 degrees) are
// treated as missing the ground: their footprint grows without bound and the flat-ground
// assumption fails long before.
constexpr double kMinRayDepressionSine = 0.05;

// The camera model of one frame, resolved from its metadata.
struct CameraGeometry {
  CameraIntrinsics k;
  Eigen::Matrix3d enu_from_camera;
  double height_m = 0.0;
  std::optional<Eigen::Vector3d> camera_enu_m;
};

bool AllFinite(const Eigen::Matrix3d& m) { return m.allFinite(); }

// Resolves what the metadata allows; the note names the first missing or unusable field.
std::optional<CameraGeometry> ResolveCamera(const Image& image, const ImageMetadata* metadata,
                                            const LocalFrame* frame, GeolocationStatus* status,
                                            std::string* note) {
  *status = GeolocationStatus::kUnavailable;
  if (metadata == nullptr) {
    *note = "no image metadata";
    return std::nullopt;
  }
  const std::string source =
      metadata->frame_name.empty() ? "image metadata" : "metadata of " + metadata->frame_name;
  if (!metadata->intrinsics) {
    *note = source + ": no intrinsics";
    return std::nullopt;
  }
  const CameraIntrinsics& k = *metadata->intrinsics;
  if (k.width_px != image.width || k.height_px != image.height) {
    *note = fmt::format("{}: intrinsics are for {}x{} px but the image is {}x{}", source,
                        k.width_px, k.height_px, image.width, image.height);
    return std::nullopt;
  }
  if (!(std::isfinite(k.fx_px) && k.fx_px > 0 && std::isfinite(k.fy_px) && k.fy_px > 0 &&
        std::isfinite(k.cx_px) && std::isfinite(k.cy_px))) {
    *note = fmt::format(
        "{}: intrinsics fx_px={} fy_px={} cx_px={} cy_px={}: expected finite, "
        "positive focal lengths",
        source, k.fx_px, k.fy_px, k.cx_px, k.cy_px);
    return std::nullopt;
  }
  const Eigen::Matrix3d& r = metadata->rotation_body_from_camera;
  if (!AllFinite(r) || !(r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-6)) {
    *note = source + ": rotation_body_from_camera is not a rotation";
    return std::nullopt;
  }
  if (!metadata->attitude) {
    *note = source + ": no attitude";
    return std::nullopt;
  }
  const Attitude& a = *metadata->attitude;
  if (!(std::isfinite(a.yaw_deg) && std::isfinite(a.pitch_deg) && std::isfinite(a.roll_deg))) {
    *note = source + ": attitude is not finite";
    return std::nullopt;
  }
  if (!metadata->height_agl_m) {
    *note = source + ": no height_agl_m";
    return std::nullopt;
  }
  const double h = *metadata->height_agl_m;
  if (!std::isfinite(h) || h <= 0.0) {
    *note = fmt::format("{}: height_agl_m = {}: expected a positive height", source, h);
    return std::nullopt;
  }
  CameraGeometry g;
  g.k = k;
  g.enu_from_camera = RotationEnuFromBody(a) * r;
  g.height_m = h;
  *status = GeolocationStatus::kAreaOnly;
  if (!metadata->gps_position) {
    *note = source + ": no gps_position";
  } else if (frame == nullptr) {
    *note = "no LocalFrame given to place the GPS fix";
  } else if (const GeoPoint& p = *metadata->gps_position;
             !IsValidLatLon(p.lat_deg, p.lon_deg) || !std::isfinite(p.alt_m)) {
    *note = fmt::format("{}: gps_position ({}, {}, {}) is not a valid position", source, p.lat_deg,
                        p.lon_deg, p.alt_m);
  } else {
    g.camera_enu_m = frame->ToEnu(p);
    *status = GeolocationStatus::kLocated;
    note->clear();
  }
  return g;
}

struct FootprintSums {
  double area_m2 = 0, east = 0, north = 0;
  std::int64_t hits = 0;
};

// Intersects every pixel's ray with the ground plane height_m below the camera and sums, per
// label, the ground area each pixel covers and its area-weighted position. A pixel's footprint
// on the plane is h^2 / (fx fy |d_z|^3) for its unnormalised ray d = R (x, y, 1), which is linear
// in the pixel coordinates, so the whole pass is a few multiply-adds per pixel.
void SumFootprints(const CameraGeometry& g, const cv::Mat* labels, int width, int height,
                   std::vector<FootprintSums>* regions, FootprintSums* whole) {
  const Eigen::Vector3d du = g.enu_from_camera.col(0) / g.k.fx_px;
  const Eigen::Vector3d dv = g.enu_from_camera.col(1) / g.k.fy_px;
  const Eigen::Vector3d d0 = g.enu_from_camera.col(2) - g.k.cx_px * du - g.k.cy_px * dv;
  const double h = g.height_m;
  const double area_scale = h * h / (g.k.fx_px * g.k.fy_px);
  // The sums are held in registers -- the whole frame's for the pass, a region's along a run of
  // its label -- and stored once: the same additions in the same order as through memory.
  FootprintSums all = *whole;
  for (int v = 0; v < height; ++v) {
    const std::int32_t* lab = labels != nullptr ? labels->ptr<std::int32_t>(v) : nullptr;
    const Eigen::Vector3d row = d0 + v * dv;
    for (int u = 0; u < width;) {
      int end = width;
      if (lab != nullptr) {
        end = u + 1;
        while (end < width && lab[end] == lab[u]) ++end;
      }
      const int run_label = lab != nullptr ? lab[u] : -1;
      FootprintSums run = run_label >= 0 ? (*regions)[run_label] : FootprintSums{};
      for (; u < end; ++u) {
        const Eigen::Vector3d d = row + u * du;
        if (d.z() >= -kMinRayDepressionSine * d.norm()) continue;
        const double down = -d.z();
        const double area = area_scale / (down * down * down);
        const double s = h / down;  // metres along d to the plane
        const double east = s * d.x(), north = s * d.y();
        all.area_m2 += area;
        all.east += area * east;
        all.north += area * north;
        ++all.hits;
        if (run_label >= 0) {
          run.area_m2 += area;
          run.east += area * east;
          run.north += area * north;
          ++run.hits;
        }
      }
      if (run_label >= 0) (*regions)[run_label] = run;
    }
  }
  *whole = all;
}

std::optional<GroundFootprint> MakeFootprint(const FootprintSums& s, const CameraGeometry& g,
                                             const LocalFrame* frame) {
  if (s.hits == 0 || s.area_m2 <= 0) return std::nullopt;
  GroundFootprint f;
  f.area_m2 = s.area_m2;
  f.mean_gsd_m = std::sqrt(s.area_m2 / static_cast<double>(s.hits));
  if (g.camera_enu_m) {
    const Eigen::Vector3d c =
        *g.camera_enu_m + Eigen::Vector3d(s.east / s.area_m2, s.north / s.area_m2, -g.height_m);
    f.centroid_enu_m = c;
    if (frame != nullptr) f.centroid_geo = frame->ToGeo(c);
  }
  return f;
}

Result<cv::Mat> WrapImage(const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.pixels.empty()) {
    return Fail(fmt::format("image {}x{}: empty", image.width, image.height));
  }
  if (image.channels != 1 && image.channels != 3) {
    return Fail(fmt::format("image: {} channels: expected 1 (grey) or 3 (BGR)", image.channels));
  }
  const std::size_t expected =
      static_cast<std::size_t>(image.width) * image.height * image.channels;
  if (image.pixels.size() != expected) {
    return Fail(fmt::format("image {}x{}x{}: {} bytes of pixels, expected {}", image.width,
                            image.height, image.channels, image.pixels.size(), expected));
  }
  if (image.width < kMinImageSidePx || image.height < kMinImageSidePx) {
    return Fail(fmt::format("image {}x{}: too small for feature extraction (at least {}x{})",
                            image.width, image.height, kMinImageSidePx, kMinImageSidePx));
  }
  // The cv::Mat only reads: OpenCV has no const view, so the cast is confined to this wrapper.
  return cv::Mat(image.height, image.width, CV_8UC(image.channels),
                 const_cast<std::uint8_t*>(image.pixels.data()));
}

LabelImage ToLabelImage(const cv::Mat& labels) {
  LabelImage out;
  out.width = labels.cols;
  out.height = labels.rows;
  out.labels.resize(static_cast<std::size_t>(labels.cols) * labels.rows);
  assert(labels.isContinuous());
  std::memcpy(out.labels.data(), labels.ptr<std::int32_t>(0),
              out.labels.size() * sizeof(std::int32_t));
  return out;
}

}  // namespace

const ParameterTable<FeatureExtractionOptions>& FeatureExtractionOptions::Parameters() {
  static const ParameterTable<FeatureExtractionOptions> table({
      {"segmentation_max_side_px", &FeatureExtractionOptions::segmentation_max_side_px,
       ParameterRange::Closed(32, 8192), "px",
       "longer frames are segmented on a copy shrunk by a power of two"},
      {"superpixel_size_px", &FeatureExtractionOptions::superpixel_size_px,
       ParameterRange::Closed(4, 256), "px", "SLIC seeding grid side on the segmentation image"},
      {"superpixel_compactness", &FeatureExtractionOptions::superpixel_compactness,
       ParameterRange::Closed(0.01, 1000), "",
       "SLIC spatial regularisation: larger gives rounder cells"},
      {"superpixel_iterations", &FeatureExtractionOptions::superpixel_iterations,
       ParameterRange::Closed(1, 50), "", "SLIC iterations"},
      {"context_merge_threshold", &FeatureExtractionOptions::context_merge_threshold,
       ParameterRange::Closed(0, 100), "",
       "adjacent regions merge by context below this appearance distance"},
      {"pixel_merge_threshold", &FeatureExtractionOptions::pixel_merge_threshold,
       ParameterRange::Closed(0, 100), "", "then by their pixels below this"},
      {"min_region_px", &FeatureExtractionOptions::min_region_px, ParameterRange::Closed(0, 1e8),
       "px", "smaller regions merge into their most similar neighbour"},
      {"max_regions", &FeatureExtractionOptions::max_regions, ParameterRange::Closed(1, 4096), "",
       "merging goes on until at most this many remain"},
      {"texture_max_side_px", &FeatureExtractionOptions::texture_max_side_px,
       ParameterRange::Closed(32, 8192), "px", "the Gabor bank runs on a copy at most this long"},
      {"gabor_sigma_per_wavelength", &FeatureExtractionOptions::gabor_sigma_per_wavelength,
       ParameterRange::Closed(0.25, 1.5), "", "Gabor envelope width, of its wavelength"},
      {"glcm_levels", &FeatureExtractionOptions::glcm_levels, ParameterRange::Closed(2, 64), "",
       "grey levels of the co-occurrence matrices"},
      {"nodata_black_max", &FeatureExtractionOptions::nodata_black_max,
       ParameterRange::Closed(0, 254), "DN",
       "a pixel this dark in every band is a no-data candidate"},
      {"nodata_white_min", &FeatureExtractionOptions::nodata_white_min,
       ParameterRange::Closed(1, 255), "DN",
       "a pixel this bright in every band is a no-data candidate"},
      {"nodata_min_area_px", &FeatureExtractionOptions::nodata_min_area_px,
       ParameterRange::Closed(1, 1e8), "px",
       "candidates count as no-data in groups at least this large"},
      {"nodata_margin_px", &FeatureExtractionOptions::nodata_margin_px,
       ParameterRange::Closed(0, 32), "px",
       "pixels this close to no-data are left out of the statistics"},
      {"saturation_level", &FeatureExtractionOptions::saturation_level,
       ParameterRange::Closed(1, 255), "DN", "saturated when any band reaches this"},
      {"black_level", &FeatureExtractionOptions::black_level, ParameterRange::Closed(0, 254), "DN",
       "black-clipped when every band is at most this"},
  });
  return table;
}

Status FeatureExtractionOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (nodata_black_max >= nodata_white_min) {
    return Fail(fmt::format("{}.nodata_black_max: expected below nodata_white_min ({}), got {}",
                            source, nodata_white_min, nodata_black_max));
  }
  if (black_level >= saturation_level) {
    return Fail(fmt::format("{}.black_level: expected below saturation_level ({}), got {}", source,
                            saturation_level, black_level));
  }
  return Ok();
}

const char* FeatureGroupName(FeatureGroup group) {
  switch (group) {
    case FeatureGroup::kIntensity:
      return "intensity";
    case FeatureGroup::kColour:
      return "colour";
    case FeatureGroup::kGradient:
      return "gradient";
    case FeatureGroup::kTexture:
      return "texture";
    case FeatureGroup::kStructure:
      return "structure";
    case FeatureGroup::kDataQuality:
      return "data_quality";
    case FeatureGroup::kShape:
      return "shape";
  }
  return "unknown";
}

const char* GeolocationStatusName(GeolocationStatus status) {
  switch (status) {
    case GeolocationStatus::kLocated:
      return "located";
    case GeolocationStatus::kAreaOnly:
      return "area_only";
    case GeolocationStatus::kUnavailable:
      return "unavailable";
  }
  return "unknown";
}

const std::vector<FeatureInfo>& FeatureCatalog(int channels) {
  assert(channels == 1 || channels == 3);
  static const std::vector<FeatureInfo> grey = feature_detail::BuildCatalog(1);
  static const std::vector<FeatureInfo> colour = feature_detail::BuildCatalog(3);
  return channels == 3 ? colour : grey;
}

const std::vector<std::string>& FeatureNames(int channels) {
  auto names_of = [](int c) {
    std::vector<std::string> names;
    for (const FeatureInfo& f : FeatureCatalog(c)) names.push_back(f.name);
    return names;
  };
  static const std::vector<std::string> grey = names_of(1);
  static const std::vector<std::string> colour = names_of(3);
  return channels == 3 ? colour : grey;
}

std::optional<int> FeatureIndex(int channels, const std::string& name) {
  auto index_of = [](int c) {
    std::unordered_map<std::string, int> index;
    const std::vector<std::string>& names = FeatureNames(c);
    for (std::size_t i = 0; i < names.size(); ++i) index.emplace(names[i], static_cast<int>(i));
    return index;
  };
  static const std::unordered_map<std::string, int> grey = index_of(1);
  static const std::unordered_map<std::string, int> colour = index_of(3);
  const auto& index = channels == 3 ? colour : grey;
  const auto it = index.find(name);
  if (it == index.end()) return std::nullopt;
  return it->second;
}

struct FeatureExtractor::Impl {
  FeatureExtractionOptions options;
  feature_detail::FeatureComputer computer;
  feature_detail::Segmenter segmenter;
  cv::Mat labels;
  std::vector<double> values;
  std::vector<feature_detail::RegionGeometry> geometry;
};

FeatureExtractor::FeatureExtractor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept = default;
FeatureExtractor::~FeatureExtractor() = default;

Result<FeatureExtractor> FeatureExtractor::Create(const FeatureExtractionOptions& options) {
  if (Status s = options.Validate(); !s) return tl::unexpected(s.error());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  return FeatureExtractor(std::move(impl));
}

const FeatureExtractionOptions& FeatureExtractor::options() const { return impl_->options; }

Result<FeatureExtractionResult> FeatureExtractor::Extract(const Image& image,
                                                          const ImageMetadata* metadata,
                                                          const LocalFrame* frame) {
  Result<cv::Mat> mat = WrapImage(image);
  if (!mat) {
    if (metadata != nullptr && !metadata->frame_name.empty()) {
      return Fail(metadata->frame_name + ": " + mat.error().message);
    }
    return tl::unexpected(mat.error());
  }
  Impl& m = *impl_;
  m.computer.Prepare(*mat, m.options);
  const int count = m.segmenter.Run(*mat, m.computer.nodata_mask(), m.options, &m.labels);

  FeatureExtractionResult out;
  out.channels = image.channels;
  const int nf = m.computer.feature_count();
  feature_detail::RegionGeometry whole;
  m.computer.Accumulate(m.labels, count, &m.values, &m.geometry, &out.image_features, &whole);
  out.regions.resize(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    RegionFeatures& r = out.regions[i];
    const feature_detail::RegionGeometry& g = m.geometry[i];
    r.id = i;
    r.area_px = g.area_px;
    r.centroid_px = {g.centroid_x, g.centroid_y};
    r.bbox_x0 = g.x0;
    r.bbox_y0 = g.y0;
    r.bbox_x1 = g.x1;
    r.bbox_y1 = g.y1;
    r.neighbours = g.neighbours;
    r.values.assign(m.values.begin() + static_cast<std::ptrdiff_t>(i) * nf,
                    m.values.begin() + static_cast<std::ptrdiff_t>(i + 1) * nf);
  }

  if (const std::optional<CameraGeometry> camera =
          ResolveCamera(image, metadata, frame, &out.geolocation, &out.geolocation_note)) {
    std::vector<FootprintSums> sums(static_cast<std::size_t>(count));
    FootprintSums all;
    SumFootprints(*camera, &m.labels, image.width, image.height, &sums, &all);
    for (int i = 0; i < count; ++i) out.regions[i].ground = MakeFootprint(sums[i], *camera, frame);
    out.image_ground = MakeFootprint(all, *camera, frame);
  }
  out.labels = ToLabelImage(m.labels);
  return out;
}

Result<std::vector<double>> FeatureExtractor::ExtractImageFeatures(const Image& image) {
  Result<cv::Mat> mat = WrapImage(image);
  if (!mat) return tl::unexpected(mat.error());
  impl_->computer.Prepare(*mat, impl_->options);
  std::vector<double> values;
  feature_detail::RegionGeometry whole;
  impl_->computer.AccumulateWhole(&values, &whole);
  return values;
}

Result<LabelImage> FeatureExtractor::Segment(const Image& image) {
  Result<cv::Mat> mat = WrapImage(image);
  if (!mat) return tl::unexpected(mat.error());
  Impl& m = *impl_;
  // The no-data mask is part of the segmentation: fill never merges into terrain.
  m.computer.PrepareBands(*mat, m.options);
  m.segmenter.Run(*mat, m.computer.nodata_mask(), m.options, &m.labels);
  return ToLabelImage(m.labels);
}

Image RenderLabels(const LabelImage& labels, const Image* base, double alpha) {
  Image out;
  out.width = labels.width;
  out.height = labels.height;
  out.channels = 3;
  out.pixels.assign(static_cast<std::size_t>(labels.width) * labels.height * 3, 0);
  assert(base == nullptr || (base->width == labels.width && base->height == labels.height));
  const bool blend = base != nullptr && base->width == labels.width &&
                     base->height == labels.height && (base->channels == 1 || base->channels == 3);
  alpha = std::clamp(alpha, 0.0, 1.0);
  for (int y = 0; y < labels.height; ++y) {
    for (int x = 0; x < labels.width; ++x) {
      const std::int32_t id = labels.at(x, y);
      std::uint8_t* px = &out.pixels[(static_cast<std::size_t>(y) * labels.width + x) * 3];
      const bool edge = (x + 1 < labels.width && labels.at(x + 1, y) != id) ||
                        (y + 1 < labels.height && labels.at(x, y + 1) != id);
      if (edge) {
        px[0] = px[1] = px[2] = 255;
        continue;
      }
      const std::uint64_t h = Mix64(static_cast<std::uint64_t>(id) + 0x9E3779B97F4A7C15ULL);
      for (int c = 0; c < 3; ++c) {
        // 64..255 per channel: no region is drawn near-black, which would read as no-data.
        double colour = 64 + static_cast<double>((h >> (8 * c)) & 0xff) * (191.0 / 255.0);
        if (blend) {
          const int bc = base->channels == 3 ? c : 0;
          colour = alpha * colour + (1.0 - alpha) * base->at(x, y, bc);
        }
        px[c] = static_cast<std::uint8_t>(std::clamp(colour + 0.5, 0.0, 255.0));
      }
    }
  }
  return out;
}

}  // namespace aeroasis
