#include "segmentation.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <iterator>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <queue>
#include <tuple>

namespace aeroasis::feature_detail {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// Floors of each descriptor's spread in the merge distance, so two flat regions (a lake and a
// playa rendered without noise) do not look infinitely far apart over a one-level difference:
// intensity and smoothed intensity in grey levels, the log texture energies in log units, the
// local RMS contrast in grey levels.
constexpr double kIntensityFloorDn = 2.0;
constexpr double kLogTextureFloor = 0.1;
constexpr double kContrastFloorDn = 1.0;
// SLIC's connectivity pass absorbs fragments below this percentage of the superpixel area.
constexpr int kSlicMinElementPercent = 25;
// Fine texture is |I - G(1 px)|: grain, noise and sharp small-scale relief.
constexpr double kFineSigmaPx = 1.0;
// MAD to standard deviation for a Gaussian.
constexpr double kMadToSigma = 1.4826;

struct Candidate {
  double distance;
  int a, b, version_a, version_b;
  bool operator>(const Candidate& o) const {
    // Ties break on ids so the merge order, and thus the result, is deterministic.
    return std::tie(distance, a, b) > std::tie(o.distance, o.a, o.b);
  }
};

// The level holding the element of 0-based rank `rank` among the counted values, all of which
// lie in levels first..last.
int RankedLevel(const std::array<int, 256>& count_of, int first, int last, int rank) {
  int seen = 0;
  for (int level = first; level <= last; ++level) {
    seen += count_of[level];
    if (seen > rank) return level;
  }
  assert(false && "rank beyond the counted values");
  return 255;
}

// The value of 0-based rank `rank` among values[0..n) -- what std::nth_element leaves at that
// rank -- by quickselect with a three-way partition written without branches on the data (a
// cell's texture values are in no useful order, so nth_element's partition mispredicts about
// every other comparison). `work` and `scratch` are buffers of at least n; values is unchanged.
float RankedValue(const float* values, int n, int rank, float* work, float* scratch) {
  assert(rank >= 0 && rank < n);
  std::copy(values, values + n, work);
  constexpr int kSmall = 16;
  while (n > kSmall) {
    const float a = work[0], b = work[n / 2], c = work[n - 1];
    const float pivot = std::max(std::min(a, b), std::min(std::max(a, b), c));
    // Smaller values fill scratch from the front, larger ones from the back; every value is
    // written to both candidate places and only the matching count moves on.
    int below = 0, above = 0;
    for (int i = 0; i < n; ++i) {
      const float v = work[i];
      scratch[below] = v;
      scratch[n - 1 - above] = v;
      below += v < pivot;
      above += v > pivot;
    }
    if (rank < below) {
      std::copy(scratch, scratch + below, work);
      n = below;
    } else if (rank >= n - above) {
      std::copy(scratch + (n - above), scratch + n, work);
      rank -= n - above;
      n = above;
    } else {
      return pivot;  // the rank falls among the values equal to the pivot
    }
  }
  std::nth_element(work, work + rank, work + n);
  return work[rank];
}

}  // namespace

double Segmenter::Distance(const Node& a, const Node& b, Scale scale) const {
  const bool fill_a = a.nodata > 0.5 * a.n;
  const bool fill_b = b.nodata > 0.5 * b.n;
  if (fill_a != fill_b) return kInfinity;  // fill never merges into terrain
  // Per descriptor the Bhattacharyya distance of two Gaussians: a mean term (the squared mean
  // difference over the pooled variance) and a spread term (how unequal the variances are). It
  // measures how distinct two pixel populations are, not how sure we are that they differ, so
  // it does not grow with region size (a statistical test would stop large regions of one unit
  // from ever merging). A textured unit holds together because its own spread is large; a
  // smooth plain whose mean lies inside that spread still differs by the spread term. A scale
  // counts as alike only when every one of its descriptors is.
  auto worst = [&](int lo, int hi) {
    double d = 0;
    for (int k = lo; k < hi; ++k) {
      const double ma = a.sum[k] / a.n, mb = b.sum[k] / b.n;
      const double va = std::max(0.0, a.sum_sq[k] / a.n - ma * ma) + floor_sq_[k];
      const double vb = std::max(0.0, b.sum_sq[k] / b.n - mb * mb) + floor_sq_[k];
      const double bhattacharyya = 0.25 * (ma - mb) * (ma - mb) / (va + vb) +
                                   0.5 * std::log(0.5 * (va + vb) / std::sqrt(va * vb));
      d = std::max(d, bhattacharyya);
    }
    return d;
  };
  const int fine_end = intensity_channels_ + 1;
  switch (scale) {
    case Scale::kFine:
      return worst(0, fine_end);
    case Scale::kCoarse:
      return worst(fine_end, dims_);
    case Scale::kEither:
      break;
  }
  return std::min(worst(0, fine_end), worst(fine_end, dims_));
}

int Segmenter::Find(int i) {
  while (parent_[i] != i) {
    parent_[i] = parent_[parent_[i]];
    i = parent_[i];
  }
  return i;
}

int Segmenter::Merge(int a, int b) {
  // The larger node survives (ties: the lower id), so the result does not hinge on which side
  // of an edge was popped.
  if (nodes_[b].n > nodes_[a].n || (nodes_[b].n == nodes_[a].n && b < a)) std::swap(a, b);
  Node& keep = nodes_[a];
  Node& gone = nodes_[b];
  keep.n += gone.n;
  for (int k = 0; k < kMaxDims; ++k) {
    keep.sum[k] += gone.sum[k];
    keep.sum_sq[k] += gone.sum_sq[k];
  }
  keep.nodata += gone.nodata;
  std::vector<int> merged;
  merged.reserve(keep.neighbours.size() + gone.neighbours.size());
  std::set_union(keep.neighbours.begin(), keep.neighbours.end(), gone.neighbours.begin(),
                 gone.neighbours.end(), std::back_inserter(merged));
  merged.erase(
      std::remove_if(merged.begin(), merged.end(), [&](int v) { return v == a || v == b; }),
      merged.end());
  keep.neighbours = std::move(merged);
  for (const int c : gone.neighbours) {
    if (c == a) continue;
    std::vector<int>& nb = nodes_[c].neighbours;
    nb.erase(std::remove(nb.begin(), nb.end(), b), nb.end());
    const auto at = std::lower_bound(nb.begin(), nb.end(), a);
    if (at == nb.end() || *at != a) nb.insert(at, a);
  }
  gone.alive = false;
  gone.neighbours.clear();
  ++keep.version;
  parent_[b] = a;
  --alive_;
  return a;
}

void Segmenter::MergeBelow(double threshold, Scale scale, int keep_at_least) {
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<>> queue;
  auto push = [&](int a, int b) {
    if (a > b) std::swap(a, b);
    const double d = Distance(nodes_[a], nodes_[b], scale);
    if (d < threshold) queue.push({d, a, b, nodes_[a].version, nodes_[b].version});
  };
  for (int a = 0; a < static_cast<int>(nodes_.size()); ++a) {
    if (!nodes_[a].alive) continue;
    for (const int b : nodes_[a].neighbours) {
      if (a < b) push(a, b);
    }
  }
  while (!queue.empty() && alive_ > keep_at_least) {
    const Candidate c = queue.top();
    queue.pop();
    const Node& a = nodes_[c.a];
    const Node& b = nodes_[c.b];
    if (!a.alive || !b.alive || a.version != c.version_a || b.version != c.version_b) continue;
    const int kept = Merge(c.a, c.b);
    for (const int n : nodes_[kept].neighbours) push(kept, n);
  }
}

void Segmenter::AbsorbSmall(double min_px) {
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<std::pair<double, int>> small;
    for (int i = 0; i < static_cast<int>(nodes_.size()); ++i) {
      if (nodes_[i].alive && nodes_[i].n < min_px) small.emplace_back(nodes_[i].n, i);
    }
    std::sort(small.begin(), small.end());
    for (const auto& [size, i] : small) {
      if (!nodes_[i].alive || nodes_[i].n >= min_px) continue;
      int best = -1;
      double best_d = kInfinity;
      for (const int j : nodes_[i].neighbours) {
        // By its own pixels: a small region's context is mostly its neighbours'.
        const double d = Distance(nodes_[i], nodes_[j], Scale::kFine);
        if (d < best_d) {
          best_d = d;
          best = j;
        }
      }
      if (best < 0) continue;  // a small fill island inside terrain stays on its own
      Merge(i, best);
      changed = true;
    }
  }
}

int Segmenter::Run(const cv::Mat& image, const cv::Mat& nodata,
                   const FeatureExtractionOptions& options, cv::Mat* labels) {
  assert(image.type() == CV_8UC1 || image.type() == CV_8UC3);
  const int width = image.cols, height = image.rows;
  int level = 0;
  for (int side = std::max(width, height); side > options.segmentation_max_side_px;
       side = (side + 1) / 2) {
    ++level;
  }
  const int factor = 1 << level;
  const cv::Size work_size((width + factor - 1) >> level, (height + factor - 1) >> level);
  // `work`, `work_grey` and `slic_input` are views: of the caller's pixels where no conversion
  // is needed, else of buffers we own. Our buffers never view caller memory, so converting into
  // them cannot write through to a previous caller's (by now freed) image.
  cv::Mat work = image;
  if (level > 0) {
    cv::resize(image, work_, work_size, 0, 0, cv::INTER_AREA);
    work = work_;
  }
  intensity_channels_ = image.channels();
  cv::Mat work_grey = work, slic_input = work;
  if (intensity_channels_ == 3) {
    cv::cvtColor(work, work_grey_, cv::COLOR_BGR2GRAY);
    // Lab separates brightness from colour and is roughly perceptually uniform, which is what
    // SLIC's colour distance assumes.
    cv::cvtColor(work, slic_input_, cv::COLOR_BGR2Lab);
    work_grey = work_grey_;
    slic_input = slic_input_;
  }
  const bool has_nodata = !nodata.empty();
  if (has_nodata) {
    nodata_work_.create(work_size, CV_8U);
    nodata_work_.setTo(0);
    for (int y = 0; y < height; ++y) {
      const std::uint8_t* in = nodata.ptr<std::uint8_t>(y);
      std::uint8_t* out = nodata_work_.ptr<std::uint8_t>(y >> level);
      for (int x = 0; x < width; ++x) {
        if (in[x]) out[x >> level] = 255;
      }
    }
  }

  // Superpixels.
  slic_.Run(slic_input, options.superpixel_size_px,
            static_cast<float>(options.superpixel_compactness), options.superpixel_iterations,
            kSlicMinElementPercent, &sp_labels_);
  // Compact the ids (the connectivity pass may leave gaps) in raster order of first appearance.
  int count = 0;
  {
    double max_label = 0;
    cv::minMaxLoc(sp_labels_, nullptr, &max_label);
    std::vector<int> remap(static_cast<std::size_t>(max_label) + 1, -1);
    for (int y = 0; y < sp_labels_.rows; ++y) {
      std::int32_t* row = sp_labels_.ptr<std::int32_t>(y);
      for (int x = 0; x < sp_labels_.cols; ++x) {
        int& id = remap[row[x]];
        if (id < 0) id = count++;
        row[x] = id;
      }
    }
  }

  // Descriptor maps (grey levels; see Node).
  work_grey.convertTo(grey_f_, CV_32F);
  cv::GaussianBlur(grey_f_, blur_, {0, 0}, kFineSigmaPx, 0, cv::BORDER_REFLECT_101);
  cv::absdiff(grey_f_, blur_, fine_texture_);
  // log(1 + energy): texture contrast matters as a ratio, and a grey level is the noise floor.
  fine_texture_ += 1.0;
  cv::log(fine_texture_, fine_texture_);
  // Context over about a superpixel (sigma = its size): two box passes approximate the Gaussian
  // at a cost independent of its width.
  const int box = static_cast<int>(std::lround(std::sqrt(
                      6.0 * options.superpixel_size_px * options.superpixel_size_px + 1.0))) |
                  1;
  auto smooth = [&](const cv::Mat& in, cv::Mat* out) {
    cv::blur(in, scratch_, {box, box}, {-1, -1}, cv::BORDER_REFLECT_101);
    cv::blur(scratch_, *out, {box, box}, {-1, -1}, cv::BORDER_REFLECT_101);
  };
  smooth(grey_f_, &smooth_);
  cv::subtract(grey_f_, smooth_, contrast_);
  cv::multiply(contrast_, contrast_, contrast_);
  smooth(contrast_, &contrast_);
  cv::sqrt(contrast_, contrast_);
  smooth(fine_texture_, &smooth_texture_);
  dims_ = intensity_channels_ + 4;
  for (int c = 0; c < intensity_channels_; ++c) {
    floor_sq_[c] = kIntensityFloorDn * kIntensityFloorDn;
  }
  floor_sq_[intensity_channels_] = kLogTextureFloor * kLogTextureFloor;
  floor_sq_[intensity_channels_ + 1] = kIntensityFloorDn * kIntensityFloorDn;
  floor_sq_[intensity_channels_ + 2] = kContrastFloorDn * kContrastFloorDn;
  floor_sq_[intensity_channels_ + 3] = kLogTextureFloor * kLogTextureFloor;

  // Group the pixels by superpixel (counting sort), for per-cell medians.
  const int pixels = work_size.area();
  cell_start_.assign(static_cast<std::size_t>(count) + 1, 0);
  for (int y = 0; y < work_size.height; ++y) {
    const std::int32_t* lab = sp_labels_.ptr<std::int32_t>(y);
    for (int x = 0; x < work_size.width; ++x) ++cell_start_[lab[x] + 1];
  }
  for (int i = 0; i < count; ++i) cell_start_[i + 1] += cell_start_[i];
  pixel_order_.resize(static_cast<std::size_t>(pixels));
  {
    std::vector<int> next(cell_start_.begin(), cell_start_.end() - 1);
    for (int y = 0; y < work_size.height; ++y) {
      const std::int32_t* lab = sp_labels_.ptr<std::int32_t>(y);
      for (int x = 0; x < work_size.width; ++x)
        pixel_order_[next[lab[x]]++] = y * work_size.width + x;
    }
  }

  nodes_.assign(static_cast<std::size_t>(count), Node{});
  parent_.resize(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) parent_[i] = i;
  alive_ = count;
  // Each cell's fine descriptors by median and MAD: they make a cell that straddles a boundary,
  // or holds a thin shore or shadow line, read as its majority, which is what it should merge
  // with; a mean and variance would make it a blend unlike either side. The coarse maps are
  // smooth within a cell, so their mean and variance serve.
  const std::uint8_t* intensity = slic_input.ptr<std::uint8_t>(0);
  const float* fine = fine_texture_.ptr<float>(0);
  const float* coarse[3] = {smooth_.ptr<float>(0), contrast_.ptr<float>(0),
                            smooth_texture_.ptr<float>(0)};
  const std::uint8_t* fill = has_nodata ? nodata_work_.ptr<std::uint8_t>(0) : nullptr;
  const int ic = intensity_channels_;
  for (int i = 0; i < count; ++i) {
    Node& node = nodes_[i];
    const int begin = cell_start_[i], end = cell_start_[i + 1];
    node.n = end - begin;
    values_.resize(static_cast<std::size_t>(end - begin));
    if (select_work_.size() < values_.size()) {
      select_work_.resize(values_.size());
      select_scratch_.resize(values_.size());
    }
    const int rank = (end - begin) / 2;  // the median's rank, as std::nth_element picks it
    for (int k = 0; k <= ic; ++k) {
      double median = 0, mad = 0;
      if (k < ic) {
        // Intensities are whole grey levels, and so are their deviations from a median: counts
        // per level select the same values as sorting, without the sort; only the levels the
        // cell holds (lo..hi) are scanned.
        std::array<int, 256> count_of{};
        int lo = 255, hi = 0;
        for (int p = begin; p < end; ++p) {
          const int v = intensity[pixel_order_[p] * ic + k];
          ++count_of[v];
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        const int median_level = RankedLevel(count_of, lo, hi, rank);
        const int reach = std::max(hi - median_level, median_level - lo);
        std::array<int, 256> deviation_count;
        for (int d = 0; d <= reach; ++d) {
          deviation_count[d] = median_level + d <= hi ? count_of[median_level + d] : 0;
          if (d > 0 && median_level - d >= lo) deviation_count[d] += count_of[median_level - d];
        }
        median = median_level;
        mad = RankedLevel(deviation_count, 0, reach, rank);
      } else {
        for (int p = begin; p < end; ++p) values_[p - begin] = fine[pixel_order_[p]];
        const int size = end - begin;
        median =
            RankedValue(values_.data(), size, rank, select_work_.data(), select_scratch_.data());
        for (float& v : values_) v = std::abs(v - static_cast<float>(median));
        mad = RankedValue(values_.data(), size, rank, select_work_.data(), select_scratch_.data());
      }
      const double sigma = kMadToSigma * mad;
      node.sum[k] = node.n * median;
      node.sum_sq[k] = node.n * (sigma * sigma + median * median);
    }
    for (int p = begin; p < end; ++p) {
      const int index = pixel_order_[p];
      for (int k = 0; k < 3; ++k) {
        const double v = coarse[k][index];
        node.sum[ic + 1 + k] += v;
        node.sum_sq[ic + 1 + k] += v * v;
      }
      if (fill != nullptr && fill[index]) node.nodata += 1;
    }
  }
  // Adjacency. Boundaries run for many pixels between the same two cells: skipping repeats of
  // the last pair seen in each direction keeps the edge list near the number of distinct pairs.
  std::vector<std::uint64_t> edges;
  std::uint64_t last_right = ~0ULL, last_down = ~0ULL;
  auto link = [&edges](int a, int b, std::uint64_t* last) {
    if (a == b) return;
    if (a > b) std::swap(a, b);
    const std::uint64_t key = static_cast<std::uint64_t>(a) << 32 | static_cast<std::uint64_t>(b);
    if (key == *last) return;
    *last = key;
    edges.push_back(key);
  };
  for (int y = 0; y < work_size.height; ++y) {
    const std::int32_t* lab = sp_labels_.ptr<std::int32_t>(y);
    const std::int32_t* down =
        y + 1 < work_size.height ? sp_labels_.ptr<std::int32_t>(y + 1) : nullptr;
    for (int x = 0; x < work_size.width; ++x) {
      if (x + 1 < work_size.width) link(lab[x], lab[x + 1], &last_right);
      if (down != nullptr) link(lab[x], down[x], &last_down);
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  for (const std::uint64_t e : edges) {
    const auto a = static_cast<int>(e >> 32);
    const auto b = static_cast<int>(e & 0xffffffffULL);
    nodes_[a].neighbours.push_back(b);
    nodes_[b].neighbours.push_back(a);
  }
  for (Node& node : nodes_) std::sort(node.neighbours.begin(), node.neighbours.end());

  // 1. By surroundings: builds the units' cores (a dune field's crests and troughs together)
  //    while cells near a boundary, whose surroundings blend both sides, stay apart.
  MergeBelow(options.context_merge_threshold, Scale::kCoarse, 1);
  // 2. By own pixels: the boundary cells join the core they resemble (their pixels match it
  //    closely; distinct units whose brightness ranges overlap match far less well).
  MergeBelow(options.pixel_merge_threshold, Scale::kFine, 1);
  // 3. Regions below the minimum size join their most similar neighbour.
  AbsorbSmall(std::ceil(static_cast<double>(options.min_region_px) / (factor * factor)));
  // 4. Down to the region budget, most similar pair first.
  MergeBelow(kInfinity, Scale::kEither, options.max_regions);

  // Final ids in raster order of first appearance, written at full resolution.
  std::vector<int> root_id(static_cast<std::size_t>(count), -1);
  std::vector<std::int32_t> superpixel_id(static_cast<std::size_t>(count), -1);
  int regions = 0;
  for (int y = 0; y < work_size.height; ++y) {
    const std::int32_t* lab = sp_labels_.ptr<std::int32_t>(y);
    for (int x = 0; x < work_size.width; ++x) {
      std::int32_t& sp = superpixel_id[lab[x]];
      if (sp >= 0) continue;
      int& id = root_id[Find(lab[x])];
      if (id < 0) id = regions++;
      sp = id;
    }
  }
  labels->create(height, width, CV_32S);
  for (int y = 0; y < height; ++y) {
    const std::int32_t* lab = sp_labels_.ptr<std::int32_t>(y >> level);
    std::int32_t* out = labels->ptr<std::int32_t>(y);
    for (int x = 0; x < width; ++x) out[x] = superpixel_id[lab[x >> level]];
  }
  return regions;
}

}  // namespace aeroasis::feature_detail
