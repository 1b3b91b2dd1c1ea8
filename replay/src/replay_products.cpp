#include "replay_products.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <exception>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "aeroasis/perception/frame_pose.hpp"
#include "aeroasis/perception/geotiff.hpp"
#include "aeroasis/perception/mosaic.hpp"
#include "aeroasis/perception/terrain_reconstruction.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

// The navigator's loop closures are the mosaic's overlap pairs: it registers no frame itself
// (the navigator registered every consecutive pair already).
MosaicOptions ReplayMosaicOptions() {
  MosaicOptions o;
  o.max_overlap_registrations_per_frame = 0;
  return o;
}

// What both products share: the frames turned into poses as they come (FramePoseStream holds
// back a frame whose height the navigator learns only from the next one), the smoothed
// trajectory applied to every pose at the end, and the frames that could not be used.
class FrameProduct : public ReplayObserver {
 public:
  explicit FrameProduct(const VisualNavigatorOptions& options) : stream_(options) {}

  void OnFrame(const CapturedImage& image, const FrameReport& report) final {
    if (!error_.empty()) return;
    // The CLI boundary: a library exception (OpenCV's, on input it did not expect) stops this
    // product with its message instead of ending the replay.
    try {
      for (auto& ready : stream_.Push(image, report, &dropped_)) {
        if (auto s = Add(ready); !s) {
          dropped_.push_back(s.error().message);
          continue;
        }
        names_.push_back(ready.pose.frame_name);
        poses_.push_back(ready.pose);
      }
    } catch (const std::exception& e) {
      error_ = fmt::format("{}: stopped at {}: {}", name(), report.frame_name, e.what());
    }
  }

  Status Finish(const std::vector<TrajectoryPoint>& trajectory, const fs::path& out_dir,
                nlohmann::json& summary) final {
    stream_.Finish(&dropped_);
    nlohmann::json entry;
    Status status = Ok();
    if (!error_.empty()) {
      status = Fail(error_);
    } else {
      std::map<std::string, const TrajectoryPoint*> smoothed;
      for (const TrajectoryPoint& p : trajectory) smoothed[p.frame_name] = &p;
      for (std::size_t i = 0; i < poses_.size(); ++i) {
        const auto it = smoothed.find(names_[i]);
        if (it == smoothed.end()) continue;
        ApplyTrajectoryPoint(*it->second, &poses_[i]);
        UpdatePose(i, poses_[i]);
      }
      try {
        status = Complete(out_dir, &entry);
      } catch (const std::exception& e) {
        status = Fail(fmt::format("{}: {}", name(), e.what()));
      }
    }
    if (!dropped_.empty()) entry["frames_not_used"] = dropped_;
    for (const auto& d : dropped_) spdlog::warn("{}: {}", name(), d);
    summary[name()] = entry;
    return status;
  }

 protected:
  virtual Status Add(const FramePoseStream::Ready& frame) = 0;
  virtual void UpdatePose(std::size_t index, const FramePose& pose) = 0;
  // Refines, writes the files and fills the summary entry.
  virtual Status Complete(const fs::path& out_dir, nlohmann::json* entry) = 0;

  // The product's builder with its effective options logged; or, when it cannot be made, nothing
  // and the reason in error_.
  template <class Builder>
  std::optional<Builder> Made(Result<Builder> made) {
    if (!made) {
      error_ = made.error().message;
      return std::nullopt;
    }
    spdlog::info("{} options: {}", name(), made->options().Describe());
    return std::move(*made);
  }

  std::string error_;  // the product could not be set up: nothing is done

 private:
  FramePoseStream stream_;
  std::vector<std::string> names_;
  std::vector<FramePose> poses_;
  std::vector<std::string> dropped_;
};

// An RGBA raster laid on white, for a map background (browsers show PNG alpha, but a JPEG of the
// mosaic keeps the report small).
std::vector<std::uint8_t> OnWhite(const Image& bgra) {
  std::vector<std::uint8_t> bgr(static_cast<std::size_t>(bgra.width) * bgra.height * 3, 255);
  for (std::size_t i = 0, j = 0; i < bgra.pixels.size(); i += 4, j += 3) {
    if (bgra.pixels[i + 3] == 0) continue;
    bgr[j] = bgra.pixels[i];
    bgr[j + 1] = bgra.pixels[i + 1];
    bgr[j + 2] = bgra.pixels[i + 2];
  }
  return bgr;
}

class MosaicObserver final : public FrameProduct {
 public:
  MosaicObserver(const LocalFrame& frame, const VisualNavigatorOptions& options)
      : FrameProduct(options),
        frame_(frame),
        mosaic_(Made(MosaicBuilder::Create(frame, ReplayMosaicOptions()))) {}
  std::string name() const override { return "mosaic"; }

  void AddToReport(MapFigure& map, HtmlReport& report) const override {
    if (overview_.empty()) return;
    const Image& overview = overview_;
    const MosaicGeoreference& g = georeference_;
    const std::vector<std::uint8_t> bgr = OnWhite(overview);
    auto encoded = EncodeRaster(overview.width, overview.height, 3, bgr.data(), 1600, 85);
    if (!encoded) {
      spdlog::warn("mosaic: not in the report: {}", encoded.error().message);
      return;
    }
    const MosaicSummary& s = mosaic_->summary();
    // Its own map, with the tracks of the Tracks map over it: the mosaic reaches well beyond the
    // tracks (a frame's footprint), and the Tracks map keeps the scale where their gap shows.
    MapFigure mosaic_map;
    mosaic_map.caption = "The mosaic with the tracks of the map above over it";
    mosaic_map.polylines = map.polylines;
    mosaic_map.background =
        MapBackground{std::move(*encoded),
                      g.west_m,
                      g.west_m + g.width_px * g.metres_per_pixel,
                      g.north_m - g.height_px * g.metres_per_pixel,
                      g.north_m,
                      fmt::format("mosaic of {} frames (mosaic.png, {:.2f} m/px)",
                                  s.frames_rendered, g.metres_per_pixel)};
    report.AddSection("mosaic", "Mosaic")
        .Paragraph(
            "Every frame projected on the ground plane at its refined pose and blended. Files: "
            "mosaic.png (transparent where no frame reaches), mosaic.json (georeference), "
            "mosaic.geojson (outline, footprints, track), mosaic.kml (ground overlay), "
            "mosaic.tif (GeoTIFF, RGBA).")
        .Map(mosaic_map)
        .Summary({
            {"frames", fmt::format("{} rendered of {}", s.frames_rendered, s.frames)},
            {"registered pairs", fmt::format("{} consecutive, {} overlapping ({} rejected)",
                                             s.consecutive_pairs_registered,
                                             s.overlap_pairs_registered, s.overlap_pairs_rejected)},
            {"frames placed by their pose alone", std::to_string(s.frames_without_registration)},
            {"refinement",
             fmt::format("{}, pair RMS {:.2f} m -> {:.2f} m", s.refinement_termination,
                         s.pair_rms_before_m, s.pair_rms_after_m)},
            {"resolution",
             fmt::format("{:.3f} m/px (mosaic.png {:.3f} m/px, {}x{})", s.metres_per_pixel,
                         g.metres_per_pixel, g.width_px, g.height_px)},
            {"tiles", fmt::format("{} of {} px, at most {} in memory (limit {})", s.tiles,
                                  s.tile_size_px, s.max_tiles_in_memory, s.tile_cache_limit)},
        });
  }

 private:
  Status Add(const FramePoseStream::Ready& frame) override {
    std::vector<MosaicBuilder::Overlap> overlaps;
    for (const LoopClosureReport& c : frame.closures) {
      const auto older = index_of_.find(c.keyframe_name);
      if (older != index_of_.end()) overlaps.push_back({older->second, &c.registration});
    }
    auto r = mosaic_->AddFrame(frame.image.image, frame.pose, frame.PairRegistration(), overlaps);
    if (!r) return tl::unexpected(r.error());
    index_of_[frame.pose.frame_name] = mosaic_->frame_count() - 1;
    return Ok();
  }
  void UpdatePose(std::size_t index, const FramePose& pose) override {
    mosaic_->UpdatePose(index, pose);
  }
  Status Complete(const fs::path& out_dir, nlohmann::json* entry) override {
    if (mosaic_->frame_count() == 0) return Fail("no frame could be mosaicked");
    auto s = mosaic_->Finish();
    if (!s) return tl::unexpected(s.error());
    *entry = nlohmann::json::parse(MosaicSummaryJson(*s));
    if (auto w = mosaic_->WriteProducts(out_dir.string()); !w) return w;
    overview_ = mosaic_->Overview(&georeference_);
    if (auto w = WriteOrthophotoGeoTiff((out_dir / "mosaic.tif").string(), frame_, overview_,
                                        georeference_);
        !w) {
      return w;
    }
    (*entry)["files"] = {"mosaic.png", "mosaic.json", "mosaic.geojson", "mosaic.kml", "mosaic.tif"};
    spdlog::info(
        "mosaic: {} of {} frames, {} + {} registered pairs, pair RMS {:.2f} -> {:.2f} m, "
        "{:.3f} m/px",
        s->frames_rendered, s->frames, s->consecutive_pairs_registered, s->overlap_pairs_registered,
        s->pair_rms_before_m, s->pair_rms_after_m, s->metres_per_pixel);
    return Ok();
  }

  LocalFrame frame_;
  std::optional<MosaicBuilder> mosaic_;
  std::map<std::string, std::size_t> index_of_;  // frame name -> index in the mosaic
  Image overview_;                               // for the report
  MosaicGeoreference georeference_;
};

class TerrainObserver final : public FrameProduct {
 public:
  TerrainObserver(const LocalFrame& frame, const VisualNavigatorOptions& options)
      : FrameProduct(options),
        frame_(frame),
        terrain_(Made(TerrainReconstructor::Create(frame, TerrainOptions{}))) {}
  std::string name() const override { return "terrain"; }

  void AddToReport(MapFigure& /*map*/, HtmlReport& report) const override {
    if (!terrain_ || !terrain_->finished() || elevation_png_.empty()) return;
    const ElevationGrid& g = terrain_->elevation();
    const TerrainSummary& s = terrain_->summary();
    MapFigure map;
    map.caption = fmt::format(
        "Elevation grid ({:.1f} m cells), colour from {:.1f} m (dark) to {:.1f} m (yellow), "
        "ENU up of the mission frame, shaded by slope",
        g.resolution_m, s.elevation_p5_m, s.elevation_p95_m);
    map.background = MapBackground{elevation_png_,
                                   g.west_m,
                                   g.west_m + g.cols * g.resolution_m,
                                   g.north_m - g.rows * g.resolution_m,
                                   g.north_m,
                                   "terrain_elevation.png"};
    report.AddSection("terrain", "Terrain structure")
        .Paragraph(
            "Corners tracked from frame to frame, triangulated with the estimated motion and "
            "bundle-adjusted; isolated points removed; the median height per cell. Files: "
            "terrain.ply (point cloud, ENU metres), terrain_grid.csv (elevation, slope, "
            "roughness per cell), terrain_elevation.png, terrain.json, dem.tif (GeoTIFF of the "
            "altitude per cell).")
        .Summary({
            {"points", fmt::format("{} ({} tracks; {} statistical outliers removed)", s.points,
                                   s.tracks, s.outliers_removed)},
            {"bundle adjustment",
             fmt::format("{}, reprojection RMS {:.2f} px -> {:.2f} px", s.bundle_termination,
                         s.reprojection_rms_before_px, s.reprojection_rms_after_px)},
            {"elevation (5th, 50th, 95th percentile)",
             fmt::format("{:.1f}, {:.1f}, {:.1f} m", s.elevation_p5_m, s.elevation_median_m,
                         s.elevation_p95_m)},
            {"height above the altimeter's ground (5th, 50th, 95th)",
             fmt::format("{:.1f}, {:.1f}, {:.1f} m", s.height_above_altimeter_ground_p5_m,
                         s.height_above_altimeter_ground_median_m,
                         s.height_above_altimeter_ground_p95_m)},
            {"median slope, roughness",
             fmt::format("{:.1f} deg, {:.2f} m", s.slope_median_deg, s.roughness_median_m)},
        })
        .Map(map);
  }

 private:
  Status Add(const FramePoseStream::Ready& frame) override {
    auto r = terrain_->AddFrame(
        frame.image.image, frame.pose,
        frame.RegisteredToPrevious() ? &frame.to_previous.homography_b_from_a : nullptr);
    if (!r) return tl::unexpected(r.error());
    return Ok();
  }
  void UpdatePose(std::size_t index, const FramePose& pose) override {
    terrain_->UpdatePose(index, pose);
  }
  Status Complete(const fs::path& out_dir, nlohmann::json* entry) override {
    if (terrain_->frame_count() == 0) return Fail("no frame could be used");
    auto s = terrain_->Finish();
    if (!s) return tl::unexpected(s.error());
    *entry = nlohmann::json::parse(TerrainSummaryJson(*s));
    if (auto w = terrain_->WriteProducts(out_dir.string()); !w) return w;
    if (auto w =
            WriteElevationGeoTiff((out_dir / "dem.tif").string(), frame_, terrain_->elevation());
        !w) {
      return w;
    }
    (*entry)["files"] = {"terrain.ply", "terrain_grid.csv", "terrain_elevation.png", "terrain.json",
                         "dem.tif"};
    std::ifstream png(out_dir / "terrain_elevation.png", std::ios::binary);
    elevation_png_.assign(std::istreambuf_iterator<char>(png), std::istreambuf_iterator<char>());
    spdlog::info(
        "terrain: {} points, reprojection RMS {:.2f} px, elevation {:.1f} .. {:.1f} m (5-95%), "
        "{} grid cells of {:.1f} m",
        s->points, s->reprojection_rms_after_px, s->elevation_p5_m, s->elevation_p95_m,
        s->grid_filled_cells, s->grid_resolution_m);
    return Ok();
  }

  LocalFrame frame_;
  std::optional<TerrainReconstructor> terrain_;
  std::vector<std::uint8_t> elevation_png_;
};

}  // namespace

std::unique_ptr<ReplayObserver> MakeMosaicObserver(const LocalFrame& frame,
                                                   const VisualNavigatorOptions& options) {
  return std::make_unique<MosaicObserver>(frame, options);
}

std::unique_ptr<ReplayObserver> MakeTerrainObserver(const LocalFrame& frame,
                                                    const VisualNavigatorOptions& options) {
  return std::make_unique<TerrainObserver>(frame, options);
}

}  // namespace aeroasis
