#pragma once
// Georeferenced mosaicking on the ground plane.
//
// As frames arrive, each is projected onto the ground with its pose estimate (camera model,
// attitude, height above ground, position: frame_pose.hpp) and feather-blended into a north-up
// mosaic in the mission's ENU frame: the INCREMENTAL mosaic, usable during the flight (kept at a
// coarser resolution, preview_factor, since the final rendering redoes it). The mosaic
// also registers each frame with the ones it overlaps (its predecessor -- or the navigator's
// registration to it, when given -- and older frames whose footprints overlap: the next survey
// line, an orbit), and keeps a few dozen inlier correspondences per registered pair.
//
// Finish() then REFINES every frame's pose with Ceres: camera position and height, and the
// camera's rotation as a quaternion on Ceres' EigenQuaternionManifold, fitted so that the
// correspondences of every registered pair land on the same ground point, under robust loss,
// with the pose estimates as priors (GPS or IBME positions, compass/IBME headings, tilts,
// altimeter heights). Frames with no registration (a turnaround with no overlap) stay where
// their priors put them: every frame is kept. The camera's vignetting and per-frame gains
// (exposure) are fitted, and all frames are rendered again at their refined poses.
//
// Memory is bounded: the mosaic lives in square tiles of which at most max_cached_tiles are in
// memory (least recently used ones go to disk under the work folder), frames are kept for the
// final rendering within a memory budget (on disk beyond), keypoints only for the last few frames,
// and the resolution halves whenever the mosaic would grow past max_mosaic_megapixels. mosaic.png
// is at most max_overview_side_px on a side: the final rendering is done at full resolution
// when what the frames cover fits it, else at the coarser resolution (halvings) that does.
//
// Products: mosaic.png (BGRA, transparent where no frame reaches), mosaic.json (georeference:
// the ENU geotransform, lat/lon corners, metres per pixel, frame count and the refinement's
// figures), mosaic.geojson (the mosaic's and each frame's footprint, the camera track) and
// mosaic.kml (a GroundOverlay of mosaic.png). OpenCV and Ceres stay out of this header.
#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/frame_pose.hpp"
#include "aeroasis/perception/image_registration.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

struct MosaicOptions {
  // --- Resolution and memory -----------------------------------------------------------------
  // Metres per mosaic pixel; 0: the first frame's ground sample distance times
  // resolution_factor. Halved (coarsened by 2) when a frame's own ground sample distance is more
  // than twice as coarse (a climb), and when the mosaic would exceed max_mosaic_megapixels.
  double metres_per_pixel = 0;
  double resolution_factor = 1.0;
  // The incremental mosaic (the preview during the flight) is kept this many times coarser than
  // the final one, which Finish renders at full resolution (or the coarser one mosaic.png is
  // delivered at); 1: the preview at full resolution.
  int preview_factor = 4;
  double max_mosaic_megapixels = 64;
  int tile_size_px = 256;
  // Tiles held in memory (1 MiB each at the default size); the others are on disk.
  int max_cached_tiles = 96;
  // Folder for tiles and frames on disk; empty: a fresh folder under the system temporary
  // folder, removed with the builder.
  std::string work_dir;
  int max_overview_side_px = 4096;  // mosaic.png, and the final rendering when coarser
  // The frames are kept for the final rendering, in memory up to this many MiB, then on disk as
  // JPEG of this quality.
  double max_frames_in_memory_mb = 192;
  int frame_jpeg_quality = 95;

  // --- Registration between frames -------------------------------------------------------------
  // Used for the frames the mosaic registers itself (all of them when no registration is handed
  // in, and the overlaps with older frames): smaller and with fewer keypoints than navigation's
  // (the poses are known already; a registration here refines them), and without fine SIFT,
  // which is not worth its cost here.
  RegistrationOptions registration = [] {
    RegistrationOptions r;
    r.max_side_px = 640;
    r.max_orb_keypoints = 2000;
    r.fine_sift_fallback = false;
    return r;
  }();
  // Older frames (not the predecessor) registered against each new frame when their footprints
  // overlap: footprint centres closer than overlap_fraction times the shorter footprint side.
  int max_overlap_registrations_per_frame = 2;
  double overlap_fraction = 0.6;
  int keypoint_frames = 40;           // frames whose keypoints are kept as overlap candidates
  double max_keypoint_store_mb = 64;  // and at most this many MiB of them (the oldest go first)
  // An overlap registration is accepted only if the ground shift it implies between the two
  // poses is within this many times the poses' combined position sigma (plus 10 % of the
  // footprint): repeated textures (crop rows) must not pull frames onto the wrong row.
  double overlap_consistency_sigmas = 4.0;
  int correspondences_per_pair = 40;  // inliers kept per registered pair (evenly spread)

  // --- Refinement ------------------------------------------------------------------------------
  bool refine = true;
  double pixel_sigma_px = 1.0;  // correspondence noise, in pixels of the frame
  double huber_sigmas = 2.0;    // robust loss scale of a correspondence, in sigmas
  int max_iterations = 100;
  // A wall-clock limit, unset by default: one read off the host's clock would make the result
  // depend on the machine's load (see SmootherOptions).
  std::optional<double> max_solver_time_s;

  // --- Blending --------------------------------------------------------------------------------
  // Feathering: a frame's weight falls from its centre to its edges as (tent x * tent y)^p; a
  // larger exponent narrows the seam between frames (less ghosting, sharper seams).
  double feather_exponent = 3.0;
  bool gain_compensation = true;
  // The camera's radial fall-off (vignetting), fitted on the frames' block brightness, divided
  // out before blending (else every frame's dark corners print a pattern on the mosaic).
  bool vignetting_correction = true;
  // Frames whose corner rays are flatter than this below the horizon are not rendered (their
  // ground projection runs to the horizon); they are still counted, and said why.
  double min_corner_depression_deg = 15;

  static const ParameterTable<MosaicOptions>& Parameters();
  Status Validate(std::string_view source = "mosaic") const;
  // "name=value ..." of the effective values, then the registration's, for the caller to log.
  std::string Describe() const;
};

// What happened to one frame when it was added.
struct MosaicFrameReport {
  std::size_t index = 0;
  std::string frame_name;
  bool rendered = false;  // projected into the incremental mosaic
  std::string reason;     // why not, when not
  bool registered_to_previous = false;
  int overlap_registrations = 0;  // accepted registrations against older frames
  int overlap_rejected = 0;       // registered but inconsistent with the poses
  double ground_sample_distance_m = 0;
  double ms = 0;  // thread CPU time spent on the frame
};

// A north-up raster georeference: pixel (col, row) has its centre at
// east = west_m + (col + 0.5) * metres_per_pixel, north = north_m - (row + 0.5) * metres_per_pixel
// in the mission's ENU frame.
struct MosaicGeoreference {
  double west_m = 0;
  double north_m = 0;
  double metres_per_pixel = 1;
  int width_px = 0;
  int height_px = 0;

  Eigen::Vector2d PixelToEn(const Eigen::Vector2d& pixel) const;
  Eigen::Vector2d EnToPixel(const Eigen::Vector2d& en) const;
};

struct MosaicSummary {
  int frames = 0;
  int frames_rendered = 0;
  int consecutive_pairs_registered = 0;
  int overlap_pairs_registered = 0;
  int overlap_pairs_rejected = 0;
  int frames_without_registration = 0;  // placed by their priors alone
  // Refinement: Ceres' termination and report line, and the RMS ground distance between the
  // two ground points of each correspondence, before and after (metres).
  bool refined = false;
  std::string refinement_termination;  // "converged", "budget", "failed", "not-run"
  std::string refinement_message;
  int refinement_iterations = 0;
  double refinement_ms = 0;
  double pair_rms_before_m = 0;
  double pair_rms_after_m = 0;
  double mean_position_change_m = 0;
  double max_position_change_m = 0;
  double mean_heading_change_deg = 0;
  double gain_min = 1;
  double gain_max = 1;
  double vignetting_corner = 1;  // fitted brightness at the corners over the centre (1: none)
  // Resolution and tiles.
  double metres_per_pixel = 0;  // of the final rendering's tiles
  int coarsenings = 0;
  int tile_size_px = 0;
  int tiles = 0;                // non-empty tiles of the final mosaic
  int max_tiles_in_memory = 0;  // highest count held at once over the whole run
  int tile_cache_limit = 0;
  long long tiles_written_to_disk = 0;
  long long tiles_read_from_disk = 0;
  // The overview (mosaic.png) and its georeference.
  MosaicGeoreference overview;
  // Timing (thread CPU time), milliseconds.
  double add_frames_ms = 0;
  double registration_ms = 0;  // of which keypoints and registrations
  double render_ms = 0;
  double finish_ms = 0;
};

// The summary as a JSON object (text), for run summaries.
std::string MosaicSummaryJson(const MosaicSummary& summary);

class MosaicBuilder {
 public:
  // Errors: invalid options (naming the field), a work folder that cannot be created.
  static Result<MosaicBuilder> Create(const LocalFrame& frame, MosaicOptions options);
  ~MosaicBuilder();
  MosaicBuilder(MosaicBuilder&&) noexcept;
  MosaicBuilder& operator=(MosaicBuilder&&) noexcept;

  const MosaicOptions& options() const;

  // A registration from an older frame (its index among the frames added) to the new one,
  // computed already (the navigator's loop closures).
  struct Overlap {
    std::size_t index = 0;
    const Registration* registration = nullptr;
  };
  // Adds a frame at its pose estimate and blends it into the incremental mosaic.
  // `to_previous`: a registration from the previously added frame to this one computed already
  // (the navigator's), used instead of registering the pair again; a rejected one says the pair
  // was tried and failed, and the mosaic does not try it again (the navigator's keypoints are the
  // stronger); nullptr: the mosaic registers them itself. `overlaps`: registrations to older
  // frames computed already, kept as overlap pairs when accepted and consistent with the poses,
  // as the mosaic's own overlap registrations are (which max_overlap_registrations_per_frame 0
  // turns off when these are all there is to use). Errors: an unusable image or pose, naming
  // the frame (the frame is not added); a frame too oblique to project is added but not rendered
  // (see the report).
  Result<MosaicFrameReport> AddFrame(const Image& image, const FramePose& pose,
                                     const Registration* to_previous = nullptr,
                                     const std::vector<Overlap>& overlaps = {});
  std::size_t frame_count() const;

  // Replaces the pose estimate (the prior of the refinement) of frame `index`, e.g. with the
  // navigator's smoothed trajectory after the last frame. False for an index never added.
  bool UpdatePose(std::size_t index, const FramePose& pose);
  const FramePose& pose(std::size_t index) const;  // current estimate (refined after Finish)

  // Refines all poses, fits the gains, renders every frame again at its refined pose and builds
  // the overview. Call once, after the last frame.
  Result<MosaicSummary> Finish();
  bool finished() const;

  // The overview (BGRA, alpha 0 where no frame reaches) and its georeference; after Finish the
  // final one, before it the incremental mosaic as it stands.
  Image Overview(MosaicGeoreference* georeference = nullptr);
  // Tiles held in memory now.
  int tiles_in_memory() const;
  const MosaicSummary& summary() const;

  // Writes <prefix>.png, <prefix>.json, <prefix>.geojson and <prefix>.kml into out_dir (after
  // Finish). Errors name the file.
  Status WriteProducts(const std::string& out_dir, const std::string& prefix = "mosaic");

 private:
  MosaicBuilder();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aeroasis
