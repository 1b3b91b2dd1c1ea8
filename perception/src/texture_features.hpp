#pragma once
// Internal to feature extraction: the per-pixel maps an image's features are built from
// (intensity bands, no-data masks, gradients, LBP codes, a Gabor filter bank on a pyramid) and
// their accumulation into the named feature vector over the regions of any label map. The maps
// are computed once per image and shared by the region and whole-frame vectors, which are thus
// the same computation over different pixel sets.
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis::feature_detail {

// Gabor bank: wavelengths 4 .. 32 px of the texture image (one pyramid level each), four
// orientations of the wave vector, 0/45/90/135 degrees from the image x axis toward +y.
constexpr int kGaborScales = 4;
constexpr int kGaborOrientations = 4;
constexpr int kGaborBaseWavelengthPx = 4;
constexpr int kGaborOrientationDeg[kGaborOrientations] = {0, 45, 90, 135};
// Rotation-invariant uniform LBP (riu2) with 8 neighbours: 9 uniform codes and one for the rest.
constexpr int kLbpBins = 10;
// GLCM pixel distances.
constexpr int kGlcmDistances[2] = {1, 4};
// Structure features (radial models, blobs) are measured at the pyramid level where the
// region's bounding box is at most this many pixels on its longer side: coarse enough that they
// describe the region's layout rather than its grain, and the same for a crater seen from near
// or far.
constexpr int kStructureMaxSidePx = 128;
constexpr int kRadialBins = 6;
// Gradient orientation histograms (HOG-like) on pyramid levels 1 .. kHogLevels (gradient steps of
// 2, 4 and 8 full-resolution pixels): kHogBins bins of 180/kHogBins degrees, magnitude-weighted,
// read relative to the region's dominant orientation (so rotation-invariant) and folded about
// it, giving kHogBins / 2 + 1 shares from 0 to 90 degrees off the dominant orientation.
constexpr int kHogLevels = 3;
constexpr int kHogBins = 12;

// The catalog behind FeatureCatalog(channels), in the order Finalise writes the values.
std::vector<FeatureInfo> BuildCatalog(int channels);

struct RegionGeometry {
  int area_px = 0;
  double centroid_x = 0.0, centroid_y = 0.0;
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  std::vector<std::int32_t> neighbours;
};

class FeatureComputer {
 public:
  // Computes every per-pixel map of `image` (CV_8UC1 or CV_8UC3 BGR, continuous).
  void Prepare(const cv::Mat& image, const FeatureExtractionOptions& options);
  // Only the bands and the no-data mask (all that segmentation needs); Accumulate needs Prepare.
  void PrepareBands(const cv::Mat& image, const FeatureExtractionOptions& options);

  // CV_8U, 255 where the pixel is no-data fill; empty when the image has none.
  const cv::Mat& nodata_mask() const { return has_nodata_ ? nodata_ : empty_; }
  int feature_count() const { return feature_count_; }

  // Features of every region of `labels` (CV_32S, ids 0..region_count-1, the image's size):
  // `values` becomes region_count rows of feature_count() values, row-major; and, from the same
  // passes over the maps, those of the whole frame as one region (what AccumulateWhole gives).
  void Accumulate(const cv::Mat& labels, int region_count, std::vector<double>* values,
                  std::vector<RegionGeometry>* geometry, std::vector<double>* whole_values,
                  RegionGeometry* whole_geometry);
  // The features of the whole frame alone.
  void AccumulateWhole(std::vector<double>* values, RegionGeometry* geometry);

 private:
  // Accumulator blocks 0..region_count-1 are the regions (none without kRegions), the next one
  // the whole frame; `geometry` gets every block's.
  template <bool kRegions>
  void AccumulateImpl(const cv::Mat* labels, int region_count, std::vector<double>* values,
                      std::vector<RegionGeometry>* geometry, std::vector<double>* whole_values);
  // Nearest sample of a full-resolution map of 4-byte elements (labels, depths) at a pyramid
  // level's pixel centres.
  const cv::Mat& LevelLabels(const cv::Mat& labels, int level, cv::Mat* out) const;
  void ComputeNodata();
  void ComputeGradients();
  void ComputeLbp(const cv::Mat& grey, cv::Mat* codes) const;
  void ComputeGabor();
  // Gradient magnitudes and orientation bins on the pyramid levels of the HOG features (needs
  // the pyramid of ComputeGabor).
  void ComputeHog();
  cv::Mat LevelNodata(int level, int dilate_px) const;
  // Size of pyramid level `level` (each cv::pyrDown rounds up): ceil(size / 2^level).
  cv::Size LevelSize(int level) const {
    return {(width_ + (1 << level) - 1) >> level, (height_ + (1 << level) - 1) >> level};
  }
  void Finalise(int region, double* out) const;
  // Radial models and dark/bright blobs (texture_features_structure.cpp) into accumulator
  // blocks first..first+region_count-1, label l going to block first + l; labels == nullptr
  // means the whole frame is the one region.
  void AccumulateStructure(const cv::Mat* labels, int first, int region_count);

  FeatureExtractionOptions options_;
  int channels_ = 0;
  int band_count_ = 0;
  int feature_count_ = 0;
  int width_ = 0, height_ = 0;

  // Maps (reused between frames of the same size, so a stream of frames allocates once).
  // grey, then B, G, R for colour images; CV_8U. For grey images bands_[0] views the caller's
  // pixels, so the maps are valid only while that image lives (one Extract call).
  cv::Mat bands_[4];
  cv::Mat grey_own_;
  bool has_nodata_ = false;
  cv::Mat empty_;
  cv::Mat nodata_;  // CV_8U 255 = fill (meaningful only when has_nodata_)
  // CV_8U 255 = used for intensity / for gradient, LBP and GLCM statistics (when has_nodata_;
  // otherwise every pixel is).
  cv::Mat valid_, tex_valid_;
  cv::Mat grey_f_, grey_filled_, gx_, gy_, lap_, jxx_, jxy_, jyy_, coherence_;
  cv::Mat lbp1_;  // riu2 codes at full resolution (255 = border, unused)
  cv::Mat grey_half_, lbp2_, lbp2_valid_, grey_quarter_, lbp4_, lbp4_valid_;
  cv::Mat dark_mask_, bright_mask_, blob_labels_;
  int texture_level_ = 0;         // pyramid level of the finest Gabor scale
  std::vector<cv::Mat> pyramid_;  // grey reflectance, CV_32F, level 0 = full resolution
  cv::Mat gabor_energy_[kGaborScales][kGaborOrientations];  // 4 |response|^2, CV_32F
  cv::Mat gabor_valid_[kGaborScales];                       // CV_8U 255 = usable (when has_nodata_)
  cv::Mat tensor_[3];
  // Per HOG level: gradient magnitude (reflectance per level pixel) and orientation in bins
  // [0, kHogBins) (CV_32F), and usable pixels (CV_8U 255, when has_nodata_).
  cv::Mat hog_mag_[kHogLevels], hog_bin_[kHogLevels], hog_valid_[kHogLevels];
  // The orientation's cosine and sine (CV_64F), for the doubled-angle tensor: computed once here
  // rather than in each accumulation (regions and whole frame).
  cv::Mat hog_cos_[kHogLevels], hog_sin_[kHogLevels];
  // Each Gabor scale has its own intermediates: levels differ in size, and a buffer resized
  // every frame costs page faults comparable to the filtering itself.
  cv::Mat gabor_scratch_[kGaborScales][12];
  // The region labels at each pyramid level, and their interior depths at the levels of the
  // texture maps (level 0 views the full-resolution ones): sampled once per Accumulate.
  std::vector<cv::Mat> level_labels_, level_depth_;
  cv::Mat boundary_, depth_;  // region boundary mask and distance from it (regions only)
  cv::Mat cc_labels_, cc_stats_, cc_centroids_;

  // Accumulators, one block per region, reused between calls.
  struct Sums {
    std::int64_t count_all = 0, count_nodata = 0, count_valid = 0, count_tex = 0;
    std::int64_t count_saturated = 0, count_black = 0;
    // Sums of x, y and their products over the pixels: whole numbers, exact in 64 bits.
    std::int64_t sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
    std::int64_t perimeter_edges = 0, border_edges = 0;
    double chroma[3] = {0, 0, 0}, chroma_saturation = 0;
    double grad_abs = 0, grad_sq = 0, lap_sq = 0, jxx = 0, jxy = 0, jyy = 0, coherence = 0;
    double radial_num = 0, radial_den = 0;
    std::int64_t lbp1[kLbpBins] = {}, lbp2[kLbpBins] = {}, lbp4[kLbpBins] = {};
    // Texture inside the dark and bright phases (split at the region's Otsu threshold).
    double phase_lap_sq[2] = {0, 0};
    std::int64_t phase_count[2] = {0, 0};
    // Radial models about the centroid, per ring: sums of 1, cos, sin, their products, and the
    // intensity against each; and of a plane over the whole region.
    struct Moments {
      double n = 0, u = 0, v = 0, uu = 0, uv = 0, vv = 0, i = 0, iu = 0, iv = 0, ii = 0;
      void Add(double a, double b, double value) {
        n += 1;
        u += a;
        v += b;
        uu += a * a;
        uv += a * b;
        vv += b * b;
        i += value;
        iu += value * a;
        iv += value * b;
        ii += value * value;
      }
    };
    Moments ring[kRadialBins], plane;
    // Connected dark and bright blobs at the structure level.
    double blob_count[2] = {0, 0}, blob_area[2] = {0, 0}, blob_largest[2] = {0, 0};
    double blob_elongation[2] = {0, 0};  // area-weighted sum
    double structure_px = 0;             // valid pixels at the structure level
    double gabor[kGaborScales][kGaborOrientations] = {};
    std::int64_t gabor_count[kGaborScales] = {};
    // HOG levels: orientation histogram, magnitude moments, structure tensor sums.
    double hog[kHogLevels][kHogBins] = {};
    double hog_m1[kHogLevels] = {}, hog_m2[kHogLevels] = {}, hog_m4[kHogLevels] = {};
    double hog_jxx[kHogLevels] = {}, hog_jxy[kHogLevels] = {}, hog_jyy[kHogLevels] = {};
    std::int64_t hog_count[kHogLevels] = {};
  };
  std::vector<Sums> sums_;
  // [region][band][kind][256]; kind 0: valid pixels, 1: the others (no-data and its margin).
  std::vector<std::uint32_t> hist_;
  // Co-occurrences are counted as ordered pairs (level here, level at the partner), one matrix
  // per partner direction, so that runs of alike pixels add to different counters rather than
  // queue on one; glcm_ folds them into the symmetric matrices (whole counts, so the same).
  static constexpr int kGlcmPartners = 4;  // (d, 0), (0, d), (d, d), (-d, d)
  std::vector<std::uint32_t> glcm_pairs_;  // [region][distance][partner][levels][levels]
  std::vector<std::uint32_t> glcm_;        // [region][distance][levels][levels]
  std::vector<std::uint8_t> glcm_lut_;     // [region][256] quantised level of each grey value
  std::vector<int> otsu_;                  // [region] dark phase is grey <= this, DN
  std::vector<double> centroid_x_, centroid_y_;
  // The co-occurrence pass's ring of quantised rows: by the whole frame's table, by each
  // pixel's own block's.
  std::vector<std::uint8_t> glcm_levels_whole_, glcm_levels_block_;
  int structure_level_whole_ = 0;  // structure level of the whole frame (the deepest needed)
  std::vector<std::uint64_t> adjacency_;
};

}  // namespace aeroasis::feature_detail
