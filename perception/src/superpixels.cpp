#include "superpixels.hpp"

#include <algorithm>
#include <cassert>
#include <cfloat>
#include <climits>

namespace aeroasis::feature_detail {

namespace {

// Float sums of whole numbers are exact, whatever their order, while every partial sum stays
// below this.
constexpr std::int64_t kExactFloatIntegers = std::int64_t{1} << 24;

struct AssignStep {
  const float* planes[3];
  const float* seed_colour[3];
  const float* seed_x;
  const float* seed_y;
  int seeds;
  int region_size;
  float xywt;  // the squared spatial scale: (region_size / ruler)^2
  int width, height;
  float* distance;
  std::int32_t* labels;
};

// One assignment sweep: each seed, in order, claims the pixels of its 2S x 2S window that are
// nearer to it than to every seed before it. The arithmetic is ximgproc's, operation for
// operation: colour distance summed channel by channel from zero, then the squared pixel
// distance over xywt; a tie keeps the earlier seed.
template <int kChannels>
__attribute__((always_inline)) inline void Assign(const AssignStep& s) {
  for (int n = 0; n < s.seeds; ++n) {
    const float sx = s.seed_x[n], sy = s.seed_y[n];
    const int y1 = std::max(0, static_cast<int>(sy) - s.region_size);
    const int y2 = std::min(s.height, static_cast<int>(sy) + s.region_size);
    const int x1 = std::max(0, static_cast<int>(sx) - s.region_size);
    const int x2 = std::min(s.width, static_cast<int>(sx) + s.region_size);
    float colour[kChannels];
    for (int b = 0; b < kChannels; ++b) colour[b] = s.seed_colour[b][n];
    const float xywt = s.xywt;
    for (int y = y1; y < y2; ++y) {
      const float dify = static_cast<float>(y) - sy;
      const float dify2 = dify * dify;
      const std::size_t row = static_cast<std::size_t>(y) * s.width;
      const float* __restrict p0 = s.planes[0] + row;
      const float* __restrict p1 = s.planes[kChannels > 1 ? 1 : 0] + row;
      const float* __restrict p2 = s.planes[kChannels > 2 ? 2 : 0] + row;
      float* __restrict dist = s.distance + row;
      std::int32_t* __restrict label = s.labels + row;
      for (int x = x1; x < x2; ++x) {
        float d = 0.0f;
        const float d0 = p0[x] - colour[0];
        d += d0 * d0;
        if constexpr (kChannels > 1) {
          const float d1 = p1[x] - colour[kChannels > 1 ? 1 : 0];
          d += d1 * d1;
        }
        if constexpr (kChannels > 2) {
          const float d2 = p2[x] - colour[kChannels > 2 ? 2 : 0];
          d += d2 * d2;
        }
        const float difx = static_cast<float>(x) - sx;
        d += (difx * difx + dify2) / xywt;
        const bool nearer = d < dist[x];
        dist[x] = nearer ? d : dist[x];
        label[x] = nearer ? n : label[x];
      }
    }
  }
}

void AssignPortable(const AssignStep& s, int channels) {
  if (channels == 3) {
    Assign<3>(s);
  } else {
    Assign<1>(s);
  }
}

__attribute__((target("avx2"))) void AssignAvx2(const AssignStep& s, int channels) {
  if (channels == 3) {
    Assign<3>(s);
  } else {
    Assign<1>(s);
  }
}

__attribute__((target("avx512f,avx512vl,avx512bw,avx512dq"))) void AssignAvx512(const AssignStep& s,
                                                                                int channels) {
  if (channels == 3) {
    Assign<3>(s);
  } else {
    Assign<1>(s);
  }
}

// The squared gradient magnitude summed over the channels at (x, y): central differences
// (ximgproc's Sobel of aperture 1) with reflected borders; whole numbers, so exact as floats.
int EdgeMagnitude(const std::vector<std::uint8_t>& pixels, int width, int height, int channels,
                  int x, int y) {
  auto reflect = [](int i, int n) {
    if (n == 1) return 0;
    if (i < 0) return -i;
    if (i >= n) return 2 * n - 2 - i;
    return i;
  };
  const int xl = reflect(x - 1, width), xr = reflect(x + 1, width);
  const int yu = reflect(y - 1, height), yd = reflect(y + 1, height);
  auto at = [&](int px, int py, int b) {
    return static_cast<int>(pixels[(static_cast<std::size_t>(py) * width + px) * channels + b]);
  };
  int sum = 0;
  for (int b = 0; b < channels; ++b) {
    const int dx = at(xr, y, b) - at(xl, y, b);
    const int dy = at(x, yd, b) - at(x, yu, b);
    sum += dx * dx + dy * dy;
  }
  return sum;
}

}  // namespace

std::vector<SlicKernel> AvailableSlicKernels() {
  std::vector<SlicKernel> kernels;
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq")) {
    kernels.push_back(SlicKernel::kAvx512);
  }
  if (__builtin_cpu_supports("avx2")) kernels.push_back(SlicKernel::kAvx2);
  kernels.push_back(SlicKernel::kPortable);
  return kernels;
}

void SlicSuperpixels::SeedGrid(int region_size) {
  // ximgproc's grid: strips of the region size, the rounding error spread over the strips (by
  // whole pixels per strip, truncated), a seed at each strip's centre. A seed that would fall
  // off the image is skipped, leaving a zero seed at the list's end, as in ximgproc.
  const int xstrips =
      static_cast<int>(0.5f + static_cast<float>(width_) / static_cast<float>(region_size));
  const int ystrips =
      static_cast<int>(0.5f + static_cast<float>(height_) / static_cast<float>(region_size));
  assert(xstrips > 0 && ystrips > 0 && "the image is smaller than half a superpixel");
  const int xerr = width_ - region_size * xstrips;
  const int yerr = height_ - region_size * ystrips;
  const float xerr_per_strip = static_cast<float>(xerr) / static_cast<float>(xstrips);
  const float yerr_per_strip = static_cast<float>(yerr) / static_cast<float>(ystrips);
  const int offset = region_size / 2;
  const int seeds = xstrips * ystrips;
  for (int b = 0; b < channels_; ++b) seed_colour_[b].assign(static_cast<std::size_t>(seeds), 0);
  seed_x_.assign(static_cast<std::size_t>(seeds), 0);
  seed_y_.assign(static_cast<std::size_t>(seeds), 0);
  int n = 0;
  for (int sy = 0; sy < ystrips; ++sy) {
    const int y = sy * region_size + offset + sy * static_cast<int>(yerr_per_strip);
    if (y > height_ - 1) continue;
    for (int sx = 0; sx < xstrips; ++sx) {
      const int x = sx * region_size + offset + sx * static_cast<int>(xerr_per_strip);
      if (x > width_ - 1) continue;
      const std::size_t at = static_cast<std::size_t>(y) * width_ + x;
      for (int b = 0; b < channels_; ++b) seed_colour_[b][n] = planes_[b][at];
      seed_x_[n] = static_cast<float>(x);
      seed_y_[n] = static_cast<float>(y);
      ++n;
    }
  }
}

void SlicSuperpixels::PerturbSeeds() {
  // Each seed moves to the lowest gradient of its 8 neighbours (strictly lower than the best so
  // far, in ximgproc's neighbour order) -- but, as in ximgproc, only when the move changes both
  // coordinates.
  constexpr int kDx[8] = {-1, -1, 0, 1, 1, 1, 0, -1};
  constexpr int kDy[8] = {0, -1, -1, -1, 0, 1, 1, 1};
  for (std::size_t n = 0; n < seed_x_.size(); ++n) {
    const int ox = static_cast<int>(seed_x_[n]);
    const int oy = static_cast<int>(seed_y_[n]);
    int bx = ox, by = oy;
    int best = EdgeMagnitude(pixels_, width_, height_, channels_, ox, oy);
    for (int i = 0; i < 8; ++i) {
      const int nx = ox + kDx[i], ny = oy + kDy[i];
      if (nx < 0 || nx >= width_ || ny < 0 || ny >= height_) continue;
      const int e = EdgeMagnitude(pixels_, width_, height_, channels_, nx, ny);
      if (e < best) {
        best = e;
        bx = nx;
        by = ny;
      }
    }
    if (bx != ox && by != oy) {
      seed_x_[n] = static_cast<float>(bx);
      seed_y_[n] = static_cast<float>(by);
      const std::size_t at = static_cast<std::size_t>(by) * width_ + bx;
      for (int b = 0; b < channels_; ++b) seed_colour_[b][n] = planes_[b][at];
    }
  }
}

void SlicSuperpixels::UpdateCentres() {
  const std::size_t seeds = seed_x_.size();
  count_.assign(seeds, 0);
  sum_x_.assign(seeds, 0);
  sum_y_.assign(seeds, 0);
  for (int b = 0; b < channels_; ++b) sum_[b].assign(seeds, 0);
  // Along runs of one label: the run's sums in registers, added to the seed's once.
  for (int y = 0; y < height_; ++y) {
    const std::int32_t* label = labels_.data() + static_cast<std::size_t>(y) * width_;
    const std::uint8_t* px = pixels_.data() + static_cast<std::size_t>(y) * width_ * channels_;
    for (int x = 0; x < width_;) {
      const auto k = static_cast<std::size_t>(label[x]);
      int end = x + 1;
      while (end < width_ && label[end] == label[x]) ++end;
      const std::int64_t len = end - x;
      count_[k] += static_cast<int>(len);
      sum_x_[k] += (x + end - 1) * len / 2;
      sum_y_[k] += y * len;
      for (int b = 0; b < channels_; ++b) {
        std::int64_t sum = 0;
        for (int i = x; i < end; ++i) sum += px[i * channels_ + b];
        sum_[b][k] += sum;
      }
      x = end;
    }
  }
  bool exact = true;
  for (std::size_t k = 0; k < seeds; ++k) {
    exact = exact && sum_x_[k] < kExactFloatIntegers && sum_y_[k] < kExactFloatIntegers;
    for (int b = 0; b < channels_; ++b) exact = exact && sum_[b][k] < kExactFloatIntegers;
  }
  if (exact) {
    for (std::size_t k = 0; k < seeds; ++k) {
      const float n = static_cast<float>(std::max(count_[k], 1));
      for (int b = 0; b < channels_; ++b) {
        seed_colour_[b][k] = static_cast<float>(sum_[b][k]) / n;
      }
      seed_x_[k] = static_cast<float>(sum_x_[k]) / n;
      seed_y_[k] = static_cast<float>(sum_y_[k]) / n;
    }
    return;
  }
  // Sums beyond float's whole numbers round, so their order matters: ximgproc's, column by
  // column, top to bottom.
  std::vector<float> fsum[3], fx(seeds, 0.0f), fy(seeds, 0.0f);
  for (int b = 0; b < channels_; ++b) fsum[b].assign(seeds, 0.0f);
  for (int x = 0; x < width_; ++x) {
    for (int y = 0; y < height_; ++y) {
      const std::size_t at = static_cast<std::size_t>(y) * width_ + x;
      const auto k = static_cast<std::size_t>(labels_[at]);
      for (int b = 0; b < channels_; ++b) fsum[b][k] += pixels_[at * channels_ + b];
      fx[k] += static_cast<float>(x);
      fy[k] += static_cast<float>(y);
    }
  }
  for (std::size_t k = 0; k < seeds; ++k) {
    const float n = static_cast<float>(std::max(count_[k], 1));
    for (int b = 0; b < channels_; ++b) seed_colour_[b][k] = fsum[b][k] / n;
    seed_x_[k] = fx[k] / n;
    seed_y_[k] = fy[k] / n;
  }
}

void SlicSuperpixels::EnforceConnectivity(int min_element_percent, std::int32_t* out) {
  // ximgproc's pass: components (4-connected) numbered in raster order of their first pixel; one
  // no larger than a fraction of the mean superpixel area takes the label of the last labelled
  // 4-neighbour (left, up, right, down) of its first pixel -- or, with none, the one the previous
  // component found -- and its number is reused.
  const int size = width_ * height_;
  const auto seeds = static_cast<int>(seed_x_.size());
  const int mean_area = size / seeds;
  const int divisor = static_cast<int>(100.0f / static_cast<float>(min_element_percent) + 0.5f);
  const int min_size = std::max(3, mean_area / divisor);
  std::fill(out, out + size, INT_MAX);
  queue_.resize(static_cast<std::size_t>(size));
  int label = 0, adjacent = 0;
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      const int start = y * width_ + x;
      if (out[start] != INT_MAX) continue;
      out[start] = label;
      if (x > 0 && out[start - 1] != INT_MAX) adjacent = out[start - 1];
      if (y > 0 && out[start - width_] != INT_MAX) adjacent = out[start - width_];
      if (x + 1 < width_ && out[start + 1] != INT_MAX) adjacent = out[start + 1];
      if (y + 1 < height_ && out[start + width_] != INT_MAX) adjacent = out[start + width_];
      const std::int32_t own = labels_[start];
      queue_[0] = start;
      int count = 1;
      for (int c = 0; c < count; ++c) {
        const int p = queue_[c];
        const int px = p % width_, py = p / width_;
        auto visit = [&](int q) {
          if (out[q] == INT_MAX && labels_[q] == own) {
            queue_[count++] = q;
            out[q] = label;
          }
        };
        if (px > 0) visit(p - 1);
        if (py > 0) visit(p - width_);
        if (px + 1 < width_) visit(p + 1);
        if (py + 1 < height_) visit(p + width_);
      }
      if (count <= min_size) {
        for (int c = 0; c < count; ++c) out[queue_[c]] = adjacent;
        --label;
      }
      ++label;
    }
  }
}

void SlicSuperpixels::Run(const cv::Mat& image, int region_size, float ruler, int iterations,
                          int min_element_percent, cv::Mat* labels, SlicKernel kernel) {
  assert(image.type() == CV_8UC1 || image.type() == CV_8UC3);
  assert(region_size > 0 && iterations >= 0);
  assert(min_element_percent >= 0 && min_element_percent <= 100);
  width_ = image.cols;
  height_ = image.rows;
  channels_ = image.channels();
  const std::size_t pixels = static_cast<std::size_t>(width_) * height_;
  pixels_.resize(pixels * channels_);
  for (int b = 0; b < channels_; ++b) planes_[b].resize(pixels);
  for (int y = 0; y < height_; ++y) {
    const std::uint8_t* in = image.ptr<std::uint8_t>(y);
    const std::size_t row = static_cast<std::size_t>(y) * width_;
    std::copy(in, in + static_cast<std::size_t>(width_) * channels_,
              pixels_.begin() + static_cast<std::ptrdiff_t>(row * channels_));
    for (int x = 0; x < width_; ++x) {
      for (int b = 0; b < channels_; ++b) {
        planes_[b][row + x] = static_cast<float>(in[x * channels_ + b]);
      }
    }
  }
  SeedGrid(region_size);
  PerturbSeeds();

  labels_.assign(pixels, 0);
  distance_.resize(pixels);
  const float scale = static_cast<float>(region_size) / ruler;
  AssignStep step{};
  for (int b = 0; b < 3; ++b) {
    step.planes[b] = planes_[std::min(b, channels_ - 1)].data();
    step.seed_colour[b] = seed_colour_[std::min(b, channels_ - 1)].data();
  }
  step.seed_x = seed_x_.data();
  step.seed_y = seed_y_.data();
  step.seeds = static_cast<int>(seed_x_.size());
  step.region_size = region_size;
  step.xywt = scale * scale;
  step.width = width_;
  step.height = height_;
  step.distance = distance_.data();
  step.labels = labels_.data();
  for (int it = 0; it < iterations; ++it) {
    std::fill(distance_.begin(), distance_.end(), FLT_MAX);
    switch (kernel) {
      case SlicKernel::kAvx512:
        AssignAvx512(step, channels_);
        break;
      case SlicKernel::kAvx2:
        AssignAvx2(step, channels_);
        break;
      case SlicKernel::kPortable:
        AssignPortable(step, channels_);
        break;
    }
    UpdateCentres();
  }

  labels->create(height_, width_, CV_32S);
  assert(labels->isContinuous());
  std::int32_t* out = labels->ptr<std::int32_t>(0);
  if (min_element_percent == 0) {
    std::copy(labels_.begin(), labels_.end(), out);
    return;
  }
  EnforceConnectivity(min_element_percent, out);
}

}  // namespace aeroasis::feature_detail
