// Structure features of FeatureComputer: how brightness is laid out within a region, measured at
// a pyramid level chosen per region so it spans at most kStructureMaxSidePx. Radial models about
// the centroid (a plane, rings, rings lit from one side) respond to craters and mounds; connected
// dark and bright blobs respond to dunes on substrate, spots and streaks.
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "texture_features.hpp"

namespace aeroasis::feature_detail {

namespace {

// Blobs smaller than this (pixels at the structure level) are noise, not structure.
constexpr int kMinBlobPx = 4;

}  // namespace

void FeatureComputer::AccumulateStructure(const cv::Mat* labels, int first, int region_count) {
  const int n = region_count;
  std::vector<int> level(static_cast<std::size_t>(n), 0);
  std::vector<int> used;
  for (int l = 0; l < n; ++l) {
    const Sums& s = sums_[first + l];
    if (s.count_all == 0) continue;
    int side = std::max(s.x1 - s.x0 + 1, s.y1 - s.y0 + 1);
    int lv = 0;
    for (; side > kStructureMaxSidePx; side = (side + 1) / 2) ++lv;
    level[l] = std::min(lv, static_cast<int>(pyramid_.size()) - 1);
    used.push_back(level[l]);
  }
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());

  // Per-region centre and outer ring radius in the pixels of its level.
  std::vector<double> cx(static_cast<std::size_t>(n)), cy(static_cast<std::size_t>(n));
  std::vector<double> r_max(static_cast<std::size_t>(n));
  for (int l = 0; l < n; ++l) {
    const Sums& s = sums_[first + l];
    const double centre_x = centroid_x_[first + l], centre_y = centroid_y_[first + l];
    const double scale = 1.0 / (1 << level[l]);
    // Pixel centres of level L sit at (x + 0.5) 2^L - 0.5 in full-resolution pixels.
    cx[l] = (centre_x + 0.5) * scale - 0.5;
    cy[l] = (centre_y + 0.5) * scale - 0.5;
    double r = 0;
    for (const double x : {s.x0 - 0.5, s.x1 + 0.5}) {
      for (const double y : {s.y0 - 0.5, s.y1 + 0.5}) {
        r = std::max(r, std::hypot(x - centre_x, y - centre_y) * scale);
      }
    }
    r_max[l] = std::max(r, 1.0);
  }

  std::vector<double> bsx, bsy, bsxx, bsxy, bsyy, barea;
  std::vector<int> bregion;
  for (const int lv : used) {
    const cv::Mat& grey = pyramid_[lv];
    const cv::Mat* lab_l = labels != nullptr ? &level_labels_[lv] : nullptr;
    const cv::Mat affected = has_nodata_ ? LevelNodata(lv, 1) : cv::Mat();
    dark_mask_.create(grey.size(), CV_8U);
    bright_mask_.create(grey.size(), CV_8U);
    dark_mask_.setTo(0);
    bright_mask_.setTo(0);
    // The level's pixels outside the boxes of the regions measured there belong to none of them
    // and hold no blob: the scans below leave them out rather than pass over them.
    cv::Rect box;
    for (int l = 0; l < n; ++l) {
      const Sums& s = sums_[first + l];
      if (s.count_all == 0 || level[l] != lv) continue;
      const cv::Rect r(cv::Point(s.x0 >> lv, s.y0 >> lv),
                       cv::Point((s.x1 >> lv) + 1, (s.y1 >> lv) + 1));
      box = box.empty() ? r : (box | r);
    }
    box &= cv::Rect(0, 0, grey.cols, grey.rows);
    for (int y = box.y; y < box.y + box.height; ++y) {
      const std::int32_t* lab = lab_l != nullptr ? lab_l->ptr<std::int32_t>(y) : nullptr;
      const std::uint8_t* bad = has_nodata_ ? affected.ptr<std::uint8_t>(y) : nullptr;
      const float* g = grey.ptr<float>(y);
      std::uint8_t* dark = dark_mask_.ptr<std::uint8_t>(y);
      std::uint8_t* bright = bright_mask_.ptr<std::uint8_t>(y);
      for (int x = box.x; x < box.x + box.width; ++x) {
        const int l = lab != nullptr ? lab[x] : 0;
        if (level[l] != lv || (bad != nullptr && bad[x])) continue;
        Sums& s = sums_[first + l];
        s.structure_px += 1;
        const double v = g[x];
        const double dx = x - cx[l], dy = y - cy[l];
        const double r = std::sqrt(dx * dx + dy * dy);
        const int bin = std::min(kRadialBins - 1, static_cast<int>(r / r_max[l] * kRadialBins));
        s.ring[bin].Add(r > 0 ? dx / r : 1.0, r > 0 ? dy / r : 0.0, v);
        s.plane.Add(dx, dy, v);
        // The Otsu threshold is a grey level; the pyramid holds reflectance.
        if (v * 255.0 <= otsu_[first + l] + 0.5) {
          dark[x] = 255;
        } else {
          bright[x] = 255;
        }
      }
    }
    // Blobs of each phase. A blob that crosses into a neighbouring region of the same level is
    // counted once, for the region of its first pixel in raster order.
    for (int phase = 0; phase < 2; ++phase) {
      // Labels alone (the same as connectedComponentsWithStats gives): the moments below are
      // the statistics used.
      const int count =
          cv::connectedComponents(phase == 0 ? dark_mask_ : bright_mask_, blob_labels_, 8, CV_32S);
      for (auto* v : {&bsx, &bsy, &bsxx, &bsxy, &bsyy, &barea}) v->assign(count, 0.0);
      bregion.assign(static_cast<std::size_t>(count), -1);
      for (int y = box.y; y < box.y + box.height; ++y) {
        const std::int32_t* cc = blob_labels_.ptr<std::int32_t>(y);
        const std::int32_t* lab = lab_l != nullptr ? lab_l->ptr<std::int32_t>(y) : nullptr;
        for (int x = box.x; x < box.x + box.width; ++x) {
          const int c = cc[x];
          if (c == 0) continue;
          if (bregion[c] < 0) bregion[c] = lab != nullptr ? lab[x] : 0;
          barea[c] += 1;
          bsx[c] += x;
          bsy[c] += y;
          bsxx[c] += static_cast<double>(x) * x;
          bsxy[c] += static_cast<double>(x) * y;
          bsyy[c] += static_cast<double>(y) * y;
        }
      }
      for (int c = 1; c < count; ++c) {
        if (barea[c] < kMinBlobPx) continue;
        Sums& s = sums_[first + bregion[c]];
        const double a = barea[c];
        const double mx = bsx[c] / a, my = bsy[c] / a;
        const double vxx = bsxx[c] / a - mx * mx + 1.0 / 12.0;
        const double vyy = bsyy[c] / a - my * my + 1.0 / 12.0;
        const double vxy = bsxy[c] / a - mx * my;
        const double half_trace = 0.5 * (vxx + vyy);
        const double root = std::sqrt(std::max(0.0, 0.25 * (vxx - vyy) * (vxx - vyy) + vxy * vxy));
        const double major = half_trace + root;
        const double minor = std::max(half_trace - root, 1e-12);
        s.blob_count[phase] += 1;
        s.blob_area[phase] += a;
        s.blob_largest[phase] = std::max(s.blob_largest[phase], a);
        s.blob_elongation[phase] += a * (1.0 - std::sqrt(minor / major));
      }
    }
  }
}

}  // namespace aeroasis::feature_detail
