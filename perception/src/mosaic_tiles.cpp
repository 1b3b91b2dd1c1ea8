#include "mosaic_tiles.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <climits>
#include <cmath>
#include <fstream>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace aeroasis::mosaic_internal {
namespace {

int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

std::filesystem::path TilePath(const std::filesystem::path& dir, int generation,
                               const TileKey& key) {
  return dir / fmt::format("tile_g{}_{}_{}.f16", generation, key.col, key.row);
}

}  // namespace

TileStore::TileStore(int tile_px, int max_cached, std::filesystem::path dir)
    : tile_px_(tile_px), max_cached_(std::max(1, max_cached)), dir_(std::move(dir)) {
  assert(tile_px_ >= 16);
}

TileStore::~TileStore() {
  std::error_code ec;
  for (const TileKey& k : on_disk_) std::filesystem::remove(PathOf(k), ec);
}

std::filesystem::path TileStore::PathOf(const TileKey& key) const {
  return TilePath(dir_, generation_, key);
}

void TileStore::Write(const TileKey& key, const cv::Mat& data) {
  cv::Mat half;
  data.convertTo(half, CV_16FC4);
  std::ofstream out(PathOf(key), std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(half.data),
            static_cast<std::streamsize>(half.total() * half.elemSize()));
  if (!out && error_.empty()) {
    error_ = fmt::format("{}: cannot write a mosaic tile", PathOf(key).string());
  }
  on_disk_.insert(key);
  ++written_;
}

cv::Mat TileStore::Read(const TileKey& key) {
  cv::Mat half(tile_px_, tile_px_, CV_16FC4);
  std::ifstream in(PathOf(key), std::ios::binary);
  in.read(reinterpret_cast<char*>(half.data),
          static_cast<std::streamsize>(half.total() * half.elemSize()));
  if (!in) {
    if (error_.empty()) error_ = fmt::format("{}: cannot read a mosaic tile", PathOf(key).string());
    return cv::Mat(tile_px_, tile_px_, CV_32FC4, cv::Scalar::all(0));
  }
  ++read_;
  cv::Mat data;
  half.convertTo(data, CV_32FC4);
  return data;
}

void TileStore::EvictOne() {
  assert(!lru_.empty());
  const TileKey victim = lru_.back();
  auto it = cache_.find(victim);
  assert(it != cache_.end());
  if (it->second.dirty || !on_disk_.count(victim)) Write(victim, it->second.data);
  lru_.pop_back();
  cache_.erase(it);
}

cv::Mat& TileStore::Acquire(const TileKey& key) {
  auto it = cache_.find(key);
  if (it != cache_.end()) {
    lru_.splice(lru_.begin(), lru_, it->second.lru);
    it->second.dirty = true;  // callers acquire to write, or to read right away
    return it->second.data;
  }
  while (static_cast<int>(cache_.size()) >= max_cached_) EvictOne();
  Entry e;
  if (on_disk_.count(key)) {
    e.data = Read(key);
  } else {
    e.data = cv::Mat(tile_px_, tile_px_, CV_32FC4, cv::Scalar::all(0));
  }
  keys_.insert(key);
  lru_.push_front(key);
  e.lru = lru_.begin();
  auto [inserted, ok] = cache_.emplace(key, std::move(e));
  assert(ok);
  max_resident_ = std::max(max_resident_, static_cast<int>(cache_.size()));
  return inserted->second.data;
}

void TileStore::Splat(const cv::Mat& bgr, const cv::Mat& weight, float gain,
                      const cv::Matx33d& global_from_image, const cv::Rect& global_bounds) {
  assert(bgr.type() == CV_8UC3 && weight.type() == CV_32F && bgr.size() == weight.size());
  if (global_bounds.empty()) return;
  const int t = tile_px_;
  const int c0 = FloorDiv(global_bounds.x, t);
  const int c1 = FloorDiv(global_bounds.x + global_bounds.width - 1, t);
  const int r0 = FloorDiv(global_bounds.y, t);
  const int r1 = FloorDiv(global_bounds.y + global_bounds.height - 1, t);
  // The parts of the tiles the frame covers. Colour and weight are warped apart: 8-bit colour
  // warps several times faster than a float image, and the frame's own edge (where colour meets
  // the black border) has no weight.
  struct Part {
    TileKey key;
    cv::Rect rect;  // in the global grid
    cv::Mat colour;
    cv::Mat weight;
    bool empty = true;
    cv::Mat tile;  // shares the tile's pixels
  };
  std::vector<Part> parts;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const cv::Rect part = cv::Rect(c * t, r * t, t, t) & global_bounds;
      if (!part.empty()) parts.push_back({{c, r}, part, {}, {}, true, {}});
    }
  }
  const auto warp = [&](Part& p) {
    // Image pixel -> pixel of the part.
    const cv::Mat m(cv::Matx33d(1, 0, -p.rect.x, 0, 1, -p.rect.y, 0, 0, 1) * global_from_image);
    cv::warpPerspective(weight, p.weight, m, p.rect.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                        0);
    p.empty = cv::countNonZero(p.weight) == 0;
    if (!p.empty) {
      cv::warpPerspective(bgr, p.colour, m, p.rect.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                          cv::Scalar::all(0));
    }
  };
  const auto accumulate = [&](Part& p) {
    const int ox = p.rect.x - p.key.col * t, oy = p.rect.y - p.key.row * t;
    for (int y = 0; y < p.rect.height; ++y) {
      const float* wy = p.weight.ptr<float>(y);
      const cv::Vec3b* cy = p.colour.ptr<cv::Vec3b>(y);
      cv::Vec4f* ty = p.tile.ptr<cv::Vec4f>(oy + y) + ox;
      for (int x = 0; x < p.rect.width; ++x) {
        const float wx = wy[x];
        if (wx <= 0) continue;
        const float k = wx * gain;
        ty[x][0] += k * cy[x][0];
        ty[x][1] += k * cy[x][1];
        ty[x][2] += k * cy[x][2];
        ty[x][3] += wx;
      }
    }
  };
  // Warping and adding run over the parts in parallel (OpenCV's threads); fetching the tiles
  // (the cache, the disk) does not. With fewer cache places than parts, one part at a time.
  if (static_cast<int>(parts.size()) <= max_cached_) {
    cv::parallel_for_(cv::Range(0, static_cast<int>(parts.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) warp(parts[static_cast<std::size_t>(i)]);
    });
    for (Part& p : parts) {
      if (!p.empty) p.tile = Acquire(p.key);
    }
    cv::parallel_for_(cv::Range(0, static_cast<int>(parts.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) {
        Part& p = parts[static_cast<std::size_t>(i)];
        if (!p.empty) accumulate(p);
      }
    });
  } else {
    for (Part& p : parts) {
      warp(p);
      if (p.empty) continue;
      p.tile = Acquire(p.key);
      accumulate(p);
      p = Part{};  // release the patches
    }
  }
}

void TileStore::ForEach(const std::function<void(const TileKey&, const cv::Mat&)>& visit) {
  std::vector<TileKey> keys(keys_.begin(), keys_.end());
  // Resident tiles first, so that a full cache is not cycled through the disk for nothing.
  std::stable_partition(keys.begin(), keys.end(),
                        [&](const TileKey& k) { return cache_.count(k) > 0; });
  for (const TileKey& k : keys) visit(k, Acquire(k));
}

cv::Rect TileStore::Bounds() const {
  if (keys_.empty()) return {};
  int c0 = INT_MAX, c1 = INT_MIN, r0 = INT_MAX, r1 = INT_MIN;
  for (const TileKey& k : keys_) {
    c0 = std::min(c0, k.col);
    c1 = std::max(c1, k.col);
    r0 = std::min(r0, k.row);
    r1 = std::max(r1, k.row);
  }
  return {c0 * tile_px_, r0 * tile_px_, (c1 - c0 + 1) * tile_px_, (r1 - r0 + 1) * tile_px_};
}

void TileStore::Coarsen() {
  // Everything to disk first: the old level is then read back child by child.
  for (auto& [key, entry] : cache_) {
    if (entry.dirty || !on_disk_.count(key)) Write(key, entry.data);
  }
  cache_.clear();
  lru_.clear();
  std::unordered_map<TileKey, std::vector<TileKey>, TileKeyHash> parents;
  for (const TileKey& k : keys_) {
    parents[{FloorDiv(k.col, 2), FloorDiv(k.row, 2)}].push_back(k);
  }
  const int old_generation = generation_;
  std::unordered_set<TileKey, TileKeyHash> old_on_disk;
  old_on_disk.swap(on_disk_);
  keys_.clear();
  ++generation_;
  const int t = tile_px_;
  cv::Mat big(2 * t, 2 * t, CV_32FC4);
  cv::Mat small;
  for (const auto& [parent, children] : parents) {
    big.setTo(cv::Scalar::all(0));
    for (const TileKey& child : children) {
      const int qx = child.col - 2 * parent.col;
      const int qy = child.row - 2 * parent.row;
      cv::Mat half(t, t, CV_16FC4);
      const auto path = TilePath(dir_, old_generation, child);
      std::ifstream in(path, std::ios::binary);
      in.read(reinterpret_cast<char*>(half.data),
              static_cast<std::streamsize>(half.total() * half.elemSize()));
      if (!in && error_.empty()) error_ = path.string() + ": cannot read a mosaic tile";
      ++read_;
      in.close();
      std::error_code ec;
      std::filesystem::remove(path, ec);
      old_on_disk.erase(child);
      cv::Mat data;
      half.convertTo(data, CV_32FC4);
      data.copyTo(big(cv::Rect(qx * t, qy * t, t, t)));
    }
    // Area averaging of the sums and of the weights alike keeps the weighted mean.
    cv::resize(big, small, cv::Size(t, t), 0, 0, cv::INTER_AREA);
    small.copyTo(Acquire(parent));
  }
  assert(old_on_disk.empty());
}

void TileStore::Clear() {
  std::error_code ec;
  for (const TileKey& k : on_disk_) std::filesystem::remove(PathOf(k), ec);
  on_disk_.clear();
  cache_.clear();
  lru_.clear();
  keys_.clear();
  ++generation_;
}

}  // namespace aeroasis::mosaic_internal
