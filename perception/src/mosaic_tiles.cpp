#include "mosaic_tiles.hpp"

#include <fmt/format.h>
#include <sys/mman.h>

#include <algorithm>
#include <cassert>
#include <climits>
#include <cmath>
#include <cstdlib>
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

// The bounding box (pixel rectangle, a pixel of margin for the interpolation) of the part of the
// convex polygon `poly` inside `rect`; empty when they do not meet. Sutherland-Hodgman clipping
// against the rectangle's four sides.
cv::Rect ClippedBounds(const std::vector<cv::Point2d>& poly, const cv::Rect& rect) {
  std::vector<cv::Point2d> in = poly, out;
  const double x0 = rect.x - 1.0, y0 = rect.y - 1.0;
  const double x1 = rect.x + rect.width + 1.0, y1 = rect.y + rect.height + 1.0;
  // Each side keeps the points where inside(p) >= 0, and adds where an edge crosses it.
  for (int side = 0; side < 4 && !in.empty(); ++side) {
    const auto inside = [&](const cv::Point2d& p) {
      switch (side) {
        case 0:
          return p.x - x0;
        case 1:
          return x1 - p.x;
        case 2:
          return p.y - y0;
        default:
          return y1 - p.y;
      }
    };
    out.clear();
    for (std::size_t i = 0; i < in.size(); ++i) {
      const cv::Point2d& p = in[i];
      const cv::Point2d& q = in[(i + 1) % in.size()];
      const double dp = inside(p), dq = inside(q);
      if (dp >= 0) out.push_back(p);
      if ((dp >= 0) != (dq >= 0)) out.push_back(p + (q - p) * (dp / (dp - dq)));
    }
    in.swap(out);
  }
  if (in.empty()) return {};
  double bx0 = in[0].x, bx1 = in[0].x, by0 = in[0].y, by1 = in[0].y;
  for (const cv::Point2d& p : in) {
    bx0 = std::min(bx0, p.x);
    bx1 = std::max(bx1, p.x);
    by0 = std::min(by0, p.y);
    by1 = std::max(by1, p.y);
  }
  const cv::Rect box(
      cv::Point(static_cast<int>(std::floor(bx0)) - 1, static_cast<int>(std::floor(by0)) - 1),
      cv::Point(static_cast<int>(std::ceil(bx1)) + 2, static_cast<int>(std::ceil(by1)) + 2));
  return box & rect;
}

// A weight table padded for Sample: a zero before it and two after.
std::vector<float> Padded(const std::vector<float>& table) {
  std::vector<float> padded(table.size() + 3, 0.0F);
  std::copy(table.begin(), table.end(), padded.begin() + 1);
  return padded;
}

// The table (of n entries, Padded) at a fractional position, interpolated linearly, zero beyond
// its ends: what bilinear warping of the weight image with a zero border gives, one axis at a
// time (bilinear interpolation of a separable product is the product of the linear ones).
// Without branches: positions are clamped to [-1, n], where the padding is zero.
inline float Sample(const float* padded, int n, float at) {
  const float a = std::min(std::max(at, -1.0F), static_cast<float>(n)) + 1.0F;  // [0, n + 1]
  const int j = static_cast<int>(a);
  const float f = a - static_cast<float>(j);
  return padded[j] + f * (padded[j + 1] - padded[j]);
}

}  // namespace

TileStore::TileStore(int tile_px, int max_cached, std::filesystem::path dir)
    : tile_px_(tile_px),
      max_cached_(std::max(1, max_cached)),
      slots_(static_cast<std::size_t>(tile_px) * static_cast<std::size_t>(tile_px) * 16),
      dir_(std::move(dir)) {
  assert(tile_px_ >= 16);
}

namespace {
constexpr std::size_t kHugePage = 2U << 20U;  // x86-64's transparent huge page
constexpr std::size_t RoundUp(std::size_t n, std::size_t to) { return (n + to - 1) / to * to; }
}  // namespace

void AdviseHugePages(void* data, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  const auto begin = RoundUp(reinterpret_cast<std::uintptr_t>(data), kHugePage);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) / kHugePage * kHugePage;
  // Advice only: where the kernel refuses it, the memory works as before.
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

SlotAllocator::SlotAllocator(std::size_t slot_bytes)
    : slot_bytes_(RoundUp(slot_bytes, 64)),
      // At least 16 slots a block, a whole number of huge pages.
      block_bytes_(RoundUp(16 * slot_bytes_, kHugePage)) {}

SlotAllocator::~SlotAllocator() {
  for (void* b : blocks_) std::free(b);
}

// OpenCV's "compute the step" marker for a user-given buffer (CV_AUTOSTEP of its C API).
constexpr std::size_t kAutoStep = 0x7fffffff;

cv::UMatData* SlotAllocator::allocate(int dims, const int* sizes, int type, void* data0,
                                      std::size_t* step, cv::AccessFlag, cv::UMatUsageFlags) const {
  std::size_t total = CV_ELEM_SIZE(type);
  for (int i = dims - 1; i >= 0; --i) {
    if (step != nullptr) {
      if (data0 != nullptr && step[i] != kAutoStep) {
        assert(total <= step[i]);
        total = step[i];
      } else {
        step[i] = total;
      }
    }
    total *= static_cast<std::size_t>(sizes[i]);
  }
  auto* u = new cv::UMatData(this);
  u->size = total;
  if (data0 != nullptr) {
    u->data = u->origdata = static_cast<std::uint8_t*>(data0);
    u->flags |= cv::UMatData::USER_ALLOCATED;
    return u;
  }
  if (RoundUp(total, 64) != slot_bytes_) {
    u->data = u->origdata = static_cast<std::uint8_t*>(cv::fastMalloc(total));
    return u;
  }
  const std::lock_guard lock(mutex_);
  if (free_.empty()) {
    void* block = std::aligned_alloc(kHugePage, block_bytes_);
    if (block == nullptr) throw std::bad_alloc();
    AdviseHugePages(block, block_bytes_);
    blocks_.push_back(block);
    for (std::size_t off = 0; off + slot_bytes_ <= block_bytes_; off += slot_bytes_) {
      free_.push_back(static_cast<std::uint8_t*>(block) + off);
    }
  }
  u->data = u->origdata = free_.back();
  free_.pop_back();
  u->userdata = const_cast<SlotAllocator*>(this);  // marks a slot
  return u;
}

bool SlotAllocator::allocate(cv::UMatData* u, cv::AccessFlag, cv::UMatUsageFlags) const {
  return u != nullptr;
}

void SlotAllocator::deallocate(cv::UMatData* u) const {
  if (u == nullptr) return;
  assert(u->urefcount == 0 && u->refcount == 0);
  if (!(u->flags & cv::UMatData::USER_ALLOCATED)) {
    if (u->userdata == this) {
      const std::lock_guard lock(mutex_);
      free_.push_back(u->origdata);
    } else {
      cv::fastFree(u->origdata);
    }
    u->origdata = nullptr;
  }
  delete u;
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

cv::Mat TileStore::NewTile() {
  cv::Mat tile;
  tile.allocator = &slots_;
  tile.create(tile_px_, tile_px_, CV_32FC4);
  return tile;
}

void TileStore::Read(const TileKey& key, cv::Mat* into) {
  cv::Mat half(tile_px_, tile_px_, CV_16FC4);
  std::ifstream in(PathOf(key), std::ios::binary);
  in.read(reinterpret_cast<char*>(half.data),
          static_cast<std::streamsize>(half.total() * half.elemSize()));
  if (!in) {
    if (error_.empty()) error_ = fmt::format("{}: cannot read a mosaic tile", PathOf(key).string());
    into->setTo(cv::Scalar::all(0));
    return;
  }
  ++read_;
  half.convertTo(*into, CV_32FC4);  // into its own buffer: same size and type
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
  e.data = NewTile();
  if (on_disk_.count(key)) {
    Read(key, &e.data);
  } else {
    e.data.setTo(cv::Scalar::all(0));
  }
  keys_.insert(key);
  lru_.push_front(key);
  e.lru = lru_.begin();
  auto [inserted, ok] = cache_.emplace(key, std::move(e));
  assert(ok);
  max_resident_ = std::max(max_resident_, static_cast<int>(cache_.size()));
  return inserted->second.data;
}

void TileStore::Splat(const cv::Mat& bgr, const std::vector<float>& weight_x,
                      const std::vector<float>& weight_y, float gain,
                      const RadialVignetting* vignetting, const cv::Matx33d& global_from_image,
                      const cv::Rect& global_bounds) {
  assert(bgr.type() == CV_8UC3 && static_cast<int>(weight_x.size()) == bgr.cols &&
         static_cast<int>(weight_y.size()) == bgr.rows);
  if (global_bounds.empty()) return;
  const int t = tile_px_;
  const int c0 = FloorDiv(global_bounds.x, t);
  const int c1 = FloorDiv(global_bounds.x + global_bounds.width - 1, t);
  const int r0 = FloorDiv(global_bounds.y, t);
  const int r1 = FloorDiv(global_bounds.y + global_bounds.height - 1, t);
  // The parts of the tiles the frame covers: blocks of kBlock px of each tile, cut down to where
  // the frame's footprint (a convex quadrilateral) lands in them, so that a footprint at an angle
  // to the grid costs nothing in the blocks it does not reach.
  constexpr int kBlock = 64;
  std::vector<cv::Point2d> footprint;
  for (const cv::Vec3d& c :
       {cv::Vec3d(-0.5, -0.5, 1), cv::Vec3d(bgr.cols - 0.5, -0.5, 1),
        cv::Vec3d(bgr.cols - 0.5, bgr.rows - 0.5, 1), cv::Vec3d(-0.5, bgr.rows - 0.5, 1)}) {
    const cv::Vec3d g = global_from_image * c;
    footprint.emplace_back(g[0] / g[2], g[1] / g[2]);
  }
  struct Part {
    TileKey key;
    cv::Rect rect;   // in the global grid
    cv::Mat weight;  // CV_32F
    cv::Mat source;  // CV_32FC2: where each pixel comes from in the image
    bool empty = true;
    cv::Mat tile;  // shares the tile's pixels
  };
  std::vector<Part> parts;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      for (int by = 0; by < t; by += kBlock) {
        for (int bx = 0; bx < t; bx += kBlock) {
          const cv::Rect block(c * t + bx, r * t + by, std::min(kBlock, t - bx),
                               std::min(kBlock, t - by));
          const cv::Rect in_bounds = block & global_bounds;
          if (in_bounds.empty()) continue;
          const cv::Rect part = ClippedBounds(footprint, in_bounds);
          if (!part.empty()) parts.push_back({{c, r}, part, {}, {}, true, {}});
        }
      }
    }
  }
  // Global grid pixel -> image pixel, scaled so that the pixels the image's ground plane
  // projects to come out with w > 0 (a homography's projective scale is arbitrary, its sign
  // included).
  const cv::Vec3d centre = global_from_image * cv::Vec3d(bgr.cols / 2.0, bgr.rows / 2.0, 1.0);
  const cv::Matx33d image_from_global = global_from_image.inv() * (centre[2] < 0 ? -1.0 : 1.0);
  const std::vector<float> padded_x = Padded(weight_x), padded_y = Padded(weight_y);
  // The weight is separable, so it is evaluated where each pixel comes from rather than warped
  // as an image: the product of the two factors, each interpolated linearly, is exactly what
  // bilinear warping of the weight image gives.
  const auto locate = [&](Part& p) {
    const cv::Matx33d& n = image_from_global;
    p.weight.create(p.rect.size(), CV_32F);
    p.source.create(p.rect.size(), CV_32FC2);
    const auto n00 = static_cast<float>(n(0, 0)), n10 = static_cast<float>(n(1, 0)),
               n20 = static_cast<float>(n(2, 0));
    bool any = false;
    for (int y = 0; y < p.rect.height; ++y) {
      const double gy = p.rect.y + y;
      const double gx = p.rect.x;
      // Image coordinates of global pixel (gx + x, gy): n * (gx + x, gy, 1), projected; a
      // pixel with w <= 0 (beyond the horizon, which no part reaches) is sent off the image.
      const auto u0 = static_cast<float>(n(0, 0) * gx + n(0, 1) * gy + n(0, 2));
      const auto v0 = static_cast<float>(n(1, 0) * gx + n(1, 1) * gy + n(1, 2));
      const auto w0 = static_cast<float>(n(2, 0) * gx + n(2, 1) * gy + n(2, 2));
      auto* uv = p.source.ptr<cv::Vec2f>(y);
      for (int x = 0; x < p.rect.width; ++x) {
        const float fx = static_cast<float>(x);
        const float w = w0 + n20 * fx;
        const float inv = 1.0F / std::max(w, 1e-12F);
        const bool ahead = w > 0;
        uv[x][0] = ahead ? (u0 + n00 * fx) * inv : -2.0F;
        uv[x][1] = ahead ? (v0 + n10 * fx) * inv : -2.0F;
      }
      float* row = p.weight.ptr<float>(y);
      for (int x = 0; x < p.rect.width; ++x) {
        const float k = Sample(padded_x.data(), bgr.cols, uv[x][0]) *
                        Sample(padded_y.data(), bgr.rows, uv[x][1]);
        row[x] = k;
        any = any || k > 0;
      }
    }
    p.empty = !any;
  };
  // Colour by bilinear interpolation at the same places (zero beyond the image, as its own edge
  // has no weight), added into the tile where the weight is positive.
  const int cols = bgr.cols, rows = bgr.rows;
  // Normalised offsets from the centre: d = (u + 0.5) / cols * 2 - 1, r^2 = (dx^2 + dy^2) / 2.
  const float sx = 2.0F / static_cast<float>(cols), sy = 2.0F / static_cast<float>(rows);
  const auto accumulate = [&](Part& p) {
    const int ox = p.rect.x - p.key.col * t, oy = p.rect.y - p.key.row * t;
    const auto pixel = [&](int x, int y, int c) -> float {
      return x >= 0 && y >= 0 && x < cols && y < rows ? bgr.ptr<cv::Vec3b>(y)[x][c] : 0.0F;
    };
    for (int y = 0; y < p.rect.height; ++y) {
      const float* wy = p.weight.ptr<float>(y);
      const auto* uv = p.source.ptr<cv::Vec2f>(y);
      cv::Vec4f* ty = p.tile.ptr<cv::Vec4f>(oy + y) + ox;
      for (int x = 0; x < p.rect.width; ++x) {
        const float wx = wy[x];
        if (wx <= 0) continue;
        // wx > 0: u in (-1, cols), v in (-1, rows).
        const float u = uv[x][0] + 1.0F, v = uv[x][1] + 1.0F;
        const int iu = static_cast<int>(u) - 1, iv = static_cast<int>(v) - 1;
        const float fu = u - static_cast<float>(iu + 1), fv = v - static_cast<float>(iv + 1);
        float colour[3];
        if (iu >= 0 && iv >= 0 && iu + 1 < cols && iv + 1 < rows) {
          const cv::Vec3b* a = bgr.ptr<cv::Vec3b>(iv) + iu;
          const cv::Vec3b* b = bgr.ptr<cv::Vec3b>(iv + 1) + iu;
          for (int c = 0; c < 3; ++c) {
            const float top = a[0][c] + fu * (static_cast<float>(a[1][c]) - a[0][c]);
            const float bottom = b[0][c] + fu * (static_cast<float>(b[1][c]) - b[0][c]);
            colour[c] = top + fv * (bottom - top);
          }
        } else {
          for (int c = 0; c < 3; ++c) {
            const float top = pixel(iu, iv, c) + fu * (pixel(iu + 1, iv, c) - pixel(iu, iv, c));
            const float bottom =
                pixel(iu, iv + 1, c) + fu * (pixel(iu + 1, iv + 1, c) - pixel(iu, iv + 1, c));
            colour[c] = top + fv * (bottom - top);
          }
        }
        if (vignetting != nullptr) {
          // Divided out, and clipped as the camera clips: a saturated pixel stays at 255.
          const float dx = (uv[x][0] + 0.5F) * sx - 1.0F, dy = (uv[x][1] + 0.5F) * sy - 1.0F;
          const float r2 = 0.5F * (dx * dx + dy * dy);
          const auto inv = static_cast<float>(1.0 / vignetting->AtRadiusSquared(r2));
          for (float& c : colour) c = std::min(c * inv, 255.0F);
        }
        const float k = wx * gain;
        ty[x][0] += k * colour[0];
        ty[x][1] += k * colour[1];
        ty[x][2] += k * colour[2];
        ty[x][3] += wx;
      }
    }
  };
  // Locating and adding run over the parts in parallel (OpenCV's threads); fetching the tiles
  // (the cache, the disk) does not. With fewer cache places than tiles touched, one part at a
  // time. Parts never overlap (each lies in its own block), so they are added in parallel too.
  int tiles_touched = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i == 0 || !(parts[i].key == parts[i - 1].key)) ++tiles_touched;
  }
  if (tiles_touched <= max_cached_) {
    cv::parallel_for_(cv::Range(0, static_cast<int>(parts.size())), [&](const cv::Range& range) {
      for (int i = range.start; i < range.end; ++i) locate(parts[static_cast<std::size_t>(i)]);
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
      locate(p);
      if (p.empty) continue;
      p.tile = Acquire(p.key);
      accumulate(p);
      p = Part{};  // release the buffers
    }
  }
}

void TileStore::ForEach(const std::function<void(const TileKey&, const cv::Mat&)>& visit) {
  // Reading only: resident tiles in place, neither touched nor marked dirty, and the ones on disk
  // read one at a time past the cache. Loading them into it would evict (and write back) as many
  // resident tiles as there are on disk, for a single pass over each.
  for (const TileKey& k : keys_) {
    const auto it = cache_.find(k);
    if (it != cache_.end()) {
      visit(k, it->second.data);
    } else if (on_disk_.count(k)) {
      cv::Mat tile = NewTile();
      Read(k, &tile);
      visit(k, tile);
    }
  }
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
