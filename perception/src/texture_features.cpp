#include "texture_features.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <string>
#include <type_traits>

#include "aeroasis/core/pose.hpp"
#include "chamfer_distance.hpp"

namespace aeroasis::feature_detail {

namespace {

constexpr double kInv255 = 1.0 / 255.0;
// A region's intensity spread never counts as less than one grey level, so contrast-normalised
// features of a perfectly flat region stay finite and small instead of dividing by zero.
constexpr double kMinStd = 1.0 / 255.0;
// Robust spread floor for the tail fractions, grey levels: JPEG and sensor noise alone spread a
// flat area by about this much.
constexpr double kMinTailScaleDn = 2.0;
constexpr double kTailSigmas = 3.0;
// Width of a region's rim left out of its brightness statistics, pixels.
constexpr float kRimPx = 2.0F;
// Local structure tensor window for gradient_local_coherence, pixels.
constexpr int kTensorWindowPx = 7;
// Widest footprint of the full-resolution operators (GLCM at distance 4), for the no-data margin.
constexpr int kFullResReachPx = 4;
// Pixels of a pyramid level this close to fill are left out of the Gabor statistics; the fill is
// replaced by the valid mean first, so only a little of the step leaks past this.
constexpr int kFilledMarginPx = 2;

const char* const kBandNames[4] = {"grey", "blue", "green", "red"};

int BandCount(int channels) { return channels == 3 ? 4 : 1; }

// riu2 code of each 8-bit LBP pattern: the number of set bits when the circular pattern has at
// most two 0/1 transitions, otherwise 9.
std::array<std::uint8_t, 256> MakeRiu2Lut() {
  std::array<std::uint8_t, 256> lut{};
  for (int code = 0; code < 256; ++code) {
    int transitions = 0, ones = 0;
    for (int i = 0; i < 8; ++i) {
      const int bit = (code >> i) & 1;
      const int next = (code >> ((i + 1) % 8)) & 1;
      transitions += bit != next;
      ones += bit;
    }
    lut[code] = static_cast<std::uint8_t>(transitions <= 2 ? ones : 9);
  }
  return lut;
}

struct HistogramStats {
  double n = 0, mean = 0, std = 0, skewness = 0, kurtosis = 0;
  int p[5] = {0, 0, 0, 0, 0};  // 5th, 25th, 50th, 75th, 95th percentiles, DN
};

constexpr double kPercentiles[5] = {0.05, 0.25, 0.50, 0.75, 0.95};

// The smallest value whose cumulative count reaches q of the total.
int Percentile(const std::uint32_t* h, double total, double q) {
  const double target = std::max(1.0, q * total);
  double cumulative = 0;
  for (int v = 0; v < 256; ++v) {
    cumulative += h[v];
    if (cumulative >= target) return v;
  }
  return 255;
}

HistogramStats Describe(const std::uint32_t* h) {
  HistogramStats s;
  double s1 = 0, s2 = 0;
  for (int v = 0; v < 256; ++v) {
    s.n += h[v];
    s1 += static_cast<double>(h[v]) * v;
  }
  if (s.n == 0) return s;
  s.mean = s1 / s.n;
  double m3 = 0, m4 = 0;
  for (int v = 0; v < 256; ++v) {
    if (h[v] == 0) continue;
    const double d = v - s.mean;
    const double d2 = d * d;
    s2 += h[v] * d2;
    m3 += h[v] * d2 * d;
    m4 += h[v] * d2 * d2;
  }
  const double var = s2 / s.n;
  s.std = std::sqrt(var);
  const double var_floor = std::max(var, 1.0);  // one grey level: see kMinStd
  s.skewness = m3 / s.n / std::pow(var_floor, 1.5);
  s.kurtosis = m4 / s.n / (var_floor * var_floor) - 3.0;
  for (int i = 0; i < 5; ++i) s.p[i] = Percentile(h, s.n, kPercentiles[i]);
  return s;
}

// Otsu's criterion at its best threshold: the share of the variance explained by splitting the
// histogram in two, in [0, 1]; near 1 for two well separated modes.
double Bimodality(const std::uint32_t* h, const HistogramStats& s) {
  if (s.n == 0 || s.std <= 0) return 0.0;
  double w0 = 0, sum0 = 0, best = 0;
  const double total_sum = s.mean * s.n;
  for (int t = 0; t < 255; ++t) {
    w0 += h[t];
    sum0 += static_cast<double>(h[t]) * t;
    const double w1 = s.n - w0;
    if (w0 == 0 || w1 == 0) continue;
    const double m0 = sum0 / w0, m1 = (total_sum - sum0) / w1;
    best = std::max(best, w0 * w1 * (m0 - m1) * (m0 - m1) / (s.n * s.n));
  }
  return std::min(1.0, best / (s.std * s.std));
}

// Residual sum of squares of the least-squares fit value ~ a + b u + c v from the moments
// (n, sums of u, v, their products, and of the value against each).
template <class M>
double ResidualOfLinearFit(const M& m) {
  Eigen::Matrix3d normal;
  normal << m.n, m.u, m.v, m.u, m.uu, m.uv, m.v, m.uv, m.vv;
  const Eigen::Vector3d rhs(m.i, m.iu, m.iv);
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(normal);
  if (m.n < 6 || ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
    return m.n > 0 ? m.ii - m.i * m.i / m.n : 0.0;  // degenerate: the mean alone
  }
  const Eigen::Vector3d beta = ldlt.solve(rhs);
  return std::max(0.0, m.ii - beta.dot(rhs));
}

// Otsu's threshold: the grey level t maximising the between-class variance of v <= t and v > t.
int OtsuThreshold(const std::uint32_t* h) {
  double n = 0, total_sum = 0;
  for (int v = 0; v < 256; ++v) {
    n += h[v];
    total_sum += static_cast<double>(h[v]) * v;
  }
  double w0 = 0, sum0 = 0, best = -1;
  int best_t = 127;
  for (int t = 0; t < 255; ++t) {
    w0 += h[t];
    sum0 += static_cast<double>(h[t]) * t;
    const double w1 = n - w0;
    if (w0 == 0 || w1 == 0) continue;
    const double m0 = sum0 / w0, m1 = (total_sum - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      best_t = t;
    }
  }
  return best_t;
}

double EntropyBits(const double* p, int n) {
  double e = 0;
  for (int i = 0; i < n; ++i) {
    if (p[i] > 0) e -= p[i] * std::log2(p[i]);
  }
  return e;
}

struct GlcmStats {
  double contrast = 0, homogeneity = 1, energy = 1, correlation = 1, entropy = 0;
};

// Haralick-style statistics of a symmetric co-occurrence count matrix (levels x levels).
// Correlation of a constant region is 1 (scikit-image's convention: perfectly predictable).
GlcmStats DescribeGlcm(const std::uint32_t* counts, int levels) {
  GlcmStats g;
  double total = 0;
  for (int i = 0; i < levels * levels; ++i) total += counts[i];
  if (total == 0) return g;
  double mean = 0;
  for (int i = 0; i < levels; ++i) {
    for (int j = 0; j < levels; ++j) mean += i * (counts[i * levels + j] / total);
  }
  double var = 0, contrast = 0, homogeneity = 0, asm_sum = 0, cov = 0, entropy = 0;
  for (int i = 0; i < levels; ++i) {
    for (int j = 0; j < levels; ++j) {
      const double p = counts[i * levels + j] / total;
      if (p == 0) continue;
      const double d = i - j;
      contrast += d * d * p;
      homogeneity += p / (1.0 + d * d);
      asm_sum += p * p;
      var += (i - mean) * (i - mean) * p;
      cov += (i - mean) * (j - mean) * p;
      entropy -= p * std::log2(p);
    }
  }
  g.contrast = contrast / ((levels - 1.0) * (levels - 1.0));
  g.homogeneity = homogeneity;
  g.energy = std::sqrt(asm_sum);
  g.correlation = var > 1e-12 ? cov / var : 1.0;
  g.entropy = entropy;
  return g;
}

// One-dimensional Gabor factors of a wave vector component k (rad/px) under a normalised
// Gaussian of width sigma: even (cos) and odd (sin) parts, as row (1 x n) or column (n x 1).
void GaborFactors(double sigma, int radius, double k, bool column, cv::Mat* even, cv::Mat* odd) {
  const int n = 2 * radius + 1;
  even->create(column ? n : 1, column ? 1 : n, CV_32F);
  odd->create(column ? n : 1, column ? 1 : n, CV_32F);
  double norm = 0;
  for (int i = -radius; i <= radius; ++i) norm += std::exp(-0.5 * i * i / (sigma * sigma));
  for (int i = -radius; i <= radius; ++i) {
    const double g = std::exp(-0.5 * i * i / (sigma * sigma)) / norm;
    even->at<float>(i + radius) = static_cast<float>(g * std::cos(k * i));
    odd->at<float>(i + radius) = static_cast<float>(g * std::sin(k * i));
  }
}

void Correlate(const cv::Mat& src, cv::Mat* dst, const cv::Mat& kernel) {
  cv::filter2D(src, *dst, CV_32F, kernel, cv::Point(-1, -1), 0.0, cv::BORDER_REFLECT_101);
}

}  // namespace

std::vector<FeatureInfo> BuildCatalog(int channels) {
  assert(channels == 1 || channels == 3);
  std::vector<FeatureInfo> c;
  auto add = [&c](FeatureGroup g, std::string name, std::string unit, std::string description) {
    c.push_back({std::move(name), g, std::move(unit), std::move(description)});
  };
  auto band_stats = [&add](const std::string& band) {
    const std::string over = " of band " + band + " over the valid (not no-data) pixels";
    add(FeatureGroup::kIntensity, band + "_mean", "reflectance", "mean" + over);
    add(FeatureGroup::kIntensity, band + "_std", "reflectance", "standard deviation" + over);
    for (const char* p : {"05", "25", "50", "75", "95"}) {
      add(FeatureGroup::kIntensity, band + "_p" + p, "reflectance",
          std::string(p) + "th percentile" + over);
    }
  };
  band_stats("grey");
  add(FeatureGroup::kIntensity, "grey_skewness", "ratio", "skewness of the grey histogram");
  add(FeatureGroup::kIntensity, "grey_kurtosis", "ratio", "excess kurtosis of the grey histogram");
  add(FeatureGroup::kIntensity, "grey_bimodality", "fraction",
      "share of the grey variance explained by the best two-class (Otsu) split; near 1 for two "
      "separated modes");
  add(FeatureGroup::kIntensity, "grey_dark_tail_fraction", "fraction",
      "pixels darker than the median by over 3 robust (MAD) standard deviations");
  add(FeatureGroup::kIntensity, "grey_bright_tail_fraction", "fraction",
      "pixels brighter than the median by over 3 robust (MAD) standard deviations");
  add(FeatureGroup::kIntensity, "grey_entropy", "bits", "entropy of the 256-level grey histogram");
  add(FeatureGroup::kIntensity, "grey_quantile_skewness", "ratio",
      "(p95 + p05 - 2 p50) / (p95 - p05): negative when a dark minority sits on a bright majority "
      "(dark dunes on bright ground), independent of the stretch");
  add(FeatureGroup::kIntensity, "grey_dark_phase_fraction", "fraction",
      "share of pixels at or below the Otsu threshold (the dark phase)");

  add(FeatureGroup::kGradient, "gradient_mean", "reflectance/px",
      "mean grey gradient magnitude (Sobel)");
  add(FeatureGroup::kGradient, "gradient_rms", "reflectance/px",
      "root mean square grey gradient magnitude: falls with blur");
  add(FeatureGroup::kGradient, "gradient_rel_rms", "1/px",
      "gradient_rms / grey_std: sharpness independent of contrast");
  add(FeatureGroup::kGradient, "laplacian_rms", "reflectance/px^2",
      "root mean square of the 4-neighbour Laplacian: the classic focus measure");
  add(FeatureGroup::kGradient, "laplacian_rel_rms", "1/px^2", "laplacian_rms / grey_std");
  add(FeatureGroup::kGradient, "gradient_coherence", "fraction",
      "anisotropy of the structure tensor summed over the pixels: 1 when all edges share one "
      "orientation");
  add(FeatureGroup::kGradient, "gradient_local_coherence", "fraction",
      "mean anisotropy of the structure tensor in 7x7 windows: oriented texture (ripples, "
      "streaks) even when the orientation varies");
  add(FeatureGroup::kGradient, "gradient_radial_alignment", "ratio",
      "2 <cos^2> - 1 of the angle between gradients and the direction from the centroid, "
      "weighted by |gradient|^2: +1 radial (craters, mounds), -1 tangential, 0 isotropic");

  for (const char* radius : {"r1", "r2", "r4"}) {
    const std::string prefix = std::string("lbp_") + radius;
    const std::string where = radius[1] == '1'   ? "at full resolution"
                              : radius[1] == '2' ? "at half resolution"
                                                 : "at quarter resolution";
    for (int u = 0; u <= 8; ++u) {
      add(FeatureGroup::kTexture, prefix + "_u" + std::to_string(u), "fraction",
          "share of uniform LBP patterns with " + std::to_string(u) + " brighter neighbours, " +
              where);
    }
    add(FeatureGroup::kTexture, prefix + "_nonuniform", "fraction",
        "share of non-uniform LBP patterns " + where);
    add(FeatureGroup::kTexture, prefix + "_entropy", "bits",
        "entropy of the 10-bin rotation-invariant uniform LBP histogram " + where);
  }
  for (int s = 0; s < kGaborScales; ++s) {
    const std::string w = std::to_string(kGaborBaseWavelengthPx << s);
    const std::string prefix = "gabor_w" + w;
    for (const int o : kGaborOrientationDeg) {
      add(FeatureGroup::kTexture, prefix + "_o" + std::to_string(o), "reflectance",
          "RMS amplitude of the complex Gabor response at wavelength " + w +
              " px of the texture image, wave vector " + std::to_string(o) +
              " deg from the image x axis toward +y (a grating of amplitude A gives A)");
    }
    add(FeatureGroup::kTexture, prefix + "_mean", "reflectance",
        "RMS Gabor amplitude over the four orientations at wavelength " + w + " px");
    add(FeatureGroup::kTexture, prefix + "_anisotropy", "fraction",
        "(max - min) / (max + min) of the four orientation energies at wavelength " + w +
            " px: rotation-invariant orientedness");
    add(FeatureGroup::kTexture, prefix + "_rel", "ratio",
        prefix + "_mean / grey_std: the share of contrast at this scale");
  }
  for (const int d : kGlcmDistances) {
    const std::string prefix = "glcm_d" + std::to_string(d);
    const std::string of = " of the grey co-occurrence matrix at distance " + std::to_string(d) +
                           " px, pooled over 4 directions, levels spanning the region's "
                           "2nd-98th percentiles";
    add(FeatureGroup::kTexture, prefix + "_contrast", "fraction",
        "contrast (normalised to [0, 1])" + of);
    add(FeatureGroup::kTexture, prefix + "_homogeneity", "fraction", "homogeneity" + of);
    add(FeatureGroup::kTexture, prefix + "_energy", "fraction", "energy (sqrt of ASM)" + of);
    add(FeatureGroup::kTexture, prefix + "_correlation", "ratio", "correlation" + of);
    add(FeatureGroup::kTexture, prefix + "_entropy", "bits", "entropy" + of);
  }

  for (int h = 0; h < kHogLevels; ++h) {
    const std::string step = std::to_string(2 << h);
    const std::string at = " of the gradients at a step of " + step + " px (pyramid level " +
                           std::to_string(h + 1) + ")";
    for (int k = 0; k <= kHogBins / 2; ++k) {
      const std::string deg = std::to_string(k * 180 / kHogBins);
      add(FeatureGroup::kGradient, "hog_s" + step + "_d" + deg, "fraction",
          "share of the gradient magnitude" + at + " oriented " + deg +
              " deg from the region's dominant orientation (" + std::to_string(180 / kHogBins) +
              " deg bins, both sides averaged): rotation-invariant orientation structure");
    }
    add(FeatureGroup::kGradient, "hog_s" + step + "_entropy", "nats",
        "entropy of the " + std::to_string(kHogBins) + "-bin orientation histogram" + at + " (ln " +
            std::to_string(kHogBins) + " when isotropic)");
    add(FeatureGroup::kGradient, "gradient_s" + step + "_rel_mean", "ratio",
        "mean gradient magnitude" + at + ", over the region's grey p95 - p05 spread");
    add(FeatureGroup::kGradient, "gradient_s" + step + "_kurtosis", "ratio",
        "E[m^4] / E[m^2]^2 of the gradient magnitude m" + at +
            ": high for sharp outlines on smooth ground");
    add(FeatureGroup::kGradient, "gradient_s" + step + "_sparsity", "ratio",
        "ln(mean / RMS) of the gradient magnitude" + at + ": more negative for sparser edges");
    add(FeatureGroup::kGradient, "gradient_s" + step + "_coherence", "fraction",
        "coherence of the region's summed structure tensor" + at + ": 1 for one orientation");
  }

  const std::string at_level = " (at the pyramid level where the region spans at most " +
                               std::to_string(kStructureMaxSidePx) + " px)";
  add(FeatureGroup::kStructure, "radial_plane_r2", "fraction",
      "share of the grey variance explained by a plane (a brightness ramp)" + at_level);
  add(FeatureGroup::kStructure, "radial_ring_r2", "fraction",
      "share of the grey variance explained by the distance from the centroid alone, in " +
          std::to_string(kRadialBins) + " rings (concentric structure)" + at_level);
  add(FeatureGroup::kStructure, "radial_dipole_r2", "fraction",
      "share explained per ring by a + b cos(angle) + c sin(angle): concentric structure lit "
      "from one side, as a crater's walls are" +
          at_level);
  for (const char* phase : {"dark", "bright"}) {
    const std::string p = phase;
    const std::string what = " connected " + p + "-phase blobs (split at the Otsu threshold)";
    add(FeatureGroup::kStructure, p + "_blob_density", "1/kpx",
        "number of" + what + " of 4 px or more per 1000 px" + at_level);
    add(FeatureGroup::kStructure, p + "_blob_largest_share", "fraction",
        "largest of the" + what + " of 4 px or more, as a share of their total area" + at_level);
    add(FeatureGroup::kStructure, p + "_blob_elongation", "fraction",
        "area-weighted mean elongation of the" + what + at_level);
  }
  add(FeatureGroup::kStructure, "phase_laplacian_log_ratio", "ratio",
      "ln of the RMS Laplacian in the dark phase over that in the bright phase: negative for "
      "smooth dark bodies on grainy ground (dark dunes), positive for dark speckle");

  add(FeatureGroup::kDataQuality, "saturated_fraction", "fraction",
      "pixels with any band at or above the saturation level");
  add(FeatureGroup::kDataQuality, "black_fraction", "fraction",
      "pixels with every band at or below the black level");
  add(FeatureGroup::kDataQuality, "nodata_fraction", "fraction",
      "pixels in connected areas of pure black or white fill (map-projection borders, dropped "
      "lines)");
  add(FeatureGroup::kDataQuality, "valid_fraction", "fraction",
      "pixels used for the brightness statistics: neither no-data nor next to it, nor (for a "
      "region) on its outer rim");

  add(FeatureGroup::kShape, "area_px", "px", "pixel count");
  add(FeatureGroup::kShape, "area_fraction", "fraction", "share of the frame");
  add(FeatureGroup::kShape, "elongation", "fraction",
      "1 - minor/major axis ratio of the second moments: 0 round, toward 1 long");
  add(FeatureGroup::kShape, "orientation_deg", "deg",
      "major axis angle in [0, 180) from the image x axis toward +y");
  add(FeatureGroup::kShape, "compactness", "ratio",
      "64 area / (pi edges^2) with edges the pixel-edge perimeter: 1 for a digital disc, 4/pi for "
      "an axis-aligned square, toward 0 for thin or ragged shapes");
  add(FeatureGroup::kShape, "extent", "fraction", "area / bounding box area");
  add(FeatureGroup::kShape, "border_fraction", "fraction",
      "share of the perimeter on the image border (shape cut off by the frame)");

  if (channels == 3) {
    for (int b = 1; b < 4; ++b) band_stats(kBandNames[b]);
    for (int b = 1; b < 4; ++b) {
      add(FeatureGroup::kColour, std::string("chroma_") + kBandNames[b], "fraction",
          std::string("mean ") + kBandNames[b] + " / (blue + green + red)");
    }
    add(FeatureGroup::kColour, "chroma_saturation", "fraction",
        "mean (max - min) / max over the bands (HSV saturation)");
  }
  return c;
}

void FeatureComputer::Prepare(const cv::Mat& image, const FeatureExtractionOptions& options) {
  PrepareBands(image, options);
  ComputeGradients();
  ComputeLbp(bands_[0], &lbp1_);
  cv::pyrDown(bands_[0], grey_half_);
  ComputeLbp(grey_half_, &lbp2_);
  cv::pyrDown(grey_half_, grey_quarter_);
  ComputeLbp(grey_quarter_, &lbp4_);
  if (has_nodata_) {
    cv::bitwise_not(LevelNodata(1, (options_.nodata_margin_px + 1) / 2 + 1), lbp2_valid_);
    cv::bitwise_not(LevelNodata(2, (options_.nodata_margin_px + 3) / 4 + 1), lbp4_valid_);
  }
  ComputeGabor();
  ComputeHog();
}

void FeatureComputer::ComputeHog() {
  for (int h = 0; h < kHogLevels; ++h) {
    const int level = h + 1;
    assert(static_cast<std::size_t>(level) < pyramid_.size());
    const cv::Mat& img = pyramid_[static_cast<std::size_t>(level)];
    hog_mag_[h].create(img.size(), CV_32F);
    hog_bin_[h].create(img.size(), CV_32F);
    hog_cos_[h].create(img.size(), CV_64F);
    hog_sin_[h].create(img.size(), CV_64F);
    const int w = img.cols, hh = img.rows;
    for (int y = 0; y < hh; ++y) {
      const float* up = img.ptr<float>(std::max(0, y - 1));
      const float* row = img.ptr<float>(y);
      const float* down = img.ptr<float>(std::min(hh - 1, y + 1));
      float* mag = hog_mag_[h].ptr<float>(y);
      float* bin = hog_bin_[h].ptr<float>(y);
      double* cos_t = hog_cos_[h].ptr<double>(y);
      double* sin_t = hog_sin_[h].ptr<double>(y);
      for (int x = 0; x < w; ++x) {
        const float gx = 0.5F * (row[std::min(w - 1, x + 1)] - row[std::max(0, x - 1)]);
        const float gy = 0.5F * (down[x] - up[x]);
        mag[x] = std::sqrt(gx * gx + gy * gy);
        // Orientation modulo 180 degrees, in bins.
        float a = std::atan2(gy, gx);
        if (a < 0) a += static_cast<float>(M_PI);
        float b = a * static_cast<float>(kHogBins / M_PI);
        if (b >= kHogBins) b -= kHogBins;
        bin[x] = b;
        const double t = b * (M_PI / kHogBins);
        cos_t[x] = std::cos(t);
        sin_t[x] = std::sin(t);
      }
    }
    if (has_nodata_) cv::bitwise_not(LevelNodata(level, kFilledMarginPx), hog_valid_[h]);
  }
}

void FeatureComputer::PrepareBands(const cv::Mat& image, const FeatureExtractionOptions& options) {
  assert(image.type() == CV_8UC1 || image.type() == CV_8UC3);
  assert(image.isContinuous());
  options_ = options;
  channels_ = image.channels();
  band_count_ = BandCount(channels_);
  feature_count_ = static_cast<int>(FeatureCatalog(channels_).size());
  width_ = image.cols;
  height_ = image.rows;
  // bands_[0] views the caller's pixels for grey images; colour images convert into a buffer
  // of our own, never into whatever bands_[0] viewed last time.
  if (channels_ == 1) {
    bands_[0] = image;
  } else {
    cv::cvtColor(image, grey_own_, cv::COLOR_BGR2GRAY);
    bands_[0] = grey_own_;
    cv::Mat split[3] = {bands_[1], bands_[2], bands_[3]};
    cv::split(image, split);
    for (int b = 0; b < 3; ++b) bands_[b + 1] = split[b];
  }
  ComputeNodata();
}

void FeatureComputer::ComputeNodata() {
  nodata_.create(height_, width_, CV_8U);
  const int black = options_.nodata_black_max;
  const int white = options_.nodata_white_min;
  int candidates = 0;
  for (int y = 0; y < height_; ++y) {
    std::uint8_t* out = nodata_.ptr<std::uint8_t>(y);
    if (channels_ == 1) {
      const std::uint8_t* g = bands_[0].ptr<std::uint8_t>(y);
      for (int x = 0; x < width_; ++x) {
        const bool fill = g[x] <= black || g[x] >= white;
        out[x] = fill ? 255 : 0;
        candidates += fill;
      }
    } else {
      const std::uint8_t* b = bands_[1].ptr<std::uint8_t>(y);
      const std::uint8_t* g = bands_[2].ptr<std::uint8_t>(y);
      const std::uint8_t* r = bands_[3].ptr<std::uint8_t>(y);
      // Byte-wide operations only, so the loop vectorises.
      int row_candidates = 0;
      for (int x = 0; x < width_; ++x) {
        const std::uint8_t hi = std::max(std::max(b[x], g[x]), r[x]);
        const std::uint8_t lo = std::min(std::min(b[x], g[x]), r[x]);
        const bool fill = hi <= black || lo >= white;
        out[x] = fill ? 255 : 0;
        row_candidates += fill;
      }
      candidates += row_candidates;
    }
  }
  has_nodata_ = candidates >= options_.nodata_min_area_px;
  if (!has_nodata_) return;
  // Only sizeable connected areas are fill: isolated black or white pixels are real (shadows,
  // specular glints) and belong to the terrain statistics.
  const int count =
      cv::connectedComponentsWithStats(nodata_, cc_labels_, cc_stats_, cc_centroids_, 8, CV_32S);
  std::vector<std::uint8_t> keep(static_cast<std::size_t>(count), 0);
  bool any = false;
  for (int i = 1; i < count; ++i) {
    keep[i] = cc_stats_.at<int>(i, cv::CC_STAT_AREA) >= options_.nodata_min_area_px ? 255 : 0;
    any = any || keep[i] != 0;
  }
  has_nodata_ = any;
  if (!has_nodata_) return;
  for (int y = 0; y < height_; ++y) {
    const std::int32_t* cc = cc_labels_.ptr<std::int32_t>(y);
    std::uint8_t* out = nodata_.ptr<std::uint8_t>(y);
    for (int x = 0; x < width_; ++x) out[x] = keep[cc[x]];
  }
  const int margin = options_.nodata_margin_px;
  cv::dilate(nodata_, valid_,
             cv::getStructuringElement(cv::MORPH_RECT, {2 * margin + 1, 2 * margin + 1}));
  cv::bitwise_not(valid_, valid_);
  const int reach = margin + kFullResReachPx;
  cv::dilate(nodata_, tex_valid_,
             cv::getStructuringElement(cv::MORPH_RECT, {2 * reach + 1, 2 * reach + 1}));
  cv::bitwise_not(tex_valid_, tex_valid_);
}

cv::Mat FeatureComputer::LevelNodata(int level, int dilate_px) const {
  assert(has_nodata_);
  const cv::Size size = LevelSize(level);
  cv::Mat out(size, CV_8U, cv::Scalar(0));
  // A coarse pixel is affected when any full-resolution pixel of its block is fill.
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* in = nodata_.ptr<std::uint8_t>(y);
    const int ly = std::min(size.height - 1, y >> level);
    std::uint8_t* o = out.ptr<std::uint8_t>(ly);
    for (int x = 0; x < width_; ++x) {
      if (in[x]) o[std::min(size.width - 1, x >> level)] = 255;
    }
  }
  if (dilate_px > 0) {
    cv::dilate(out, out,
               cv::getStructuringElement(cv::MORPH_RECT, {2 * dilate_px + 1, 2 * dilate_px + 1}));
  }
  return out;
}

void FeatureComputer::ComputeGradients() {
  bands_[0].convertTo(grey_f_, CV_32F, kInv255);
  // Sobel's 3x3 kernel sums to 8 times the central difference per pixel.
  cv::Sobel(grey_f_, gx_, CV_32F, 1, 0, 3, 1.0 / 8.0, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(grey_f_, gy_, CV_32F, 0, 1, 3, 1.0 / 8.0, 0.0, cv::BORDER_REPLICATE);
  cv::Laplacian(grey_f_, lap_, CV_32F, 1, 1.0, 0.0, cv::BORDER_REPLICATE);
  // The structure tensor's products in one pass (the same float products cv::multiply gives).
  for (cv::Mat& t : tensor_) t.create(height_, width_, CV_32F);
  for (int y = 0; y < height_; ++y) {
    const float* a = gx_.ptr<float>(y);
    const float* b = gy_.ptr<float>(y);
    float* xx = tensor_[0].ptr<float>(y);
    float* xy = tensor_[1].ptr<float>(y);
    float* yy = tensor_[2].ptr<float>(y);
    for (int x = 0; x < width_; ++x) {
      xx[x] = a[x] * a[x];
      xy[x] = a[x] * b[x];
      yy[x] = b[x] * b[x];
    }
  }
  const cv::Size window(kTensorWindowPx, kTensorWindowPx);
  cv::boxFilter(tensor_[0], jxx_, CV_32F, window, {-1, -1}, true, cv::BORDER_REPLICATE);
  cv::boxFilter(tensor_[1], jxy_, CV_32F, window, {-1, -1}, true, cv::BORDER_REPLICATE);
  cv::boxFilter(tensor_[2], jyy_, CV_32F, window, {-1, -1}, true, cv::BORDER_REPLICATE);
  coherence_.create(height_, width_, CV_32F);
  for (int y = 0; y < height_; ++y) {
    const float* a = jxx_.ptr<float>(y);
    const float* b = jxy_.ptr<float>(y);
    const float* c = jyy_.ptr<float>(y);
    float* out = coherence_.ptr<float>(y);
    for (int x = 0; x < width_; ++x) {
      const float diff = a[x] - c[x];
      // The floor keeps flat, noise-free areas at 0 instead of 0/0.
      out[x] = std::sqrt(diff * diff + 4.0F * b[x] * b[x]) / (a[x] + c[x] + 1e-10F);
    }
  }
}

void FeatureComputer::ComputeLbp(const cv::Mat& grey, cv::Mat* codes) const {
  static const std::array<std::uint8_t, 256> kLut = MakeRiu2Lut();
  codes->create(grey.size(), CV_8U);
  codes->setTo(255);  // border pixels have no full neighbourhood
  const int w = grey.cols;
  for (int y = 1; y + 1 < grey.rows; ++y) {
    const std::uint8_t* up = grey.ptr<std::uint8_t>(y - 1);
    const std::uint8_t* mid = grey.ptr<std::uint8_t>(y);
    const std::uint8_t* down = grey.ptr<std::uint8_t>(y + 1);
    std::uint8_t* out = codes->ptr<std::uint8_t>(y);
    // The codes first, in a loop the compiler vectorises, then their classes through the table.
    for (int x = 1; x + 1 < w; ++x) {
      const std::uint8_t c = mid[x];
      // Neighbours in circular order, so transitions count around the ring.
      out[x] = static_cast<std::uint8_t>((up[x - 1] >= c) | (up[x] >= c) << 1 |
                                         (up[x + 1] >= c) << 2 | (mid[x + 1] >= c) << 3 |
                                         (down[x + 1] >= c) << 4 | (down[x] >= c) << 5 |
                                         (down[x - 1] >= c) << 6 | (mid[x - 1] >= c) << 7);
    }
    for (int x = 1; x + 1 < w; ++x) out[x] = kLut[out[x]];
  }
}

void FeatureComputer::ComputeGabor() {
  texture_level_ = 0;
  for (int side = std::max(width_, height_); side > options_.texture_max_side_px;
       side = (side + 1) / 2) {
    ++texture_level_;
  }
  structure_level_whole_ = 0;
  for (int side = std::max(width_, height_); side > kStructureMaxSidePx; side = (side + 1) / 2) {
    ++structure_level_whole_;
  }
  const int levels = std::max(texture_level_ + kGaborScales, structure_level_whole_ + 1);
  pyramid_.resize(static_cast<std::size_t>(levels));
  if (has_nodata_) {
    // Fill is replaced by the mean of the valid pixels before filtering: a black border is the
    // strongest edge in the frame and would otherwise ring through every Gabor scale and
    // pyramid level far beyond the few pixels excluded around it.
    grey_f_.copyTo(grey_filled_);
    const cv::Scalar mean = cv::mean(grey_f_, valid_);
    grey_filled_.setTo(mean, nodata_);
    pyramid_[0] = grey_filled_;
  } else {
    pyramid_[0] = grey_f_;
  }
  for (int l = 1; l < levels; ++l) cv::pyrDown(pyramid_[l - 1], pyramid_[l]);

  // One wavelength in pixels of each level; the levels give the octave steps.
  const double lambda = kGaborBaseWavelengthPx;
  const double sigma = options_.gabor_sigma_per_wavelength * lambda;
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  const double k = 2.0 * kPi / lambda;
  const double kd = k / std::sqrt(2.0);
  cv::Mat row_c0, row_s0, row_cd, row_sd, col_c0, col_s0, col_cd, col_sd;
  GaborFactors(sigma, radius, k, false, &row_c0, &row_s0);
  GaborFactors(sigma, radius, kd, false, &row_cd, &row_sd);
  GaborFactors(sigma, radius, k, true, &col_c0, &col_s0);
  GaborFactors(sigma, radius, kd, true, &col_cd, &col_sd);
  cv::Mat row_g, row_unused, col_g, col_unused;
  GaborFactors(sigma, radius, 0.0, false, &row_g, &row_unused);
  GaborFactors(sigma, radius, 0.0, true, &col_g, &col_unused);
  // The even part of a complex Gabor leaks a little DC (exp(-(k sigma)^2 / 2) of the mean);
  // subtracting that share of the Gaussian blur makes the bank exactly zero-mean, so a flat
  // bright region reads as textureless rather than as faint texture.
  const double dc_axis = cv::sum(row_c0)[0];  // theta 0: cos row x Gaussian column
  const double dc_diag = cv::sum(row_cd)[0] * cv::sum(col_cd)[0];  // 45 and 135 degrees

  for (int s = 0; s < kGaborScales; ++s) {
    const cv::Mat& img = pyramid_[texture_level_ + s];
    cv::Mat* t = gabor_scratch_[s];
    // Separable complex filtering: rows first (shared between 45 and 135 degrees, whose row
    // factors differ only in the sign of the odd part), then columns.
    Correlate(img, &t[0], row_c0);
    Correlate(img, &t[1], row_s0);
    Correlate(img, &t[2], row_cd);
    Correlate(img, &t[3], row_sd);
    Correlate(img, &t[4], row_g);
    Correlate(t[0], &t[5], col_g);    // theta 0 real (before DC)
    Correlate(t[1], &t[6], col_g);    // theta 0 imaginary
    Correlate(t[4], &t[7], col_c0);   // theta 90 real (before DC)
    Correlate(t[4], &t[8], col_s0);   // theta 90 imaginary
    Correlate(t[4], &t[9], col_g);    // Gaussian blur, for the DC correction
    Correlate(t[2], &t[10], col_cd);  // A = cos-row x cos-column
    Correlate(t[3], &t[11], col_sd);  // B = sin-row x sin-column
    Correlate(t[2], &t[0], col_sd);   // C = cos-row x sin-column
    Correlate(t[3], &t[1], col_cd);   // D = sin-row x cos-column
    for (cv::Mat& e : gabor_energy_[s]) e.create(img.size(), CV_32F);
    const auto dc0 = static_cast<float>(dc_axis);
    const auto dcd = static_cast<float>(dc_diag);
    // Each cv::pyrDown ([1 4 6 4 1] / 16) attenuates the tuned frequency a little; undoing that
    // keeps the promise that a grating of amplitude A reads A at every scale. Factor 4: a
    // grating A cos(k.x) gives a complex response of amplitude A / 2.
    const int level = texture_level_ + s;
    double gain = 1.0;
    for (int m = 1; m <= level; ++m) {
      const double f = 1.0 / (lambda * std::ldexp(1.0, level - m + 1));  // cycles per pixel
      gain *= (6.0 + 8.0 * std::cos(2.0 * kPi * f) + 2.0 * std::cos(4.0 * kPi * f)) / 16.0;
    }
    const auto scale = static_cast<float>(4.0 / (gain * gain));
    for (int y = 0; y < img.rows; ++y) {
      const float* re0 = t[5].ptr<float>(y);
      const float* im0 = t[6].ptr<float>(y);
      const float* re90 = t[7].ptr<float>(y);
      const float* im90 = t[8].ptr<float>(y);
      const float* blur = t[9].ptr<float>(y);
      const float* a = t[10].ptr<float>(y);
      const float* b = t[11].ptr<float>(y);
      const float* c = t[0].ptr<float>(y);
      const float* d = t[1].ptr<float>(y);
      float* e0 = gabor_energy_[s][0].ptr<float>(y);
      float* e45 = gabor_energy_[s][1].ptr<float>(y);
      float* e90 = gabor_energy_[s][2].ptr<float>(y);
      float* e135 = gabor_energy_[s][3].ptr<float>(y);
      for (int x = 0; x < img.cols; ++x) {
        const float r0 = re0[x] - dc0 * blur[x];
        e0[x] = scale * (r0 * r0 + im0[x] * im0[x]);
        const float r90 = re90[x] - dc0 * blur[x];
        e90[x] = scale * (r90 * r90 + im90[x] * im90[x]);
        const float r45 = a[x] - b[x] - dcd * blur[x];
        const float i45 = c[x] + d[x];
        e45[x] = scale * (r45 * r45 + i45 * i45);
        const float r135 = a[x] + b[x] - dcd * blur[x];
        const float i135 = c[x] - d[x];
        e135[x] = scale * (r135 * r135 + i135 * i135);
      }
    }
    if (has_nodata_) {
      cv::bitwise_not(LevelNodata(texture_level_ + s, kFilledMarginPx), gabor_valid_[s]);
    }
  }
}

const cv::Mat& FeatureComputer::LevelLabels(const cv::Mat& labels, int level, cv::Mat* out) const {
  assert(labels.elemSize() == 4);
  if (level == 0) return labels;
  const cv::Size size = LevelSize(level);
  out->create(size, labels.type());
  const int half = 1 << (level - 1);
  for (int y = 0; y < size.height; ++y) {
    // Four-byte elements are copied as bits: the same nearest sample serves labels and floats.
    const std::uint32_t* in = labels.ptr<std::uint32_t>(std::min(height_ - 1, (y << level) + half));
    std::uint32_t* o = out->ptr<std::uint32_t>(y);
    for (int x = 0; x < size.width; ++x) o[x] = in[std::min(width_ - 1, (x << level) + half)];
  }
  return *out;
}

void FeatureComputer::Accumulate(const cv::Mat& labels, int region_count,
                                 std::vector<double>* values, std::vector<RegionGeometry>* geometry,
                                 std::vector<double>* whole_values,
                                 RegionGeometry* whole_geometry) {
  assert(labels.type() == CV_32S && labels.rows == height_ && labels.cols == width_);
  std::vector<RegionGeometry> g;
  AccumulateImpl<true>(&labels, region_count, values, &g, whole_values);
  *whole_geometry = std::move(g.back());
  g.pop_back();
  *geometry = std::move(g);
}

void FeatureComputer::AccumulateWhole(std::vector<double>* values, RegionGeometry* geometry) {
  std::vector<RegionGeometry> g;
  std::vector<double> none;
  AccumulateImpl<false>(nullptr, 0, &none, &g, values);
  *geometry = std::move(g.front());
}

template <bool kRegions>
void FeatureComputer::AccumulateImpl(const cv::Mat* labels, int region_count,
                                     std::vector<double>* values,
                                     std::vector<RegionGeometry>* geometry,
                                     std::vector<double>* whole_values) {
  // Blocks 0..n-1 are the regions, block n the whole frame: one pass over each map feeds both,
  // and every block adds its pixels in raster order, as a pass of its own would.
  const int n = region_count;
  const int wi = n;
  const int blocks = n + 1;
  const int nb = band_count_;
  const int gl = options_.glcm_levels;
  sums_.assign(static_cast<std::size_t>(blocks), Sums{});
  hist_.assign(static_cast<std::size_t>(blocks) * nb * 2 * 256, 0);
  glcm_pairs_.assign(static_cast<std::size_t>(blocks) * 2 * kGlcmPartners * gl * gl, 0);
  glcm_lut_.resize(static_cast<std::size_t>(blocks) * 256);
  otsu_.assign(static_cast<std::size_t>(blocks), 0);
  adjacency_.clear();
  // Interior distance: how far each pixel is from its region's boundary. A filter window that
  // reaches across the boundary measures the edge between two units, not either unit's texture
  // (a lake's shore would make the lake look rough), so texture statistics use only the pixels
  // at least a window's reach inside -- or, for a region too thin for that, its inner half. The
  // whole frame has no boundary inside it.
  std::vector<float> max_depth(static_cast<std::size_t>(n), 0.0F);
  if constexpr (kRegions) {
    boundary_.create(height_, width_, CV_8U);
    boundary_.setTo(255);
    for (int y = 0; y < height_; ++y) {
      const std::int32_t* lab = labels->ptr<std::int32_t>(y);
      const std::int32_t* down = y + 1 < height_ ? labels->ptr<std::int32_t>(y + 1) : nullptr;
      std::uint8_t* b = boundary_.ptr<std::uint8_t>(y);
      std::uint8_t* b_down = y + 1 < height_ ? boundary_.ptr<std::uint8_t>(y + 1) : nullptr;
      for (int x = 0; x < width_; ++x) {
        if (x + 1 < width_ && lab[x + 1] != lab[x]) b[x] = b[x + 1] = 0;
        if (down != nullptr && down[x] != lab[x]) b[x] = b_down[x] = 0;
      }
    }
    ChamferDistance(boundary_, &depth_);
    // Along a run of one label the maximum is kept in a register and stored once per run.
    for (int y = 0; y < height_; ++y) {
      const std::int32_t* lab = labels->ptr<std::int32_t>(y);
      const float* d = depth_.ptr<float>(y);
      int run_label = lab[0];
      float run_max = d[0];
      for (int x = 1; x < width_; ++x) {
        if (lab[x] != run_label) {
          max_depth[run_label] = std::max(max_depth[run_label], run_max);
          run_label = lab[x];
          run_max = d[x];
        } else {
          run_max = std::max(run_max, d[x]);
        }
      }
      max_depth[run_label] = std::max(max_depth[run_label], run_max);
    }
  }
  if constexpr (kRegions) {
    // Labels at every pyramid level, depths at those of the texture maps: sampled once here
    // for all the passes below.
    const int levels = static_cast<int>(pyramid_.size());
    const int depth_levels = std::max({3, texture_level_ + kGaborScales, kHogLevels + 1});
    level_labels_.resize(static_cast<std::size_t>(levels));
    level_depth_.resize(static_cast<std::size_t>(depth_levels));
    level_labels_[0] = *labels;
    level_depth_[0] = depth_;
    for (int l = 1; l < levels; ++l) LevelLabels(*labels, l, &level_labels_[l]);
    for (int l = 1; l < depth_levels; ++l) LevelLabels(depth_, l, &level_depth_[l]);
  }
  // The depth a pixel needs for a filter of the given reach (full-resolution pixels).
  auto depth_needed = [&](float reach_px) {
    std::vector<float> need(static_cast<std::size_t>(n));
    for (int l = 0; l < n; ++l) need[l] = std::min(reach_px, 0.5F * max_depth[l]);
    return need;
  };
  const std::vector<float> need_full = depth_needed(static_cast<float>(kTensorWindowPx / 2 + 1));
  // Brightness statistics skip the region's outermost pixels too: along a boundary they blend
  // both sides (and a shore or scarp adds its own shading band).
  const std::vector<float> need_rim = depth_needed(kRimPx);
  const int sat = options_.saturation_level;
  const int black = options_.black_level;

  // Shared edges give the adjacency; a boundary runs for many pixels between the same two
  // regions, so repeats of the last pair seen in each direction are skipped.
  std::uint64_t last_right = ~0ULL, last_down = ~0ULL;
  auto link = [this](int a, int b, std::uint64_t* last) {
    const std::uint64_t key = static_cast<std::uint64_t>(std::min(a, b)) << 32 |
                              static_cast<std::uint64_t>(std::max(a, b));
    if (key == *last) return;
    *last = key;
    adjacency_.push_back(key);
  };
  (void)link;

  Sums& whole = sums_[wi];
  auto band_hist = [&](int block, bool valid) {
    return &hist_[(static_cast<std::size_t>(block) * nb * 2 + (valid ? 0 : 1)) * 256];
  };
  // The whole frame's shape moments, a row at a time (whole numbers, so exactly the per-pixel
  // sums).
  const std::int64_t row_sx = static_cast<std::int64_t>(width_) * (width_ - 1) / 2;
  const std::int64_t row_sxx =
      static_cast<std::int64_t>(width_) * (width_ - 1) * (2 * width_ - 1) / 6;
  whole.x0 = 0;
  whole.x1 = width_ - 1;
  whole.y0 = 0;
  whole.y1 = height_ - 1;

  // Without no-data every pixel is a valid one of the whole frame, whose histograms are then
  // the sums of the regions' (valid and rim pixels alike): counted once, per region.
  const bool whole_histograms_per_pixel = !kRegions || has_nodata_;

  // Pass 1 at full resolution: counts, histograms, moments, gradients, LBP, perimeter. It runs
  // along the runs of one label in each row, in four sweeps that each hold few sums: a block's
  // sums stay in registers along a run and are written back at its end, the whole frame's for
  // the whole sweep -- the same additions, in the same order, as a pixel at a time through
  // memory (whose stores bound the loop), and whole-number sums of a run in closed form.
  // Calls body(x_begin, x_end, block) for each run of row `lab` (the whole frame alone: the row).
  auto for_each_run = [&](const std::int32_t* lab, auto&& body) {
    for (int x = 0; x < width_;) {
      int end = width_, l = wi;
      if constexpr (kRegions) {
        l = lab[x];
        end = x + 1;
        while (end < width_ && lab[end] == l) ++end;
      }
      body(x, end, l);
      x = end;
    }
  };
  auto squares_below = [](std::int64_t v) { return v * (v - 1) * (2 * v - 1) / 6; };
  struct Rows1 {
    const std::int32_t* lab = nullptr;
    const std::int32_t* lab_down = nullptr;
    const std::uint8_t* band[4] = {};
    const std::uint8_t* nod = nullptr;
    const std::uint8_t* val = nullptr;
    const std::uint8_t* tex = nullptr;
    const float* depth = nullptr;
  };
  auto rows1 = [&](int y) {
    Rows1 r;
    if constexpr (kRegions) {
      r.lab = labels->ptr<std::int32_t>(y);
      r.lab_down = y + 1 < height_ ? labels->ptr<std::int32_t>(y + 1) : nullptr;
      r.depth = depth_.ptr<float>(y);
    }
    for (int b = 0; b < nb; ++b) r.band[b] = bands_[b].ptr<std::uint8_t>(y);
    if (has_nodata_) {
      r.nod = nodata_.ptr<std::uint8_t>(y);
      r.val = valid_.ptr<std::uint8_t>(y);
      r.tex = tex_valid_.ptr<std::uint8_t>(y);
    }
    return r;
  };
  // Sweep 1: geometry, counts, histograms, perimeter and adjacency (whole numbers).
  std::int64_t whole_saturated = 0, whole_black = 0, whole_nodata = 0, whole_valid = 0;
  std::int64_t whole_border = 0;
  for (int y = 0; y < height_; ++y) {
    const Rows1 r = rows1(y);
    whole.count_all += width_;
    whole.sx += row_sx;
    whole.sy += static_cast<std::int64_t>(y) * width_;
    whole.sxx += row_sxx;
    whole.sxy += row_sx * y;
    whole.syy += static_cast<std::int64_t>(y) * y * width_;
    const int row_border = (y == 0) + (y == height_ - 1);
    for_each_run(r.lab, [&](int x0, int x1, int l) {
      const std::int64_t len = x1 - x0;
      const std::int64_t border = (x0 == 0) + (x1 == width_) + row_border * len;
      whole_border += border;
      std::int64_t saturated = 0, clipped = 0, fill = 0, valid = 0, below = 0;
      const float need = kRegions ? need_rim[l] : 0.0F;
      for (int x = x0; x < x1; ++x) {
        // Saturation and clipping look at the recorded bands, not the derived grey.
        int hi = r.band[0][x];
        if (nb == 4) hi = std::max({r.band[1][x], r.band[2][x], r.band[3][x]});
        saturated += hi >= sat;
        clipped += hi <= black;
        fill += r.nod != nullptr && r.nod[x];
        const bool valid_whole = r.val == nullptr || r.val[x] != 0;
        whole_valid += valid_whole;
        if (whole_histograms_per_pixel) {
          std::uint32_t* hw = band_hist(wi, valid_whole);
          for (int b = 0; b < nb; ++b) ++hw[b * 512 + r.band[b][x]];
        }
        if constexpr (kRegions) {
          const bool valid_region = valid_whole && r.depth[x] >= need;
          valid += valid_region;
          std::uint32_t* h = band_hist(l, valid_region);
          for (int b = 0; b < nb; ++b) ++h[b * 512 + r.band[b][x]];
          if (r.lab_down != nullptr && r.lab_down[x] != l) {
            ++below;
            ++sums_[r.lab_down[x]].perimeter_edges;
            link(l, r.lab_down[x], &last_down);
          }
        }
      }
      whole_saturated += saturated;
      whole_black += clipped;
      whole_nodata += fill;
      if constexpr (kRegions) {
        Sums& t = sums_[l];
        const std::int64_t sum_x = (x0 + x1 - 1) * len / 2;
        if (t.count_all == 0) {
          t.x0 = x0;
          t.x1 = x1 - 1;
          t.y0 = y;
        } else {
          t.x0 = std::min(t.x0, x0);
          t.x1 = std::max(t.x1, x1 - 1);
        }
        t.y1 = y;  // raster order: rows only grow
        t.count_all += len;
        t.sx += sum_x;
        t.sy += y * len;
        t.sxx += squares_below(x1) - squares_below(x0);
        t.sxy += sum_x * y;
        t.syy += static_cast<std::int64_t>(y) * y * len;
        t.count_saturated += saturated;
        t.count_black += clipped;
        t.count_nodata += fill;
        t.count_valid += valid;
        t.border_edges += border;
        t.perimeter_edges += border + below;
        if (x1 < width_) {
          ++t.perimeter_edges;
          ++sums_[r.lab[x1]].perimeter_edges;
          link(l, r.lab[x1], &last_right);
        }
      }
    });
  }
  whole.count_saturated += whole_saturated;
  whole.count_black += whole_black;
  whole.count_nodata += whole_nodata;
  whole.count_valid += whole_valid;
  whole.border_edges += whole_border;
  whole.perimeter_edges += whole_border;
  // Sweep 2: chromaticity and saturation of the valid pixels.
  if (nb == 4) {
    struct Chroma {
      double c[3], saturation;
    };
    auto load = [](const Sums& t) {
      return Chroma{{t.chroma[0], t.chroma[1], t.chroma[2]}, t.chroma_saturation};
    };
    auto store = [](const Chroma& c, Sums* t) {
      for (int b = 0; b < 3; ++b) t->chroma[b] = c.c[b];
      t->chroma_saturation = c.saturation;
    };
    Chroma chroma_whole = load(whole);
    for (int y = 0; y < height_; ++y) {
      const Rows1 r = rows1(y);
      for_each_run(r.lab, [&](int x0, int x1, int l) {
        Chroma chroma_region = load(sums_[l]);
        const float need = kRegions ? need_rim[l] : 0.0F;
        for (int x = x0; x < x1; ++x) {
          if (r.val != nullptr && r.val[x] == 0) continue;
          const int v[3] = {r.band[1][x], r.band[2][x], r.band[3][x]};
          const int sum = v[0] + v[1] + v[2];
          double chroma[3] = {1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0};
          double saturation = 0.0;
          if (sum > 0) {
            const int hi = std::max({v[0], v[1], v[2]});
            const int lo = std::min({v[0], v[1], v[2]});
            for (int b = 0; b < 3; ++b) chroma[b] = static_cast<double>(v[b]) / sum;
            saturation = static_cast<double>(hi - lo) / hi;
          }
          for (int b = 0; b < 3; ++b) chroma_whole.c[b] += chroma[b];
          if (sum > 0) chroma_whole.saturation += saturation;
          if constexpr (kRegions) {
            if (r.depth[x] >= need) {
              for (int b = 0; b < 3; ++b) chroma_region.c[b] += chroma[b];
              if (sum > 0) chroma_region.saturation += saturation;
            }
          }
        }
        if constexpr (kRegions) store(chroma_region, &sums_[l]);
      });
    }
    store(chroma_whole, &whole);
  }
  // Sweeps 3 and 4: gradient, Laplacian, coherence and LBP of the pixels whose filters see no
  // fill, then the gradients' structure tensor.
  struct Gradient {
    std::int64_t count;
    double grad_abs, grad_sq, lap_sq, coherence;
  };
  struct Tensor {
    double jxx, jxy, jyy;
  };
  Gradient gradient_whole{whole.count_tex, whole.grad_abs, whole.grad_sq, whole.lap_sq,
                          whole.coherence};
  Tensor tensor_whole{whole.jxx, whole.jxy, whole.jyy};
  for (const bool tensor : {false, true}) {
    for (int y = 0; y < height_; ++y) {
      const Rows1 r = rows1(y);
      const float* gx = gx_.ptr<float>(y);
      const float* gy = gy_.ptr<float>(y);
      const float* lap = lap_.ptr<float>(y);
      const float* coh = coherence_.ptr<float>(y);
      const std::uint8_t* lbp = lbp1_.ptr<std::uint8_t>(y);
      for_each_run(r.lab, [&](int x0, int x1, int l) {
        Sums& t = sums_[l];
        Gradient gradient_region{t.count_tex, t.grad_abs, t.grad_sq, t.lap_sq, t.coherence};
        Tensor tensor_region{t.jxx, t.jxy, t.jyy};
        const float need = kRegions ? need_full[l] : 0.0F;
        for (int x = x0; x < x1; ++x) {
          if ((r.tex != nullptr && !r.tex[x]) || lbp[x] == 255) continue;
          const bool in_region = kRegions && r.depth[x] >= need;
          if (tensor) {
            const double gxx = static_cast<double>(gx[x]) * gx[x];
            const double gxy = static_cast<double>(gx[x]) * gy[x];
            const double gyy = static_cast<double>(gy[x]) * gy[x];
            auto add = [&](Tensor& s) {
              s.jxx += gxx;
              s.jxy += gxy;
              s.jyy += gyy;
            };
            add(tensor_whole);
            if (in_region) add(tensor_region);
          } else {
            const double g2 =
                static_cast<double>(gx[x]) * gx[x] + static_cast<double>(gy[x]) * gy[x];
            const double g = std::sqrt(g2);
            const double lap2 = static_cast<double>(lap[x]) * lap[x];
            auto add = [&](Gradient& s) {
              ++s.count;
              s.grad_abs += g;
              s.grad_sq += g2;
              s.lap_sq += lap2;
              s.coherence += coh[x];
            };
            add(gradient_whole);
            ++whole.lbp1[lbp[x]];
            if (in_region) {
              add(gradient_region);
              ++t.lbp1[lbp[x]];
            }
          }
        }
        if constexpr (kRegions) {
          if (tensor) {
            t.jxx = tensor_region.jxx;
            t.jxy = tensor_region.jxy;
            t.jyy = tensor_region.jyy;
          } else {
            t.count_tex = gradient_region.count;
            t.grad_abs = gradient_region.grad_abs;
            t.grad_sq = gradient_region.grad_sq;
            t.lap_sq = gradient_region.lap_sq;
            t.coherence = gradient_region.coherence;
          }
        }
      });
    }
  }
  whole.count_tex = gradient_whole.count;
  whole.grad_abs = gradient_whole.grad_abs;
  whole.grad_sq = gradient_whole.grad_sq;
  whole.lap_sq = gradient_whole.lap_sq;
  whole.coherence = gradient_whole.coherence;
  whole.jxx = tensor_whole.jxx;
  whole.jxy = tensor_whole.jxy;
  whole.jyy = tensor_whole.jyy;

  if (!whole_histograms_per_pixel) {
    for (int b = 0; b < nb; ++b) {
      std::uint32_t* hw = band_hist(wi, true) + b * 512;
      for (int l = 0; l < n; ++l) {
        const std::uint32_t* valid = band_hist(l, true) + b * 512;
        const std::uint32_t* rim = band_hist(l, false) + b * 512;
        for (int v = 0; v < 256; ++v) hw[v] += valid[v] + rim[v];
      }
    }
  }

  // LBP at half and quarter resolution (3x3 windows there reach 2 and 4 px of the frame).
  for (const int level : {1, 2}) {
    const cv::Mat& codes = level == 1 ? lbp2_ : lbp4_;
    const cv::Mat& valid = level == 1 ? lbp2_valid_ : lbp4_valid_;
    const cv::Mat* lab_l = kRegions ? &level_labels_[level] : nullptr;
    const cv::Mat* depth_l = kRegions ? &level_depth_[level] : nullptr;
    const std::vector<float> need = depth_needed(static_cast<float>(2 << level));
    std::int64_t* whole_bins = level == 1 ? whole.lbp2 : whole.lbp4;
    for (int y = 0; y < codes.rows; ++y) {
      const std::int32_t* lab = kRegions ? lab_l->ptr<std::int32_t>(y) : nullptr;
      const float* depth = kRegions ? depth_l->ptr<float>(y) : nullptr;
      const std::uint8_t* code = codes.ptr<std::uint8_t>(y);
      const std::uint8_t* ok = has_nodata_ ? valid.ptr<std::uint8_t>(y) : nullptr;
      for (int x = 0; x < codes.cols; ++x) {
        if (code[x] == 255 || (ok != nullptr && !ok[x])) continue;
        ++whole_bins[code[x]];
        if constexpr (kRegions) {
          const int l = lab[x];
          if (depth[x] < need[l]) continue;
          std::int64_t* bins = level == 1 ? sums_[l].lbp2 : sums_[l].lbp4;
          ++bins[code[x]];
        }
      }
    }
  }
  // Gabor energies on their pyramid levels.
  for (int sc = 0; sc < kGaborScales; ++sc) {
    const int level = texture_level_ + sc;
    const cv::Mat* lab_l = kRegions ? &level_labels_[level] : nullptr;
    const cv::Mat* depth_l = kRegions ? &level_depth_[level] : nullptr;
    // Half the Gabor window (1.5 sigma, which holds most of its weight) at this level.
    const std::vector<float> need = depth_needed(static_cast<float>(
        1.5 * options_.gabor_sigma_per_wavelength * kGaborBaseWavelengthPx * (1 << level)));
    const cv::Mat* e = gabor_energy_[sc];
    for (int y = 0; y < e[0].rows; ++y) {
      const std::int32_t* lab = kRegions ? lab_l->ptr<std::int32_t>(y) : nullptr;
      const float* depth = kRegions ? depth_l->ptr<float>(y) : nullptr;
      const std::uint8_t* ok = has_nodata_ ? gabor_valid_[sc].ptr<std::uint8_t>(y) : nullptr;
      const float* e0 = e[0].ptr<float>(y);
      const float* e1 = e[1].ptr<float>(y);
      const float* e2 = e[2].ptr<float>(y);
      const float* e3 = e[3].ptr<float>(y);
      for (int x = 0; x < e[0].cols; ++x) {
        if (ok != nullptr && !ok[x]) continue;
        auto add = [&](Sums& t) {
          ++t.gabor_count[sc];
          t.gabor[sc][0] += e0[x];
          t.gabor[sc][1] += e1[x];
          t.gabor[sc][2] += e2[x];
          t.gabor[sc][3] += e3[x];
        };
        add(whole);
        if constexpr (kRegions) {
          const int l = lab[x];
          if (depth[x] >= need[l]) add(sums_[l]);
        }
      }
    }
  }

  // Gradient orientation histograms and magnitude moments on the HOG levels.
  for (int h = 0; h < kHogLevels; ++h) {
    const int level = h + 1;
    const cv::Mat* lab_l = kRegions ? &level_labels_[level] : nullptr;
    const cv::Mat* depth_l = kRegions ? &level_depth_[level] : nullptr;
    // The central difference reaches one level pixel; pyrDown's 5-tap kernel two more.
    const std::vector<float> need = depth_needed(static_cast<float>(3 << level));
    for (int y = 0; y < hog_mag_[h].rows; ++y) {
      const std::int32_t* lab = kRegions ? lab_l->ptr<std::int32_t>(y) : nullptr;
      const float* depth = kRegions ? depth_l->ptr<float>(y) : nullptr;
      const std::uint8_t* ok = has_nodata_ ? hog_valid_[h].ptr<std::uint8_t>(y) : nullptr;
      const float* mag = hog_mag_[h].ptr<float>(y);
      const float* bin = hog_bin_[h].ptr<float>(y);
      const double* cos_t = hog_cos_[h].ptr<double>(y);
      const double* sin_t = hog_sin_[h].ptr<double>(y);
      for (int x = 0; x < hog_mag_[h].cols; ++x) {
        if (ok != nullptr && !ok[x]) continue;
        const double m = mag[x];
        const int b0 = static_cast<int>(bin[x]);
        const int b1 = (b0 + 1) % kHogBins;
        const double frac = bin[x] - b0;
        const double low = m * (1.0 - frac), high = m * frac;
        const double m2 = m * m;
        const double m4 = m2 * m2;
        // Doubled-angle tensor components from the orientation: (m cos t, m sin t).
        const double c = cos_t[x], sn = sin_t[x];
        const double txx = m2 * c * c, txy = m2 * c * sn, tyy = m2 * sn * sn;
        auto add = [&](Sums& t) {
          t.hog[h][b0] += low;
          t.hog[h][b1] += high;
          t.hog_m1[h] += m;
          t.hog_m2[h] += m2;
          t.hog_m4[h] += m4;
          t.hog_jxx[h] += txx;
          t.hog_jxy[h] += txy;
          t.hog_jyy[h] += tyy;
          ++t.hog_count[h];
        };
        add(whole);
        if constexpr (kRegions) {
          const int l = lab[x];
          if (depth[x] >= need[l]) add(sums_[l]);
        }
      }
    }
  }

  // Per-block GLCM quantisation over the block's own 2nd-98th percentile grey range.
  for (int l = 0; l < blocks; ++l) {
    const std::uint32_t* h = band_hist(l, sums_[l].count_valid > 0);
    const double total = std::accumulate(h, h + 256, 0.0);
    int lo = 0, hi = 255;
    if (total > 0) {
      lo = Percentile(h, total, 0.02);
      hi = Percentile(h, total, 0.98);
    }
    otsu_[l] = total > 0 ? OtsuThreshold(h) : 127;
    std::uint8_t* lut = &glcm_lut_[static_cast<std::size_t>(l) * 256];
    for (int v = 0; v < 256; ++v) {
      lut[v] = static_cast<std::uint8_t>(std::clamp((v - lo) * gl / (hi - lo + 1), 0, gl - 1));
    }
  }

  // Pass 2 at full resolution: radial gradient alignment and co-occurrences, which need each
  // block's centroid and quantisation from pass 1.
  centroid_x_.assign(static_cast<std::size_t>(blocks), 0.0);
  centroid_y_.assign(static_cast<std::size_t>(blocks), 0.0);
  for (int l = 0; l < blocks; ++l) {
    const Sums& s = sums_[l];
    centroid_x_[l] = s.count_all > 0 ? static_cast<double>(s.sx) / s.count_all : 0.0;
    centroid_y_[l] = s.count_all > 0 ? static_cast<double>(s.sy) / s.count_all : 0.0;
  }
  const std::vector<double>& cx = centroid_x_;
  const std::vector<double>& cy = centroid_y_;
  const std::uint8_t* whole_lut = &glcm_lut_[static_cast<std::size_t>(wi) * 256];
  std::uint32_t* whole_glcm =
      &glcm_pairs_[static_cast<std::size_t>(wi) * 2 * kGlcmPartners * gl * gl];
  // Radial alignment and the phases' Laplacian energy. A block's sums are held in registers
  // along a run of its label and written back at the run's end: the same additions, in the same
  // order, as through memory a pixel at a time. A pixel that adds nothing to a sum adds +0.0,
  // which leaves these sums of non-negative terms (from +0.0) as they are, so the loop has no
  // branch on the pixels' values.
  struct Radial {
    double lap_sq[2];
    std::int64_t count[2];
    double num, den;
  };
  auto load = [](const Sums& t) {
    return Radial{{t.phase_lap_sq[0], t.phase_lap_sq[1]},
                  {t.phase_count[0], t.phase_count[1]},
                  t.radial_num,
                  t.radial_den};
  };
  auto store = [](const Radial& r, Sums* t) {
    for (int phase = 0; phase < 2; ++phase) {
      t->phase_lap_sq[phase] = r.lap_sq[phase];
      t->phase_count[phase] = r.count[phase];
    }
    t->radial_num = r.num;
    t->radial_den = r.den;
  };
  Radial radial_whole = load(whole);
  for (int y = 0; y < height_; ++y) {
    const std::int32_t* lab = kRegions ? labels->ptr<std::int32_t>(y) : nullptr;
    const std::uint8_t* grey = bands_[0].ptr<std::uint8_t>(y);
    const std::uint8_t* tex = has_nodata_ ? tex_valid_.ptr<std::uint8_t>(y) : nullptr;
    const float* gx = gx_.ptr<float>(y);
    const float* gy = gy_.ptr<float>(y);
    const std::uint8_t* lbp = lbp1_.ptr<std::uint8_t>(y);
    const float* lap_row = lap_.ptr<float>(y);
    const float* depth = kRegions ? depth_.ptr<float>(y) : nullptr;
    const int width = width_;
    auto add = [&](Radial& t, int x, double lap2, double g2, double cx_block, double ry, int otsu) {
      const bool bright = grey[x] > otsu;
      t.lap_sq[0] += bright ? 0.0 : lap2;
      t.lap_sq[1] += bright ? lap2 : 0.0;
      t.count[0] += !bright;
      t.count[1] += bright;
      const double rx = x - cx_block;
      const double r2 = rx * rx + ry * ry;
      const bool off_centre = r2 >= 1.0;
      const double dot = gx[x] * rx + gy[x] * ry;
      t.num += off_centre ? dot * dot / r2 : 0.0;
      t.den += off_centre ? g2 : 0.0;
    };
    const double ry_whole = y - cy[wi];
    for (int x = 0; x < width;) {
      int end = width;
      int l = wi;
      if constexpr (kRegions) {
        l = lab[x];
        end = x + 1;
        while (end < width && lab[end] == l) ++end;
      }
      Radial radial_region = load(sums_[l]);
      const double cx_region = cx[l], ry_region = y - cy[l];
      const float need = kRegions ? need_full[l] : 0.0F;
      for (; x < end; ++x) {
        if ((tex != nullptr && !tex[x]) || lbp[x] == 255) continue;
        const double lap2 = static_cast<double>(lap_row[x]) * lap_row[x];
        const double g2 = static_cast<double>(gx[x]) * gx[x] + static_cast<double>(gy[x]) * gy[x];
        add(radial_whole, x, lap2, g2, cx[wi], ry_whole, otsu_[wi]);
        if constexpr (kRegions) {
          if (depth[x] >= need) add(radial_region, x, lap2, g2, cx_region, ry_region, otsu_[l]);
        }
      }
      if constexpr (kRegions) store(radial_region, &sums_[l]);
    }
  }
  store(radial_whole, &whole);
  // Co-occurrences. Each row's grey levels are quantised once, by the whole frame's table and by
  // their own block's (a partner counts only within its block, so it shares the block's table),
  // into a ring of the rows the partners reach; away from the left and right edges the partners
  // need no bounds checks.
  static_assert(kGlcmDistances[0] < kGlcmDistances[1]);
  constexpr int kReach = kGlcmDistances[1];
  constexpr int kRing = kReach + 1;
  const std::size_t matrix = static_cast<std::size_t>(gl) * gl;
  glcm_levels_whole_.resize(static_cast<std::size_t>(kRing) * width_);
  glcm_levels_block_.resize(static_cast<std::size_t>(kRing) * width_);
  auto ring_row = [&](std::vector<std::uint8_t>& levels, int y) {
    return levels.data() + static_cast<std::size_t>(y % kRing) * width_;
  };
  auto quantise = [&](int y) {
    const std::uint8_t* grey = bands_[0].ptr<std::uint8_t>(y);
    std::uint8_t* q_whole = ring_row(glcm_levels_whole_, y);
    for (int x = 0; x < width_; ++x) q_whole[x] = whole_lut[grey[x]];
    if constexpr (kRegions) {
      const std::int32_t* lab = labels->ptr<std::int32_t>(y);
      std::uint8_t* q_block = ring_row(glcm_levels_block_, y);
      for (int x = 0; x < width_; ++x) {
        q_block[x] = glcm_lut_[static_cast<std::size_t>(lab[x]) * 256 + grey[x]];
      }
    }
  };
  for (int y = 0; y < std::min(height_, kReach); ++y) quantise(y);
  for (int y = 0; y < height_; ++y) {
    if (y + kReach < height_) quantise(y + kReach);
    // Rows of the partners: (d, 0) on this row, (0, d), (d, d), (-d, d) on row y + d.
    struct Rows {
      const std::int32_t* lab = nullptr;
      const std::uint8_t* q_whole = nullptr;
      const std::uint8_t* q_block = nullptr;
      const std::uint8_t* val = nullptr;
    };
    auto rows_of = [&](int y2) {
      Rows r;
      if (y2 >= height_) return r;
      if constexpr (kRegions) r.lab = labels->ptr<std::int32_t>(y2);
      r.q_whole = ring_row(glcm_levels_whole_, y2);
      r.q_block = ring_row(glcm_levels_block_, y2);
      if (has_nodata_) r.val = valid_.ptr<std::uint8_t>(y2);
      return r;
    };
    const Rows here = rows_of(y);
    const Rows below[2] = {rows_of(y + kGlcmDistances[0]), rows_of(y + kGlcmDistances[1])};
    const int width = width_;  // a local: the counts' stores could otherwise alias width_
    // Counts pixel x's pairs; kChecked: whether partners may lie beyond the left or right edge.
    auto count = [&](int x, auto checked) __attribute__((always_inline)) {
      constexpr bool kChecked = decltype(checked)::value;
      if (here.val != nullptr && !here.val[x]) return;
      const int l = kRegions ? here.lab[x] : wi;
      std::uint32_t* block_pairs =
          kRegions ? &glcm_pairs_[static_cast<std::size_t>(l) * 2 * kGlcmPartners * matrix]
                   : nullptr;
      const int qa_whole = here.q_whole[x] * gl;
      const int qa_block = kRegions ? here.q_block[x] * gl : 0;
      for (int di = 0; di < 2; ++di) {
        const int d = kGlcmDistances[di];
        const std::size_t offset = static_cast<std::size_t>(di) * kGlcmPartners * matrix;
        std::uint32_t* m_whole = whole_glcm + offset;
        std::uint32_t* m_block = kRegions ? block_pairs + offset : nullptr;
        // For the whole frame every partner inside the frame, for a region those of its label.
        auto pair = [&](int partner, const Rows& r, int x2) __attribute__((always_inline)) {
          if constexpr (kChecked) {
            if (x2 < 0 || x2 >= width) return;
          }
          if (r.val != nullptr && !r.val[x2]) return;
          ++m_whole[partner * matrix + qa_whole + r.q_whole[x2]];
          if constexpr (kRegions) {
            if (r.lab[x2] == l) ++m_block[partner * matrix + qa_block + r.q_block[x2]];
          }
        };
        pair(0, here, x + d);
        const Rows& r = below[di];
        if (r.q_whole == nullptr) continue;
        pair(1, r, x);
        pair(2, r, x + d);
        pair(3, r, x - d);
      }
    };
    const int left_end = std::min(kReach, width);
    const int right_begin = std::max(left_end, width - kReach);
    for (int x = 0; x < left_end; ++x) count(x, std::true_type{});
    for (int x = left_end; x < right_begin; ++x) count(x, std::false_type{});
    for (int x = right_begin; x < width; ++x) count(x, std::true_type{});
  }
  // The symmetric co-occurrence matrices: each pair counted both ways, over the partners.
  glcm_.assign(static_cast<std::size_t>(blocks) * 2 * gl * gl, 0);
  for (std::size_t block = 0; block < static_cast<std::size_t>(blocks) * 2; ++block) {
    const std::uint32_t* pairs = &glcm_pairs_[block * kGlcmPartners * gl * gl];
    std::uint32_t* m = &glcm_[block * gl * gl];
    for (int partner = 0; partner < kGlcmPartners; ++partner) {
      const std::uint32_t* c = pairs + static_cast<std::size_t>(partner) * gl * gl;
      for (int a = 0; a < gl; ++a) {
        for (int b = 0; b < gl; ++b) m[a * gl + b] += c[a * gl + b] + c[b * gl + a];
      }
    }
  }
  if constexpr (kRegions) AccumulateStructure(labels, 0, n);
  AccumulateStructure(nullptr, wi, 1);
  values->assign(static_cast<std::size_t>(n) * feature_count_, 0.0);
  whole_values->assign(static_cast<std::size_t>(feature_count_), 0.0);
  geometry->assign(static_cast<std::size_t>(blocks), RegionGeometry{});
  for (int l = 0; l < blocks; ++l) {
    Finalise(l, l < n ? values->data() + static_cast<std::size_t>(l) * feature_count_
                      : whole_values->data());
    const Sums& s = sums_[l];
    RegionGeometry& g = (*geometry)[l];
    g.area_px = static_cast<int>(s.count_all);
    g.centroid_x = cx[l];
    g.centroid_y = cy[l];
    g.x0 = s.x0;
    g.y0 = s.y0;
    g.x1 = s.x1;
    g.y1 = s.y1;
  }
  std::sort(adjacency_.begin(), adjacency_.end());
  adjacency_.erase(std::unique(adjacency_.begin(), adjacency_.end()), adjacency_.end());
  for (const std::uint64_t pair : adjacency_) {
    const auto a = static_cast<std::int32_t>(pair >> 32);
    const auto b = static_cast<std::int32_t>(pair & 0xffffffffULL);
    (*geometry)[a].neighbours.push_back(b);
    (*geometry)[b].neighbours.push_back(a);
  }
  for (RegionGeometry& g : *geometry) std::sort(g.neighbours.begin(), g.neighbours.end());
}

void FeatureComputer::Finalise(int region, double* out) const {
  const Sums& s = sums_[region];
  const int nb = band_count_;
  const int gl = options_.glcm_levels;
  double* const start = out;
  // Intensity statistics come from the valid pixels, or, for a region that has none (pure
  // fill), from all of them, so its features describe the fill instead of being undefined.
  const std::size_t base = static_cast<std::size_t>(region) * nb * 2 * 256;
  const int kind = s.count_valid > 0 ? 0 : 1;
  auto band_hist = [&](int b) {
    return &hist_[base + (static_cast<std::size_t>(b) * 2 + kind) * 256];
  };
  auto write_band = [&](const HistogramStats& st) {
    *out++ = st.mean * kInv255;
    *out++ = st.std * kInv255;
    for (const int p : st.p) *out++ = p * kInv255;
  };

  const std::uint32_t* grey_hist = band_hist(0);
  const HistogramStats grey = Describe(grey_hist);
  write_band(grey);
  *out++ = grey.skewness;
  *out++ = grey.kurtosis;
  *out++ = Bimodality(grey_hist, grey);
  {
    // Robust spread: the median absolute deviation, from a histogram of |v - median|.
    std::uint32_t deviations[256] = {};
    const int median = grey.p[2];
    for (int v = 0; v < 256; ++v) deviations[std::abs(v - median)] += grey_hist[v];
    const double mad = grey.n > 0 ? Percentile(deviations, grey.n, 0.5) : 0.0;
    const double scale = std::max(1.4826 * mad, kMinTailScaleDn);
    double dark = 0, bright = 0;
    for (int v = 0; v < 256; ++v) {
      if (v < median - kTailSigmas * scale) dark += grey_hist[v];
      if (v > median + kTailSigmas * scale) bright += grey_hist[v];
    }
    *out++ = grey.n > 0 ? dark / grey.n : 0.0;
    *out++ = grey.n > 0 ? bright / grey.n : 0.0;
    double p[256];
    for (int v = 0; v < 256; ++v) p[v] = grey.n > 0 ? grey_hist[v] / grey.n : 0.0;
    *out++ = EntropyBits(p, 256);
    const double spread = grey.p[4] - grey.p[0];
    *out++ = spread > 0 ? (grey.p[4] + grey.p[0] - 2.0 * grey.p[2]) / spread : 0.0;
    double dark_share = 0;
    for (int v = 0; v <= otsu_[region]; ++v) dark_share += grey_hist[v];
    *out++ = grey.n > 0 ? dark_share / grey.n : 0.0;
  }
  const double grey_std = std::max(grey.std * kInv255, kMinStd);

  // Gradient.
  if (s.count_tex > 0) {
    const auto nt = static_cast<double>(s.count_tex);
    const double rms = std::sqrt(s.grad_sq / nt);
    const double lap_rms = std::sqrt(s.lap_sq / nt);
    *out++ = s.grad_abs / nt;
    *out++ = rms;
    *out++ = rms / grey_std;
    *out++ = lap_rms;
    *out++ = lap_rms / grey_std;
    const double trace = s.jxx + s.jyy;
    const double diff = s.jxx - s.jyy;
    *out++ = trace > 0 ? std::sqrt(diff * diff + 4.0 * s.jxy * s.jxy) / trace : 0.0;
    *out++ = s.coherence / nt;
    *out++ = s.radial_den > 0 ? 2.0 * s.radial_num / s.radial_den - 1.0 : 0.0;
  } else {
    for (int i = 0; i < 8; ++i) *out++ = 0.0;
  }

  // LBP histograms.
  for (const std::int64_t* bins : {s.lbp1, s.lbp2, s.lbp4}) {
    double total = 0;
    for (int i = 0; i < kLbpBins; ++i) total += static_cast<double>(bins[i]);
    double p[kLbpBins];
    for (int i = 0; i < kLbpBins; ++i) {
      p[i] = total > 0 ? bins[i] / total : 0.0;
      *out++ = p[i];
    }
    *out++ = EntropyBits(p, kLbpBins);
  }
  // Gabor.
  for (int sc = 0; sc < kGaborScales; ++sc) {
    double e[kGaborOrientations];
    double sum = 0, lo = 0, hi = 0;
    for (int o = 0; o < kGaborOrientations; ++o) {
      e[o] = s.gabor_count[sc] > 0 ? s.gabor[sc][o] / static_cast<double>(s.gabor_count[sc]) : 0.0;
      e[o] = std::max(0.0, e[o]);
      *out++ = std::sqrt(e[o]);
      sum += e[o];
      lo = o == 0 ? e[o] : std::min(lo, e[o]);
      hi = o == 0 ? e[o] : std::max(hi, e[o]);
    }
    const double mean = std::sqrt(sum / kGaborOrientations);
    *out++ = mean;
    *out++ = hi + lo > 0 ? (hi - lo) / (hi + lo) : 0.0;
    *out++ = mean / grey_std;
  }
  // GLCM.
  for (int di = 0; di < 2; ++di) {
    const GlcmStats g =
        DescribeGlcm(&glcm_[(static_cast<std::size_t>(region) * 2 + di) * gl * gl], gl);
    *out++ = g.contrast;
    *out++ = g.homogeneity;
    *out++ = g.energy;
    *out++ = g.correlation;
    *out++ = g.entropy;
  }

  // Gradient orientation histograms.
  {
    const double spread = std::max((grey.p[4] - grey.p[0]) * kInv255, kMinStd);
    for (int h = 0; h < kHogLevels; ++h) {
      const double* hist = s.hog[h];
      const double total = s.hog_m1[h];
      if (s.hog_count[h] == 0 || !(total > 0)) {
        for (int i = 0; i < kHogBins / 2 + 6; ++i) *out++ = 0.0;
        continue;
      }
      const int peak = static_cast<int>(std::max_element(hist, hist + kHogBins) - hist);
      for (int k = 0; k <= kHogBins / 2; ++k) {
        const double a = hist[(peak + k) % kHogBins];
        const double b = hist[(peak + kHogBins - k) % kHogBins];
        *out++ = (k == 0 || k == kHogBins / 2 ? a : 0.5 * (a + b)) / total;
      }
      double entropy = 0;
      for (int k = 0; k < kHogBins; ++k) {
        const double p = hist[k] / total;
        if (p > 0) entropy -= p * std::log(p);
      }
      *out++ = entropy;
      const auto n = static_cast<double>(s.hog_count[h]);
      const double m1 = total / n, m2 = s.hog_m2[h] / n, m4 = s.hog_m4[h] / n;
      *out++ = m1 / spread;
      *out++ = m2 > 0 ? m4 / (m2 * m2) : 0.0;
      *out++ = m2 > 0 ? std::log(std::max(m1 / std::sqrt(m2), 1e-6)) : 0.0;
      const double trace = s.hog_jxx[h] + s.hog_jyy[h];
      const double diff = s.hog_jxx[h] - s.hog_jyy[h];
      *out++ = trace > 0 ? std::sqrt(diff * diff + 4.0 * s.hog_jxy[h] * s.hog_jxy[h]) / trace : 0.0;
    }
  }

  // Structure.
  {
    auto r2 = [](double residual, double total) {
      return total > 0 ? std::clamp(1.0 - residual / total, 0.0, 1.0) : 0.0;
    };
    const Sums::Moments& pl = s.plane;
    const double total = pl.n > 0 ? pl.ii - pl.i * pl.i / pl.n : 0.0;
    double ring_residual = 0, dipole_residual = 0;
    for (const Sums::Moments& m : s.ring) {
      if (m.n == 0) continue;
      const double ring_ss = m.ii - m.i * m.i / m.n;
      ring_residual += ring_ss;
      dipole_residual += std::min(ring_ss, ResidualOfLinearFit(m));
    }
    *out++ = r2(std::min(total, ResidualOfLinearFit(pl)), total);
    *out++ = r2(ring_residual, total);
    *out++ = r2(dipole_residual, total);
    for (int phase = 0; phase < 2; ++phase) {
      *out++ = s.structure_px > 0 ? 1000.0 * s.blob_count[phase] / s.structure_px : 0.0;
      *out++ = s.blob_area[phase] > 0 ? s.blob_largest[phase] / s.blob_area[phase] : 0.0;
      *out++ = s.blob_area[phase] > 0 ? s.blob_elongation[phase] / s.blob_area[phase] : 0.0;
    }
    // A floor of a thousandth of a grey level per px^2 keeps flat phases finite.
    constexpr double kFloor = 1e-3 / 255.0;
    const double dark = s.phase_count[0] > 0 ? std::sqrt(s.phase_lap_sq[0] / s.phase_count[0]) : 0;
    const double bright =
        s.phase_count[1] > 0 ? std::sqrt(s.phase_lap_sq[1] / s.phase_count[1]) : 0;
    *out++ = s.phase_count[0] > 0 && s.phase_count[1] > 0
                 ? std::log((dark + kFloor) / (bright + kFloor))
                 : 0.0;
  }

  // Data quality.
  const double all = std::max<double>(1.0, static_cast<double>(s.count_all));
  *out++ = s.count_saturated / all;
  *out++ = s.count_black / all;
  *out++ = s.count_nodata / all;
  *out++ = s.count_valid / all;

  // Shape, from the second moments (plus each pixel's own 1/12 px^2, so a one-pixel-wide line
  // still has a finite minor axis).
  {
    const double cxm = s.sx / all, cym = s.sy / all;
    const double mxx = s.sxx / all - cxm * cxm + 1.0 / 12.0;
    const double myy = s.syy / all - cym * cym + 1.0 / 12.0;
    const double mxy = s.sxy / all - cxm * cym;
    const double half_trace = 0.5 * (mxx + myy);
    const double root = std::sqrt(std::max(0.0, 0.25 * (mxx - myy) * (mxx - myy) + mxy * mxy));
    const double major = half_trace + root;
    const double minor = std::max(half_trace - root, 1e-12);
    *out++ = s.count_all;
    *out++ = s.count_all / (static_cast<double>(width_) * height_);
    *out++ = 1.0 - std::sqrt(minor / major);
    double angle = 0.5 * RadToDeg(std::atan2(2.0 * mxy, mxx - myy));
    if (angle < 0) angle += 180.0;
    *out++ = std::min(angle, 179.999);
    const auto edges = static_cast<double>(std::max<std::int64_t>(1, s.perimeter_edges));
    *out++ = 64.0 * s.count_all / (kPi * edges * edges);
    const double box = static_cast<double>(s.x1 - s.x0 + 1) * static_cast<double>(s.y1 - s.y0 + 1);
    *out++ = box > 0 ? s.count_all / box : 0.0;
    *out++ = s.border_edges / edges;
  }

  if (nb == 4) {
    for (int b = 1; b < 4; ++b) write_band(Describe(band_hist(b)));
    const auto nv = static_cast<double>(s.count_valid);
    for (int b = 0; b < 3; ++b) *out++ = nv > 0 ? s.chroma[b] / nv : 1.0 / 3.0;
    *out++ = nv > 0 ? s.chroma_saturation / nv : 0.0;
  }
  assert(out - start == feature_count_);
  (void)start;
}

}  // namespace aeroasis::feature_detail
