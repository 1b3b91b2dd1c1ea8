#pragma once
// Feature extraction for science analysis (consumed by the signatures, novelty and
// bad-data detection): segments a science-camera image into regions that follow the
// terrain units, and describes each region -- and the whole frame -- by a vector of NAMED
// features (brightness per band, texture, gradient sharpness, data quality, shape), plus where the
// region lies on the ground when the camera model and pose are known.
//
// The feature vector is always finite and its layout depends only on the channel count
// (FeatureCatalog), so signature and novelty models can be learned over it by name. Quantities
// that exist only with metadata (areas in m^2, ground positions) are typed optional fields next
// to the vector rather than NaN entries inside it: a model learned on tiles without metadata
// (the HiRISE set) would otherwise meet NaN in every row.
//
// OpenCV stays out of this header; the extractor keeps its scratch images behind a pointer and
// reuses them, so a stream of same-size frames does not reallocate (and page-fault) them.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// Every tunable of the extractor, with its default. Pixel sizes are in full-resolution pixels of
// the input image unless the name says otherwise.
struct FeatureExtractionOptions {
  // --- Segmentation -------------------------------------------------------------------------
  // Frames whose longer side exceeds this are segmented on a copy shrunk by a power of two (area
  // averaging); the labels are then scaled back up. SLIC's cost grows with the pixel count.
  int segmentation_max_side_px = 512;
  // SLIC superpixel size (side of the seeding grid) on the segmentation image, pixels.
  int superpixel_size_px = 12;
  // SLIC's spatial regularisation ("ruler"): larger gives rounder, less edge-following cells.
  double superpixel_compactness = 10.0;
  int superpixel_iterations = 4;
  // Adjacent regions merge while their appearance distance is below these (the largest, over
  // the descriptors of one scale, of the Gaussian Bhattacharyya distance between the regions'
  // pixel populations; see segmentation.cpp). First by context -- each pixel's surroundings
  // over about a superpixel, which joins the crests and troughs of one dune field -- then by the
  // pixels themselves, which joins the cells along a boundary to the unit they resemble. Within
  // a unit the context varies more from cell to cell than the pixels do, hence the two values.
  // Larger merges more.
  double context_merge_threshold = 0.3;
  double pixel_merge_threshold = 0.1;
  // Regions smaller than this are merged into their most similar neighbour (no-data regions only
  // into no-data neighbours, so a fill border is never blended into terrain).
  int min_region_px = 400;
  // Merging continues past the thresholds until at most this many regions remain.
  int max_regions = 64;

  // --- Texture --------------------------------------------------------------------------------
  // The Gabor filter bank runs on a copy shrunk by a power of two so that its longer side is at
  // most this; the wavelengths in the feature names are pixels of that texture image.
  int texture_max_side_px = 512;
  // Gaussian envelope width of the Gabor filters as a fraction of their wavelength (0.5: about
  // one octave of bandwidth, which matches the octave spacing of the wavelengths).
  double gabor_sigma_per_wavelength = 0.5;
  // Grey levels of the co-occurrence matrices; each region is quantised over its own 2nd-98th
  // percentile range, so GLCM features describe structure rather than contrast.
  int glcm_levels = 16;

  // --- Data quality -----------------------------------------------------------------------------
  // A pixel is a no-data candidate when every band is <= nodata_black_max (black fill, with room
  // for JPEG ringing) or >= nodata_white_min (white fill); candidates count as no-data only in
  // 8-connected groups of at least nodata_min_area_px, so a few dark shadow pixels do not.
  int nodata_black_max = 3;
  int nodata_white_min = 252;
  int nodata_min_area_px = 32;
  // Pixels this close to no-data are left out of the appearance statistics (JPEG ringing and
  // the fill edge would otherwise dominate gradients and texture).
  int nodata_margin_px = 2;
  // A pixel is saturated when any band is >= saturation_level and black-clipped when every band
  // is <= black_level.
  int saturation_level = 255;
  int black_level = 0;

  // Ranges, units and descriptions (feature_extraction.cpp); Validate names the first field out
  // of range; Describe gives one line "name=value ..." of the effective values.
  static const ParameterTable<FeatureExtractionOptions>& Parameters();
  Status Validate(std::string_view source = "features") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// What a feature measures, so a scientist editing a signature file can read what a name means.
enum class FeatureGroup {
  kIntensity,    // brightness/albedo statistics of one band
  kColour,       // chromaticity (3-channel images only)
  kGradient,     // edge strength and sharpness (blur detection), orientation structure
  kTexture,      // LBP, Gabor and GLCM texture
  kStructure,    // layout of brightness within the region: radial models, dark/bright blobs
  kDataQuality,  // saturation, black clipping and no-data fill (bad-data detection)
  kShape,        // region geometry in the image
};
const char* FeatureGroupName(FeatureGroup group);

struct FeatureInfo {
  std::string name;  // unique, snake_case, stable across versions
  FeatureGroup group;
  std::string unit;  // "reflectance" (DN/255), "fraction", "px", "deg", "bits", "ratio", ...
  std::string description;
};

// The feature layout for 1-channel (grey) or 3-channel (BGR) images; any other count is a
// programmer error (images are validated before they get here). The grey features come first
// and are the same for both layouts, so a model learned on grey tiles can be applied to the
// grey features of colour frames. Every entry has a description and unit; in order:
//   grey_{mean,std,p05,p25,p50,p75,p95}, grey_{skewness,kurtosis,bimodality,dark_tail_fraction,
//     bright_tail_fraction,entropy,quantile_skewness,dark_phase_fraction}   (15, reflectance =
//     DN/255; the region's interior, no-data left out)
//   gradient_{mean,rms,rel_rms}, laplacian_{rms,rel_rms}, gradient_{coherence,local_coherence,
//     radial_alignment}                                                      (8: blur, structure)
//   lbp_{r1,r2,r4}_{u0..u8,nonuniform,entropy}                   (33: rotation-invariant LBP)
//   gabor_w{4,8,16,32}_{o0,o45,o90,o135,mean,anisotropy,rel}      (28: complex Gabor energies)
//   glcm_d{1,4}_{contrast,homogeneity,energy,correlation,entropy}              (10: GLCM)
//   hog_s{2,4,8}_{d0,d15,d30,d45,d60,d75,d90,entropy}, gradient_s{2,4,8}_{rel_mean,kurtosis,
//     sparsity,coherence}        (36: gradient orientation histograms at steps of 2/4/8 px, read
//     from the dominant orientation so rotation-invariant; contrast-normalised magnitudes)
//   radial_{plane,ring,dipole}_r2, {dark,bright}_blob_{density,largest_share,elongation},
//     phase_laplacian_log_ratio                                   (10: layout; craters, dunes)
//   saturated_fraction, black_fraction, nodata_fraction, valid_fraction      (4: bad data)
//   area_px, area_fraction, elongation, orientation_deg, compactness, extent, border_fraction
//                                                                            (7: shape)
// for 151 grey features; colour images append {blue,green,red}_{mean,std,p05..p95} (21) and
// chroma_{blue,green,red,saturation} (4), for 176. Texture and gradient features leave out a
// region's pixels whose filter window would cross its boundary (or, for a thin region, its
// outer half), so a lake's shore does not make the lake look rough.
const std::vector<FeatureInfo>& FeatureCatalog(int channels);
// Just the names of FeatureCatalog(channels), in order.
const std::vector<std::string>& FeatureNames(int channels);
// Index of a name in the layout, or nullopt when the layout has no such feature.
std::optional<int> FeatureIndex(int channels, const std::string& name);

// Per-pixel region ids: 0 .. region_count-1, row-major.
struct LabelImage {
  int width = 0;
  int height = 0;
  std::vector<std::int32_t> labels;
  std::int32_t at(int x, int y) const {
    return labels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x)];
  }
};

// How much of the camera model the metadata supplied.
enum class GeolocationStatus {
  kLocated,      // intrinsics, attitude, height above ground, GPS and a frame: areas and positions
  kAreaOnly,     // no GPS fix or no frame: ground areas are known, ground positions are not
  kUnavailable,  // intrinsics, attitude or height above ground missing: neither is known
};
const char* GeolocationStatusName(GeolocationStatus status);

// Where a set of pixels lies on the ground plane (height_agl_m below the camera).
struct GroundFootprint {
  double area_m2 = 0.0;
  // Mean ground sampling distance over the pixels: sqrt(area_m2 / pixels that hit the ground).
  double mean_gsd_m = 0.0;
  // Area-weighted centroid on the ground plane (not the projection of the image centroid, which
  // perspective shifts toward the far side), in the caller's ENU frame, and as lat/lon/alt.
  std::optional<Eigen::Vector3d> centroid_enu_m;
  std::optional<GeoPoint> centroid_geo;
};

struct RegionFeatures {
  std::int32_t id = 0;  // its value in the label image
  int area_px = 0;
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();   // (x right, y down), pixel centres
  int bbox_x0 = 0, bbox_y0 = 0, bbox_x1 = 0, bbox_y1 = 0;  // inclusive pixel bounds
  std::vector<std::int32_t> neighbours;                    // ids of adjacent regions, ascending
  std::vector<double> values;                              // aligned with FeatureNames(channels)
  // Absent unless the metadata allowed it (see GeolocationStatus) and some of the region's
  // pixels look below the horizon.
  std::optional<GroundFootprint> ground;
};

struct FeatureExtractionResult {
  int channels = 0;
  std::vector<double> image_features;  // the same features over the whole frame
  std::optional<GroundFootprint> image_ground;
  std::vector<RegionFeatures> regions;  // index i has id i
  LabelImage labels;
  GeolocationStatus geolocation = GeolocationStatus::kUnavailable;
  // Why geolocation is not kLocated, naming the missing metadata field; empty when located.
  std::string geolocation_note;
};

// Holds scratch buffers reused from call to call: one extractor per thread.
class FeatureExtractor {
 public:
  // Fails with the first invalid option (FeatureExtractionOptions::Validate).
  static Result<FeatureExtractor> Create(const FeatureExtractionOptions& options = {});

  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;
  ~FeatureExtractor();

  // Segments the image, featurises every region and the whole frame, and locates them on the
  // ground. `metadata` (may be null) supplies the camera model; `frame` (may be null) is the
  // mission's ENU frame, needed to turn the GPS fix into ENU positions and back to lat/lon.
  // Errors: an image that is empty, not 1 or 3 channels, smaller than 16 x 16, or whose pixel
  // buffer does not match its size. Metadata that is missing or unusable (intrinsics for another
  // image size, a non-positive height above ground, a non-finite attitude) is not an error: the
  // features are still worth having, so the result says kUnavailable / kAreaOnly and its note
  // names the field.
  Result<FeatureExtractionResult> Extract(const Image& image, const ImageMetadata* metadata,
                                          const LocalFrame* frame);

  // Only the whole-frame features, without segmentation: the cheap path for classifying tiles.
  // Identical to Extract(...).image_features.
  Result<std::vector<double>> ExtractImageFeatures(const Image& image);

  // Only the segmentation (the labels of Extract), for visualisation and tests.
  Result<LabelImage> Segment(const Image& image);

  const FeatureExtractionOptions& options() const;

 private:
  struct Impl;
  explicit FeatureExtractor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A 3-channel BGR picture of a label image for visualisation: each region a distinct colour
// (hashed from its id, so stable across runs), region boundaries drawn in white; when `base` is
// given (same size) the colours are blended over it at `alpha`.
Image RenderLabels(const LabelImage& labels, const Image* base = nullptr, double alpha = 0.5);

}  // namespace aeroasis
