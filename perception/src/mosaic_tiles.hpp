#pragma once
// The mosaic's tile store (internal to mosaic.cpp): an unbounded grid of square tiles of
// weighted colour sums (B, G, R premultiplied by the feather weight, and the weight itself;
// CV_32FC4), of which at most a fixed number are in memory. The least recently used tile goes to
// disk (float16, 8 bytes a pixel) and comes back when it is touched again.
//
// Pixel (X, Y) of the global grid has its centre at east = (X + 0.5) * m, north = -(Y + 0.5) * m
// for m metres per pixel; tile (c, r) holds X in [c T, c T + T), Y in [r T, r T + T). Halving the
// resolution (Coarsen) maps tile (c, r) of the new level onto tiles (2c..2c+1, 2r..2r+1) of the
// old one, so the grid stays anchored at the ENU origin.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <list>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "mosaic_refinement.hpp"

namespace aeroasis::mosaic_internal {

struct TileKey {
  int col = 0;
  int row = 0;
  bool operator==(const TileKey& o) const { return col == o.col && row == o.row; }
};

struct TileKeyHash {
  std::size_t operator()(const TileKey& k) const {
    return std::hash<std::int64_t>()((static_cast<std::int64_t>(k.col) << 32) ^
                                     static_cast<std::uint32_t>(k.row));
  }
};

// Asks the kernel to back [data, data + bytes) with transparent huge pages where it covers whole
// 2 MiB pages (madvise; a no-op where the kernel does not offer them). Call before first touch.
void AdviseHugePages(void* data, std::size_t bytes);

// Allocates cv::Mat buffers of one size (a tile's) from slots carved out of large blocks backed by
// huge pages; a freed slot is kept for the next buffer of that size, other sizes go to OpenCV's
// fastMalloc. Page faults are costly on virtual machines (fresh 4 KiB pages were about half of
// the final rendering's time on the project's VMs); a tile's first touch then faults 2 MiB at a
// time, and tiles evicted and loaded again reuse memory already faulted in. Every Mat allocated
// with it must be released before it is destroyed.
class SlotAllocator final : public cv::MatAllocator {
 public:
  explicit SlotAllocator(std::size_t slot_bytes);
  ~SlotAllocator() override;
  SlotAllocator(const SlotAllocator&) = delete;
  SlotAllocator& operator=(const SlotAllocator&) = delete;
  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data, std::size_t* step,
                         cv::AccessFlag flags, cv::UMatUsageFlags usage) const override;
  bool allocate(cv::UMatData* data, cv::AccessFlag flags, cv::UMatUsageFlags usage) const override;
  void deallocate(cv::UMatData* data) const override;

 private:
  std::size_t slot_bytes_;
  std::size_t block_bytes_;
  mutable std::mutex mutex_;
  mutable std::vector<void*> blocks_;
  mutable std::vector<std::uint8_t*> free_;
};

class TileStore {
 public:
  TileStore(int tile_px, int max_cached, std::filesystem::path dir);
  ~TileStore();
  TileStore(const TileStore&) = delete;
  TileStore& operator=(const TileStore&) = delete;

  int tile_px() const { return tile_px_; }
  // Adds a BGR image (CV_8UC3) times `gain` and divided by the camera's fall-off (`vignetting`;
  // nullptr: none), weighted by the separable weight weight_x[column] * weight_y[row] (as many
  // entries as the image has columns and rows), warped by global_from_image (image pixel ->
  // global grid pixel, 3x3) into the tiles covering `global_bounds` (the warped image's bounding
  // box).
  void Splat(const cv::Mat& bgr, const std::vector<float>& weight_x,
             const std::vector<float>& weight_y, float gain, const RadialVignetting* vignetting,
             const cv::Matx33d& global_from_image, const cv::Rect& global_bounds);
  // Visits every tile, for reading: the cache stays as it is, and a tile on disk is read into
  // a buffer of its own for its visit (one tile beyond the cache limit, while it is visited).
  void ForEach(const std::function<void(const TileKey&, const cv::Mat&)>& visit);
  // Global pixel bounds of all tiles (empty when there are none).
  cv::Rect Bounds() const;
  // Halves the resolution, streaming tile by tile.
  void Coarsen();
  // Drops every tile, in memory and on disk.
  void Clear();

  int tile_count() const { return static_cast<int>(keys_.size()); }
  int resident() const { return static_cast<int>(cache_.size()); }
  int max_resident() const { return max_resident_; }
  long long written() const { return written_; }
  long long read() const { return read_; }
  // The first disk failure (a full or vanished work folder), empty while there was none; a tile
  // that could not be read back counts as empty.
  const std::string& error() const { return error_; }

 private:
  struct Entry {
    cv::Mat data;
    std::list<TileKey>::iterator lru;
    bool dirty = true;
  };
  cv::Mat& Acquire(const TileKey& key);  // creates (zeros), loads or touches; may evict
  void EvictOne();
  void Write(const TileKey& key, const cv::Mat& data);
  // Reads a tile from disk into *into (a tile buffer); zeros, and an error, when it cannot.
  void Read(const TileKey& key, cv::Mat* into);
  cv::Mat NewTile();  // a tile buffer from the slots, uninitialised
  std::filesystem::path PathOf(const TileKey& key) const;

  int tile_px_;
  int max_cached_;
  SlotAllocator slots_;  // before every Mat of tiles: it must outlive them
  std::filesystem::path dir_;
  int generation_ = 0;                             // file names of a level or rendering pass
  std::unordered_set<TileKey, TileKeyHash> keys_;  // every tile, in memory or on disk
  std::unordered_set<TileKey, TileKeyHash> on_disk_;
  std::unordered_map<TileKey, Entry, TileKeyHash> cache_;
  std::list<TileKey> lru_;  // front: most recently used
  int max_resident_ = 0;
  long long written_ = 0;
  long long read_ = 0;
  std::string error_;
};

}  // namespace aeroasis::mosaic_internal
