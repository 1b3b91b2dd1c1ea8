#include "aeroasis/perception/mosaic.hpp"

#include <fmt/format.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <deque>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "aeroasis/core/pose.hpp"
#include "mosaic_products.hpp"
#include "mosaic_refinement.hpp"
#include "mosaic_tiles.hpp"

namespace aeroasis {

using mosaic_internal::BlockMeans;
using mosaic_internal::PairConstraint;
using mosaic_internal::TileStore;

namespace {

namespace fs = std::filesystem;

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

cv::Mat Wrap(const Image& image) {
  // cv::Mat only reads through this pointer; the Image keeps ownership.
  return cv::Mat(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
                 const_cast<std::uint8_t*>(image.pixels.data()));
}

cv::Matx33d ToCv(const Eigen::Matrix3d& m) {
  cv::Matx33d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = m(r, c);
  return out;
}

// Inliers evenly spread over the list (they come in keypoint order, which is spatially mixed).
void KeepEvenly(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                int max_points, PairConstraint* pair) {
  const std::size_t n = a.size();
  const std::size_t keep = std::min<std::size_t>(n, static_cast<std::size_t>(max_points));
  for (std::size_t i = 0; i < keep; ++i) {
    const std::size_t j = keep == n ? i : i * n / keep;
    pair->points_a.push_back(a[j]);
    pair->points_b.push_back(b[j]);
  }
}

// The feather weight of each pixel is (tent x * tent y)^p = tent x^p * tent y^p, highest at the
// centre: separable, one factor per column (or row) of a side of n pixels.
std::vector<float> FeatherFactors(int n, double exponent) {
  std::vector<float> t(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    t[static_cast<std::size_t>(i)] =
        static_cast<float>(std::pow(1.0 - std::abs(2.0 * (i + 0.5) / n - 1.0), exponent));
  }
  return t;
}

}  // namespace

// --- Options
// --------------------------------------------------------------------------------------

const ParameterTable<MosaicOptions>& MosaicOptions::Parameters() {
  static const ParameterTable<MosaicOptions> table({
      {"metres_per_pixel", &MosaicOptions::metres_per_pixel, ParameterRange::AtLeast(0), "m",
       "mosaic resolution; 0: from the first frame"},
      {"resolution_factor", &MosaicOptions::resolution_factor, ParameterRange::Closed(0.25, 64), "",
       "the first frame's ground resolution times this"},
      {"preview_factor", &MosaicOptions::preview_factor, ParameterRange::Closed(1, 64), "",
       "the preview is this many times coarser (a power of two)"},
      {"max_mosaic_megapixels", &MosaicOptions::max_mosaic_megapixels,
       ParameterRange::Closed(0.01, 4096), "Mpx", "the mosaic is coarsened to stay within this"},
      {"tile_size_px", &MosaicOptions::tile_size_px, ParameterRange::Closed(32, 4096), "px",
       "side of a mosaic tile"},
      {"max_cached_tiles", &MosaicOptions::max_cached_tiles, ParameterRange::Closed(1, 100000), "",
       "tiles held in memory; the rest on disk"},
      {"work_dir",
       &MosaicOptions::work_dir,
       {},
       "",
       "where tiles spill; empty: a temporary folder"},
      {"max_overview_side_px", &MosaicOptions::max_overview_side_px,
       ParameterRange::Closed(64, 32768), "px", "mosaic.png, and the final rendering when coarser"},
      {"max_frames_in_memory_mb", &MosaicOptions::max_frames_in_memory_mb,
       ParameterRange::Closed(0, 1e6), "MiB",
       "frames kept for rendering in memory; the rest as JPEG"},
      {"frame_jpeg_quality", &MosaicOptions::frame_jpeg_quality, ParameterRange::Closed(50, 100),
       "", "of the frames kept as JPEG"},
      {"max_overlap_registrations_per_frame", &MosaicOptions::max_overlap_registrations_per_frame,
       ParameterRange::Closed(0, 50), "", "registrations with earlier overlapping frames"},
      {"overlap_fraction", &MosaicOptions::overlap_fraction, ParameterRange::OpenClosed(0, 2), "",
       "footprints overlapping this much are overlap candidates"},
      {"keypoint_frames", &MosaicOptions::keypoint_frames, ParameterRange::Closed(1, 10000), "",
       "frames whose keypoints are kept as overlap candidates"},
      {"max_keypoint_store_mb", &MosaicOptions::max_keypoint_store_mb,
       ParameterRange::Closed(1, 65536), "MiB",
       "and at most this many of them (the oldest go first)"},
      {"overlap_consistency_sigmas", &MosaicOptions::overlap_consistency_sigmas,
       ParameterRange::Above(0), "sigma",
       "an overlap registration this far from the chain is rejected"},
      {"correspondences_per_pair", &MosaicOptions::correspondences_per_pair,
       ParameterRange::Closed(4, 10000), "", "inliers kept per registered pair (evenly spread)"},
      {"refine", &MosaicOptions::refine, {}, "", "bundle-adjust the frame poses before rendering"},
      {"pixel_sigma_px", &MosaicOptions::pixel_sigma_px, ParameterRange::Above(0), "px",
       "correspondence noise, in pixels of the frame"},
      {"huber_sigmas", &MosaicOptions::huber_sigmas, ParameterRange::Above(0), "sigma",
       "robust loss scale of a correspondence"},
      {"max_iterations", &MosaicOptions::max_iterations, ParameterRange::Closed(1, 10000), "",
       "of the refinement"},
      {"max_solver_time_s", &MosaicOptions::max_solver_time_s, ParameterRange::OpenClosed(0, 3600),
       "s", "wall-clock limit of the refinement",
       "none: the refinement stops at max_iterations, so a run is reproducible at any load"},
      {"feather_exponent", &MosaicOptions::feather_exponent, ParameterRange::Closed(0, 16), "",
       "blending weight falls off toward a frame's edge with this power"},
      {"gain_compensation",
       &MosaicOptions::gain_compensation,
       {},
       "",
       "equalise the frames' brightness"},
      {"vignetting_correction",
       &MosaicOptions::vignetting_correction,
       {},
       "",
       "correct the lens's vignetting"},
      {"min_corner_depression_deg", &MosaicOptions::min_corner_depression_deg,
       ParameterRange::ClosedOpen(1, 90), "deg", "a footprint corner flatter than this is clipped"},
  });
  return table;
}

Status MosaicOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if ((preview_factor & (preview_factor - 1)) != 0) {
    return Fail(
        fmt::format("{}.preview_factor: expected a power of two, got {}", source, preview_factor));
  }
  return registration.Validate(fmt::format("{}.registration", source));
}

std::string MosaicOptions::Describe() const {
  return fmt::format("{}\n  registration: {}", Parameters().Describe(*this),
                     registration.Describe());
}

Eigen::Vector2d MosaicGeoreference::PixelToEn(const Eigen::Vector2d& pixel) const {
  return {west_m + (pixel.x() + 0.5) * metres_per_pixel,
          north_m - (pixel.y() + 0.5) * metres_per_pixel};
}

Eigen::Vector2d MosaicGeoreference::EnToPixel(const Eigen::Vector2d& en) const {
  return {(en.x() - west_m) / metres_per_pixel - 0.5, (north_m - en.y()) / metres_per_pixel - 0.5};
}

// --- The builder
// ----------------------------------------------------------------------------------

struct MosaicBuilder::Impl {
  struct Frame {
    FramePose pose;  // the estimate (prior); refined after Finish
    fs::path stored;
    double stored_scale = 1;  // stored pixels per full-resolution pixel
    cv::Mat kept;             // the stored copy in memory, while the budget allows
    bool renderable = false;
    std::string reason;
    BlockMeans blocks;
    double gain = 1;
    int pairs = 0;
  };
  struct Keypoints {
    std::size_t index;
    FrameKeypoints keypoints;
  };

  Impl(const LocalFrame& f, MosaicOptions o, fs::path dir, bool owns)
      : frame(f),
        options(std::move(o)),
        work_dir(std::move(dir)),
        owns_work_dir(owns),
        tiles(options.tile_size_px, options.max_cached_tiles, work_dir / "tiles") {}
  ~Impl() {
    std::error_code ec;
    for (const Frame& f : frames) fs::remove(f.stored, ec);
    if (owns_work_dir) fs::remove_all(work_dir, ec);
  }

  LocalFrame frame;
  MosaicOptions options;
  fs::path work_dir;
  bool owns_work_dir;
  TileStore tiles;
  double metres_per_pixel = 0;  // of the tiles now: the preview's until Finish
  double final_mpp = 0;         // of the final mosaic
  double frames_in_memory_bytes = 0;
  std::vector<Frame> frames;
  std::vector<PairConstraint> pairs;
  std::deque<Keypoints> keypoints;
  std::optional<mosaic_internal::RadialVignetting> vignetting;  // fitted at Finish
  MosaicSummary summary;
  bool finished = false;
  cv::Mat final_overview;  // BGRA, after Finish
  MosaicGeoreference final_georeference;

  // Global grid pixel from ground (east, north): centres at integers.
  cv::Matx33d GlobalFromGround(double mpp) const {
    const double s = 1.0 / mpp;
    return cv::Matx33d(s, 0, -0.5, 0, -s, -0.5, 0, 0, 1);
  }

  // Where a frame at `pose` lands in the global grid (global_from_full: its full-resolution
  // pixels to the grid's): its footprint's bounding box with a pixel of margin (what Render
  // covers, and the overview must hold).
  static cv::Rect FootprintBounds(const cv::Matx33d& global_from_full, const FramePose& pose) {
    const double w = pose.view.intrinsics.width_px;
    const double h = pose.view.intrinsics.height_px;
    const std::vector<cv::Point2d> corners = {
        {-0.5, -0.5}, {w - 0.5, -0.5}, {w - 0.5, h - 0.5}, {-0.5, h - 0.5}};
    std::vector<cv::Point2d> projected;
    cv::perspectiveTransform(corners, projected, cv::Mat(global_from_full));
    double x0 = projected[0].x, x1 = x0, y0 = projected[0].y, y1 = y0;
    for (const cv::Point2d& p : projected) {
      x0 = std::min(x0, p.x);
      x1 = std::max(x1, p.x);
      y0 = std::min(y0, p.y);
      y1 = std::max(y1, p.y);
    }
    const int c0 = static_cast<int>(std::floor(x0)) - 1, r0 = static_cast<int>(std::floor(y0)) - 1;
    return {c0, r0, static_cast<int>(std::ceil(x1)) + 2 - c0,
            static_cast<int>(std::ceil(y1)) + 2 - r0};
  }
  cv::Rect FootprintBounds(const FramePose& pose, double mpp) const {
    return FootprintBounds(GlobalFromGround(mpp) * ToCv(pose.GroundFromPixel()), pose);
  }

  // The union of the renderable frames' footprints at `mpp`: the extent of the mosaic's content.
  cv::Rect ContentBounds(double mpp) const {
    cv::Rect all;
    for (const Frame& f : frames) {
      if (f.renderable)
        all = all.empty() ? FootprintBounds(f.pose, mpp) : all | FootprintBounds(f.pose, mpp);
    }
    return all;
  }

  // The reduction (a power of two) that brings content of this extent within
  // max_overview_side_px, its pixels spanning at most one more reduced pixel than its size.
  int OverviewFactor(const cv::Rect& content) const {
    const int side = std::max(content.width, content.height);
    int f = 1;
    while (static_cast<double>(side) / f + 1 > options.max_overview_side_px &&
           f < options.tile_size_px) {
      f *= 2;
    }
    return f;
  }

  // Halves the resolution of the final mosaic, and of the tiles held now.
  void Coarsen() {
    tiles.Coarsen();
    metres_per_pixel *= 2;
    final_mpp *= 2;
    ++summary.coarsenings;
  }

  // The final mosaic's size, as the tiles held now say (the preview's scaled up).
  double FinalMegapixels() const {
    const double up = metres_per_pixel / final_mpp;
    return tiles.tile_count() * static_cast<double>(options.tile_size_px) * options.tile_size_px *
           up * up / 1e6;
  }

  // Renders one frame at its pose into the tiles: `stored` is its kept copy, read back from disk
  // when not given; false when it cannot be read.
  bool Render(const Frame& f, double gain, cv::Mat stored = cv::Mat()) {
    if (stored.empty()) stored = f.kept;
    if (stored.empty()) stored = cv::imread(f.stored.string(), cv::IMREAD_COLOR);
    if (stored.empty()) return false;
    double scale = f.stored_scale;  // stored px per full-res px
    // A frame more than twice as fine as the mosaic is shrunk to twice its resolution first:
    // bilinear sampling then averages about a mosaic pixel's footprint, so the warp neither
    // aliases nor blurs the way sampling a frame shrunk to the mosaic's own resolution does.
    const double gsd_stored = f.pose.GroundSampleDistanceM() / scale;
    if (gsd_stored < metres_per_pixel / 2.5) {
      const double shrink = 2.0 * gsd_stored / metres_per_pixel;
      cv::Mat smaller;
      cv::resize(stored, smaller, cv::Size(), shrink, shrink, cv::INTER_AREA);
      scale *= static_cast<double>(smaller.cols) / stored.cols;
      stored = smaller;
    }
    const std::vector<float> weight_x = FeatherFactors(stored.cols, options.feather_exponent);
    const std::vector<float> weight_y = FeatherFactors(stored.rows, options.feather_exponent);
    // Pixel centres onto pixel centres.
    const double half = 0.5 / scale - 0.5;
    const cv::Matx33d full_from_stored(1.0 / scale, 0, half, 0, 1.0 / scale, half, 0, 0, 1);
    const cv::Matx33d global_from_full =
        GlobalFromGround(metres_per_pixel) * ToCv(f.pose.GroundFromPixel());
    const cv::Matx33d global_from_image = global_from_full * full_from_stored;
    const cv::Rect bounds = FootprintBounds(global_from_full, f.pose);
    // The camera's fall-off (when one was fitted) is taken out as the frame is added.
    tiles.Splat(stored, weight_x, weight_y, static_cast<float>(gain),
                vignetting ? &*vignetting : nullptr, global_from_image, bounds);
    return true;
  }

  // `bounds`: the part of the global grid the overview is made of, from the tiles' grid or, when
  // the frames' poses are the ones they were rendered at (`as_rendered`), from where they reach,
  // its corner on the reduced grid; the factor follows what frames cover either way.
  MosaicGeoreference OverviewGeoreference(bool as_rendered, cv::Rect* bounds, int* factor) const {
    const cv::Rect tiled = tiles.Bounds();
    const cv::Rect content = ContentBounds(metres_per_pixel) & tiled;
    const int f = OverviewFactor(content.empty() ? tiled : content);
    *factor = f;
    *bounds = tiled;
    if (as_rendered && !content.empty()) {
      const auto down = [f](int v) { return (v >= 0 ? v : v - f + 1) / f * f; };
      const int x0 = down(content.x), y0 = down(content.y);
      *bounds = cv::Rect(x0, y0, content.x + content.width - x0, content.y + content.height - y0);
    }
    MosaicGeoreference g;
    g.metres_per_pixel = metres_per_pixel * f;
    g.west_m = bounds->x * metres_per_pixel;
    g.north_m = -bounds->y * metres_per_pixel;
    g.width_px = (bounds->width + f - 1) / f;
    g.height_px = (bounds->height + f - 1) / f;
    return g;
  }

  // Streams the tiles into a downsampled BGRA overview, cropped to where frames reach (a view
  // into the canvas: a copy of it would be as large again, and fresh pages are slow to fault in).
  cv::Mat BuildOverview(bool as_rendered, MosaicGeoreference* georeference) {
    cv::Rect bounds;
    int factor = 1;
    MosaicGeoreference g = OverviewGeoreference(as_rendered, &bounds, &factor);
    if (bounds.empty()) {
      *georeference = g;
      return cv::Mat();
    }
    // Tiles do not overlap: each is reduced and normalised straight into its place, a batch of
    // them at a time on OpenCV's threads (each a part of the canvas of its own).
    cv::Mat bgra(g.height_px, g.width_px, CV_8UC4);
    mosaic_internal::AdviseHugePages(bgra.data, bgra.total() * bgra.elemSize());
    bgra.setTo(cv::Scalar::all(0));
    const int t = options.tile_size_px;
    const int small = t / factor;
    constexpr float kMinWeight = 1e-6F;
    struct Job {
      mosaic_internal::TileKey key;
      cv::Mat data;
      int x0, y0, x1, y1;  // the pixels it covered, in the canvas (x1 < 0: none)
    };
    const auto place = [&](Job& job) {
      cv::Mat reduced = job.data;
      if (factor != 1) {
        cv::resize(job.data, reduced, cv::Size(small, small), 0, 0, cv::INTER_AREA);
      }
      const int x = (job.key.col * t - bounds.x) / factor;
      const int y = (job.key.row * t - bounds.y) / factor;
      const cv::Rect dst = cv::Rect(x, y, small, small) & cv::Rect(0, 0, g.width_px, g.height_px);
      job.x0 = g.width_px, job.y0 = g.height_px, job.x1 = -1, job.y1 = -1;
      for (int row = dst.y; row < dst.y + dst.height; ++row) {
        const cv::Vec4f* in = reduced.ptr<cv::Vec4f>(row - y) + (dst.x - x);
        cv::Vec4b* out = bgra.ptr<cv::Vec4b>(row) + dst.x;
        for (int col = 0; col < dst.width; ++col) {
          const float w = in[col][3];
          if (w <= kMinWeight) continue;
          for (int c = 0; c < 3; ++c) out[col][c] = cv::saturate_cast<std::uint8_t>(in[col][c] / w);
          out[col][3] = 255;
          job.x0 = std::min(job.x0, dst.x + col);
          job.x1 = std::max(job.x1, dst.x + col);
          job.y0 = std::min(job.y0, row);
          job.y1 = std::max(job.y1, row);
        }
      }
    };
    int x0 = g.width_px, y0 = g.height_px, x1 = -1, y1 = -1;
    std::vector<Job> batch;
    const auto flush = [&] {
      cv::parallel_for_(cv::Range(0, static_cast<int>(batch.size())), [&](const cv::Range& r) {
        for (int i = r.start; i < r.end; ++i) place(batch[static_cast<std::size_t>(i)]);
      });
      for (const Job& job : batch) {
        if (job.x1 < 0) continue;
        x0 = std::min(x0, job.x0);
        x1 = std::max(x1, job.x1);
        y0 = std::min(y0, job.y0);
        y1 = std::max(y1, job.y1);
      }
      batch.clear();
    };
    // A batch holds its tiles' pixels (a tile read from disk is a copy): a few, not all.
    constexpr std::size_t kBatch = 8;
    tiles.ForEach([&](const mosaic_internal::TileKey& k, const cv::Mat& data) {
      batch.push_back({k, data, 0, 0, -1, -1});
      if (batch.size() == kBatch) flush();
    });
    flush();
    if (x1 < 0) {
      *georeference = g;
      return cv::Mat();
    }
    g.west_m += x0 * g.metres_per_pixel;
    g.north_m -= y0 * g.metres_per_pixel;
    g.width_px = x1 - x0 + 1;
    g.height_px = y1 - y0 + 1;
    *georeference = g;
    return bgra(cv::Rect(x0, y0, g.width_px, g.height_px));
  }

  // The shorter side of a frame's footprint on the ground, metres.
  static double FootprintSideM(const FramePose& p) {
    const CameraIntrinsics& k = p.view.intrinsics;
    return p.GroundSampleDistanceM() * std::min(k.width_px, k.height_px);
  }

  // Registers the new frame with older frames whose footprints overlap its own.
  void RegisterOverlaps(std::size_t index, const FrameKeypoints& current,
                        MosaicFrameReport* report) {
    const FramePose& pose = frames[index].pose;
    const auto centre_of = [](const FramePose& p) {
      const CameraIntrinsics& k = p.view.intrinsics;
      return p.GroundPoint({k.cx_px, k.cy_px}, 1).value_or(p.position_enu_m.head<2>());
    };
    const Eigen::Vector2d centre = centre_of(pose);
    struct Candidate {
      const Keypoints* entry;
      double distance_m;
    };
    std::vector<Candidate> candidates;
    for (const Keypoints& k : keypoints) {
      if (k.index + 1 == index) continue;  // the predecessor: registered already
      const FramePose& other = frames[k.index].pose;
      const double d = (centre_of(other) - centre).norm();
      if (d < options.overlap_fraction * std::min(FootprintSideM(other), FootprintSideM(pose))) {
        candidates.push_back({&k, d});
      }
    }
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.distance_m < b.distance_m; });
    for (const Candidate& c : candidates) {
      if (report->overlap_registrations >= options.max_overlap_registrations_per_frame) break;
      const Registration r = RegisterFrames(c.entry->keypoints, current, options.registration);
      if (r.accepted()) AddOverlapPair(c.entry->index, index, r, report);
    }
  }

  // Keeps an accepted registration of an older frame to frame `index` as an overlap pair, unless
  // the ground shift it implies between the two poses is beyond the consistency tolerance.
  void AddOverlapPair(std::size_t older_index, std::size_t index, const Registration& r,
                      MosaicFrameReport* report) {
    assert(r.accepted() && !r.points_a.empty() && older_index < index);
    const FramePose& pose = frames[index].pose;
    // Where the registration puts the two frames against where the poses do: the ground
    // points of the inlier centroid in each.
    Eigen::Vector2d mean_a = Eigen::Vector2d::Zero(), mean_b = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < r.points_a.size(); ++i) {
      mean_a += r.points_a[i];
      mean_b += r.points_b[i];
    }
    mean_a /= static_cast<double>(r.points_a.size());
    mean_b /= static_cast<double>(r.points_b.size());
    const FramePose& older = frames[older_index].pose;
    const auto ga = older.GroundPoint(mean_a, 1);
    const auto gb = pose.GroundPoint(mean_b, 1);
    const double tolerance = options.overlap_consistency_sigmas *
                                 std::hypot(older.position_sigma_m, pose.position_sigma_m) +
                             0.1 * std::min(FootprintSideM(older), FootprintSideM(pose));
    if (!ga || !gb || (*ga - *gb).norm() > tolerance) {
      ++report->overlap_rejected;
      ++summary.overlap_pairs_rejected;
      return;
    }
    PairConstraint pair;
    pair.a = older_index;
    pair.b = index;
    pair.consecutive = false;
    KeepEvenly(r.points_a, r.points_b, options.correspondences_per_pair, &pair);
    pairs.push_back(std::move(pair));
    ++frames[older_index].pairs;
    ++frames[index].pairs;
    ++report->overlap_registrations;
    ++summary.overlap_pairs_registered;
  }

  void FillTileFigures() {
    summary.metres_per_pixel = final_mpp;
    summary.tile_size_px = options.tile_size_px;
    summary.tiles = tiles.tile_count();
    summary.max_tiles_in_memory = tiles.max_resident();
    summary.tile_cache_limit = options.max_cached_tiles;
    summary.tiles_written_to_disk = tiles.written();
    summary.tiles_read_from_disk = tiles.read();
  }
};

MosaicBuilder::MosaicBuilder() = default;
MosaicBuilder::~MosaicBuilder() = default;
MosaicBuilder::MosaicBuilder(MosaicBuilder&&) noexcept = default;
MosaicBuilder& MosaicBuilder::operator=(MosaicBuilder&&) noexcept = default;

Result<MosaicBuilder> MosaicBuilder::Create(const LocalFrame& frame, MosaicOptions options) {
  if (auto s = options.Validate(); !s) return tl::unexpected(s.error());
  std::error_code ec;
  fs::path dir;
  bool owns = false;
  if (options.work_dir.empty()) {
    static int counter = 0;
    dir = fs::temp_directory_path(ec) / fmt::format("aeroasis-mosaic-{}-{}-{}", getpid(), counter++,
                                                    static_cast<long long>(ThreadCpuMs() * 1000));
    owns = true;
  } else {
    dir = options.work_dir;
  }
  fs::create_directories(dir / "tiles", ec);
  if (!ec) fs::create_directories(dir / "frames", ec);
  if (ec) {
    return Fail(
        fmt::format("{}: mosaic work folder: cannot create it: {}", dir.string(), ec.message()));
  }
  MosaicBuilder builder;
  builder.impl_ = std::make_unique<Impl>(frame, std::move(options), dir, owns);
  return builder;
}

const MosaicOptions& MosaicBuilder::options() const { return impl_->options; }
std::size_t MosaicBuilder::frame_count() const { return impl_->frames.size(); }
bool MosaicBuilder::finished() const { return impl_->finished; }
int MosaicBuilder::tiles_in_memory() const { return impl_->tiles.resident(); }
const MosaicSummary& MosaicBuilder::summary() const { return impl_->summary; }
const FramePose& MosaicBuilder::pose(std::size_t index) const {
  assert(index < impl_->frames.size());
  return impl_->frames[index].pose;
}

bool MosaicBuilder::UpdatePose(std::size_t index, const FramePose& pose) {
  if (index >= impl_->frames.size() || impl_->finished) return false;
  impl_->frames[index].pose = pose;
  return true;
}

Result<MosaicFrameReport> MosaicBuilder::AddFrame(const Image& image, const FramePose& pose,
                                                  const Registration* to_previous,
                                                  const std::vector<Overlap>& overlaps) {
  Impl& m = *impl_;
  const double start = ThreadCpuMs();
  if (m.finished) return Fail(fmt::format("{}: the mosaic is finished already", pose.frame_name));
  if (auto s = CheckFrame(image, pose); !s) return tl::unexpected(s.error());
  const std::size_t index = m.frames.size();
  MosaicFrameReport report;
  report.index = index;
  report.frame_name = pose.frame_name;
  const double gsd = pose.GroundSampleDistanceM();
  report.ground_sample_distance_m = gsd;

  // --- Resolution -------------------------------------------------------------------------------
  if (m.final_mpp == 0) {
    m.final_mpp = m.options.metres_per_pixel > 0 ? m.options.metres_per_pixel
                                                 : gsd * m.options.resolution_factor;
    m.metres_per_pixel = m.final_mpp * m.options.preview_factor;
  }
  while (gsd > 2.0 * m.final_mpp && m.options.metres_per_pixel == 0) m.Coarsen();

  Impl::Frame frame;
  frame.pose = pose;
  const cv::Mat wrapped = Wrap(image);
  cv::Mat bgr;
  if (image.channels == 1) {
    cv::cvtColor(wrapped, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = wrapped;
  }

  // --- Keep the frame, no finer than the mosaic, for the final rendering: in memory while the
  // budget allows, on disk beyond -------------------------------------------------------------
  frame.stored = m.work_dir / "frames" / fmt::format("{:06d}.jpg", index);
  cv::Mat to_store = bgr;
  {
    const double scale = std::min(1.0, gsd / m.final_mpp);
    frame.stored_scale = 1.0;
    if (scale < 0.95) {
      cv::resize(bgr, to_store, cv::Size(), scale, scale, cv::INTER_AREA);
      frame.stored_scale = static_cast<double>(to_store.cols) / bgr.cols;
    }
    const double bytes = static_cast<double>(to_store.total() * to_store.elemSize());
    if (m.frames_in_memory_bytes + bytes <= m.options.max_frames_in_memory_mb * 1024.0 * 1024.0) {
      frame.kept = to_store.data == wrapped.data ? to_store.clone() : to_store;
      m.frames_in_memory_bytes += bytes;
    } else if (!cv::imwrite(frame.stored.string(), to_store,
                            {cv::IMWRITE_JPEG_QUALITY, m.options.frame_jpeg_quality})) {
      return Fail(
          fmt::format("{}: cannot keep the frame for the final rendering", frame.stored.string()));
    }
  }

  // --- Registration -----------------------------------------------------------------------------
  const double registration_start = ThreadCpuMs();
  std::optional<FrameKeypoints> keypoints;
  // Without a registration handed in, this frame may have to register with its successor too.
  const bool need_keypoints =
      m.options.max_overlap_registrations_per_frame > 0 || to_previous == nullptr;
  if (need_keypoints) {
    auto k = ExtractKeypoints(image, m.options.registration, pose.frame_name);
    if (k) keypoints = std::move(*k);  // a featureless frame is still mosaicked, unregistered
  }
  m.frames.push_back(std::move(frame));
  if (index > 0) {
    Registration own;
    const Registration* r = to_previous;
    if (r == nullptr && keypoints && !m.keypoints.empty() &&
        m.keypoints.back().index + 1 == index) {
      own = RegisterFrames(m.keypoints.back().keypoints, *keypoints, m.options.registration);
      r = &own;
    }
    if (r != nullptr && r->accepted()) {
      PairConstraint pair;
      pair.a = index - 1;
      pair.b = index;
      KeepEvenly(r->points_a, r->points_b, m.options.correspondences_per_pair, &pair);
      m.pairs.push_back(std::move(pair));
      ++m.frames[index - 1].pairs;
      ++m.frames[index].pairs;
      report.registered_to_previous = true;
      ++m.summary.consecutive_pairs_registered;
    }
  }
  for (const Overlap& o : overlaps) {
    if (o.index < index && o.registration && o.registration->accepted() &&
        !o.registration->points_a.empty()) {
      m.AddOverlapPair(o.index, index, *o.registration, &report);
    }
  }
  if (keypoints && m.options.max_overlap_registrations_per_frame > 0) {
    m.RegisterOverlaps(index, *keypoints, &report);
  }
  m.summary.registration_ms += ThreadCpuMs() - registration_start;
  if (keypoints) {
    m.keypoints.push_back({index, std::move(*keypoints)});
    // Bounded: by count and by bytes (a frame that needed SIFT holds a few MB); only the newest
    // when there are no overlap registrations to make.
    const std::size_t keep = m.options.max_overlap_registrations_per_frame > 0
                                 ? static_cast<std::size_t>(m.options.keypoint_frames)
                                 : 1;
    std::size_t bytes = 0;
    for (const auto& k : m.keypoints) bytes += k.keypoints.memory_bytes();
    const double budget = m.options.max_keypoint_store_mb * 1024.0 * 1024.0;
    while (m.keypoints.size() > 1 &&
           (m.keypoints.size() > keep || static_cast<double>(bytes) > budget)) {
      bytes -= m.keypoints.front().keypoints.memory_bytes();
      m.keypoints.pop_front();
    }
  }

  // --- Exposure statistics ----------------------------------------------------------------------
  {
    cv::Mat grey;
    if (image.channels == 1) {
      grey = wrapped;
    } else {
      cv::cvtColor(wrapped, grey, cv::COLOR_BGR2GRAY);
    }
    cv::Mat blocks;
    cv::resize(grey, blocks, cv::Size(mosaic_internal::kGainBlocksX, mosaic_internal::kGainBlocksY),
               0, 0, cv::INTER_AREA);
    BlockMeans& means = m.frames.back().blocks;
    means.reserve(blocks.total());
    for (int y = 0; y < blocks.rows; ++y)
      for (int x = 0; x < blocks.cols; ++x) means.push_back(blocks.at<std::uint8_t>(y, x));
  }

  Impl::Frame& f = m.frames.back();
  // --- Incremental mosaic -----------------------------------------------------------------------
  if (pose.CornersBelowHorizon(m.options.min_corner_depression_deg)) {
    f.renderable = true;
    const double render_start = ThreadCpuMs();
    if (!m.Render(f, 1.0, to_store)) {
      f.renderable = false;
      f.reason = "the kept copy of the frame could not be read back";
    }
    m.summary.render_ms += ThreadCpuMs() - render_start;
    while (m.FinalMegapixels() > m.options.max_mosaic_megapixels) m.Coarsen();
  } else {
    f.reason = fmt::format(
        "view too oblique: a corner ray is less than {:.0f} deg below the horizon (pitch {:.1f}, "
        "roll {:.1f} deg)",
        m.options.min_corner_depression_deg, pose.view.pitch_deg, pose.view.roll_deg);
  }
  report.rendered = f.renderable;
  report.reason = f.reason;
  if (!m.tiles.error().empty()) return Fail(m.tiles.error());
  ++m.summary.frames;
  if (f.renderable) ++m.summary.frames_rendered;
  report.ms = ThreadCpuMs() - start;
  m.summary.add_frames_ms += report.ms;
  m.FillTileFigures();
  return report;
}

Result<MosaicSummary> MosaicBuilder::Finish() {
  Impl& m = *impl_;
  if (m.finished) return m.summary;
  const double start = ThreadCpuMs();
  MosaicSummary& s = m.summary;
  m.keypoints.clear();  // no more registrations

  // --- Refinement -------------------------------------------------------------------------------
  std::vector<FramePose> priors;
  priors.reserve(m.frames.size());
  for (const auto& f : m.frames) priors.push_back(f.pose);
  s.frames_without_registration = 0;
  for (const auto& f : m.frames) {
    if (f.pairs == 0) ++s.frames_without_registration;
  }
  std::vector<FramePose> refined = priors;
  if (m.options.refine) {
    const double t0 = ThreadCpuMs();
    auto r = mosaic_internal::RefinePoses(priors, m.pairs, m.options);
    s.refinement_ms = ThreadCpuMs() - t0;
    s.refinement_termination = r.termination;
    s.refinement_message = r.message;
    s.refinement_iterations = r.iterations;
    s.pair_rms_before_m = r.rms_before_m;
    s.pair_rms_after_m = r.rms_after_m;
    s.refined = r.termination == "converged" || r.termination == "budget";
    refined = std::move(r.poses);
  } else {
    s.refinement_termination = "not-run";
    s.pair_rms_before_m = s.pair_rms_after_m = mosaic_internal::PairRmsM(priors, m.pairs);
  }
  double sum_move = 0, max_move = 0, sum_heading = 0;
  for (std::size_t i = 0; i < refined.size(); ++i) {
    const double d = (refined[i].position_enu_m - priors[i].position_enu_m).head<2>().norm();
    sum_move += d;
    max_move = std::max(max_move, d);
    sum_heading += std::abs(WrapDeg180(refined[i].heading_deg - priors[i].heading_deg));
    m.frames[i].pose = refined[i];
  }
  if (!refined.empty()) {
    s.mean_position_change_m = sum_move / static_cast<double>(refined.size());
    s.max_position_change_m = max_move;
    s.mean_heading_change_deg = sum_heading / static_cast<double>(refined.size());
  }

  // --- The camera's fall-off, then gains --------------------------------------------------------
  std::vector<BlockMeans> blocks;
  for (const auto& f : m.frames) blocks.push_back(f.blocks);
  if (m.options.vignetting_correction && !m.frames.empty()) {
    bool one_camera = true;
    const CameraIntrinsics& k0 = m.frames.front().pose.view.intrinsics;
    for (const auto& f : m.frames) {
      one_camera = one_camera && f.pose.view.intrinsics.width_px == k0.width_px &&
                   f.pose.view.intrinsics.height_px == k0.height_px;
    }
    if (one_camera) m.vignetting = mosaic_internal::FitVignetting(blocks);
    if (m.vignetting) {
      s.vignetting_corner = m.vignetting->At(1.0);
      for (BlockMeans& b : blocks) {
        for (int by = 0; by < mosaic_internal::kGainBlocksY; ++by) {
          for (int bx = 0; bx < mosaic_internal::kGainBlocksX; ++bx) {
            const double dx = (bx + 0.5) / mosaic_internal::kGainBlocksX * 2 - 1;
            const double dy = (by + 0.5) / mosaic_internal::kGainBlocksY * 2 - 1;
            float& v = b[static_cast<std::size_t>(by * mosaic_internal::kGainBlocksX + bx)];
            v = static_cast<float>(v / m.vignetting->At(std::sqrt((dx * dx + dy * dy) / 2)));
          }
        }
      }
    }
  }
  if (m.options.gain_compensation) {
    const auto gains = mosaic_internal::FitGains(refined, blocks, m.pairs);
    s.gain_min = s.gain_max = 1;
    for (std::size_t i = 0; i < gains.size(); ++i) {
      m.frames[i].gain = gains[i];
      s.gain_min = std::min(s.gain_min, gains[i]);
      s.gain_max = std::max(s.gain_max, gains[i]);
    }
  }

  // --- Final rendering --------------------------------------------------------------------------
  // The mosaic is delivered at most max_overview_side_px on a side: when the frames' footprints
  // at their refined poses say it would be larger at full resolution, it is rendered at the
  // coarser resolution it is delivered at (a quarter of the pixels per halving), not rendered
  // finer and shrunk after (the overview then takes the tiles as they are).
  for (auto& f : m.frames) {
    f.renderable = f.pose.CornersBelowHorizon(m.options.min_corner_depression_deg);
  }
  while (m.OverviewFactor(m.ContentBounds(m.final_mpp)) > 1) m.final_mpp *= 2;
  m.tiles.Clear();
  m.metres_per_pixel = m.final_mpp;  // from the preview to the full resolution
  const double render_start = ThreadCpuMs();
  s.frames_rendered = 0;
  for (auto& f : m.frames) {
    if (!f.renderable) {  // its view too oblique at the refined pose (set above)
      if (f.reason.empty()) f.reason = "view too oblique after refinement";
      continue;
    }
    if (!m.Render(f, f.gain)) {
      f.renderable = false;
      f.reason = "the kept copy of the frame could not be read back";
      continue;
    }
    f.renderable = true;
    ++s.frames_rendered;
    while (m.FinalMegapixels() > m.options.max_mosaic_megapixels) m.Coarsen();
  }
  s.render_ms += ThreadCpuMs() - render_start;
  m.final_overview = m.BuildOverview(true, &m.final_georeference);
  s.overview = m.final_georeference;
  if (!m.tiles.error().empty()) return Fail(m.tiles.error());
  m.FillTileFigures();
  m.finished = true;
  s.finish_ms = ThreadCpuMs() - start;
  return s;
}

Image MosaicBuilder::Overview(MosaicGeoreference* georeference) {
  Impl& m = *impl_;
  cv::Mat bgra;
  MosaicGeoreference g;
  if (m.finished) {
    bgra = m.final_overview;
    g = m.final_georeference;
  } else {
    bgra = m.BuildOverview(false, &g);
  }
  if (georeference) *georeference = g;
  Image out;
  if (bgra.empty()) return out;
  out.width = bgra.cols;
  out.height = bgra.rows;
  out.channels = 4;
  // The overview is a view into a larger canvas: copied row by row into the image's pixels.
  out.pixels.resize(bgra.total() * bgra.elemSize());
  bgra.copyTo(cv::Mat(bgra.rows, bgra.cols, bgra.type(), out.pixels.data()));
  return out;
}

Status MosaicBuilder::WriteProducts(const std::string& out_dir, const std::string& prefix) {
  const Impl& m = *impl_;
  if (!m.finished) return Fail(fmt::format("{}: the mosaic is not finished yet", out_dir));
  std::vector<mosaic_internal::FrameFootprint> footprints;
  footprints.reserve(m.frames.size());
  for (const Impl::Frame& f : m.frames) {
    mosaic_internal::FrameFootprint fp;
    fp.name = f.pose.frame_name;
    fp.rendered = f.renderable;
    fp.reason = f.reason;
    fp.pairs = f.pairs;
    fp.gain = f.gain;
    fp.camera_enu_m = f.pose.position_enu_m;
    const CameraIntrinsics& k = f.pose.view.intrinsics;
    std::vector<Eigen::Vector2d> corners;
    for (const Eigen::Vector2d& c :
         {Eigen::Vector2d(0, 0), Eigen::Vector2d(k.width_px, 0),
          Eigen::Vector2d(k.width_px, k.height_px), Eigen::Vector2d(0, k.height_px)}) {
      if (auto g = f.pose.GroundPoint(c, 1)) corners.push_back(*g);
    }
    if (corners.size() == 4) fp.corners_en = corners;
    footprints.push_back(std::move(fp));
  }
  return mosaic_internal::WriteMosaicProducts(out_dir, prefix, m.frame, m.final_overview,
                                              m.final_georeference, m.summary, footprints);
}

}  // namespace aeroasis
