#pragma once
// Registration of two overlapping images by a homography: keypoints on a shrunk,
// contrast-equalised copy of each frame, nearest-neighbour matching with Lowe's ratio test, a
// robust homography (USAC MAGSAC++) refined on its inliers, and a QUALITY GATE that rejects a
// registration -- with a reason -- instead of letting a wrong one into navigation.
//
// Successive down-looking frames are the main use (image-based motion estimation, mosaicking);
// the same functions register any pair (the OpenCV graffiti pair in the tests) when the options
// describe what is plausible for it.
//
// Keypoints are extracted once per frame (FrameKeypoints) and reused for every pair the frame takes
// part in. OpenCV stays out of this header.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

// Which keypoints describe a frame.
enum class KeypointMethod {
  kOrb,          // FAST corners with rotated BRIEF: the cheapest, but weaker on low texture
  kSift,         // SIFT: several times ORB's cost, the most reliable on NIR fields and canopy
  kOrbThenSift,  // ORB first; when that fails the gate, SIFT on a coarser copy
                 // (coarse_sift_scale), then SIFT at full size: the cost grows only on hard pairs
  kAffineSift,   // SIFT over simulated affine views (ASIFT): wide-baseline pairs, at many times
                 // SIFT's cost
};
const char* KeypointMethodName(KeypointMethod method);

// One keypoint kind a method registers with (kOrbThenSift tries several, cheapest first).
enum class KeypointTier {
  kOrb = 0,
  kSift = 1,        // fine SIFT (fine_sift_scale)
  kCoarseSift = 2,  // SIFT on the coarser copy (coarse_sift_scale)
  kAffineSift = 3,
};
const char* KeypointTierName(KeypointTier tier);

// Every tunable of registration with its default. Pixel quantities are in pixels of the
// full-resolution input images unless the name says otherwise.
struct RegistrationOptions {
  // --- Keypoints ----------------------------------------------------------------------------
  KeypointMethod method = KeypointMethod::kOrbThenSift;
  // Frames are shrunk (area averaging) so that their longer side is at most this; registration
  // cost grows with the pixel count and down-looking frames carry far more detail than is needed.
  // Each keypoint kind runs on a copy of it shrunk further by its own factor below.
  int max_side_px = 800;
  // CLAHE before detection: near-infrared crop fields and haze leave too little contrast for a
  // global threshold, local equalisation brings their texture up. 0 disables it.
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;  // tiles per image side
  // ORB runs on the registration image shrunk by this factor (640 px at the defaults): FAST
  // corners gain little from finer detail, and ORB is the tier that must stay cheap.
  double orb_scale = 0.8;
  int max_orb_keypoints = 3000;
  // Fine SIFT (kSift, and kOrbThenSift's last resort on the faintest fields, Seneca's bare soil)
  // needs many keypoints and a low contrast threshold there (OpenCV's 0.04 finds almost none).
  int max_sift_keypoints = 3000;
  double sift_contrast_threshold = 0.01;
  // Fine SIFT runs on the registration image shrunk by this factor (560 px at the defaults).
  // SIFT doubles its input for its first octave, where nine in ten of a faint field's keypoints
  // are found, so 560 px still finds them, at about half the cost of 800 px (bench/perception_
  // mosaic; on Seneca the same pairs register as at 800 px; at 0.6 two of them no longer do).
  double fine_sift_scale = 0.7;
  // kOrbThenSift's second try: SIFT on the registration image shrunk by this factor (0: none).
  // Over dense foliage the fine-scale keypoints sit on leaves that do not repeat from one view
  // to the next (parallax, wind); a coarser copy keeps crowns, gaps and shadows, which do.
  double coarse_sift_scale = 0.48;
  // kOrbThenSift's last resort, fine SIFT, may be skipped where its cost is not worth it
  // (loop-closure attempts, which are many and optional).
  bool fine_sift_fallback = true;
  // kOrbThenSift's coarse SIFT tier may be left out for one call (straight from ORB to fine SIFT,
  // or to nothing without the fallback): the navigator does so on a flight where that tier has
  // not been rescuing the pairs ORB rejected.
  bool coarse_sift_attempt = true;
  // Rotations (tilts) simulated by ASIFT: 1 + this many tilt levels of sqrt(2).
  int affine_tilts = 3;

  // --- Matching and estimation ---------------------------------------------------------------
  // Lowe's ratio: a match is kept when its best distance is below this fraction of the second.
  double ratio_test = 0.8;
  // Spatial bucketing of the matches before estimation: at most max_matches_per_bucket (the most
  // distinctive) in each cell of a bucket_grid x bucket_grid grid over the first image (0: no
  // limit). A dense patch off the main plane would otherwise outvote the rest of the overlap.
  int bucket_grid = 8;
  int max_matches_per_bucket = 8;
  // Inlier threshold of the robust homography, full-resolution pixels.
  double ransac_threshold_px = 3.0;
  int max_ransac_iterations = 4000;
  double ransac_confidence = 0.999;

  // --- Quality gate: a registration failing any of these is rejected ------------------------
  int min_matches = 12;
  int min_inliers = 20;
  double min_inlier_ratio = 0.2;  // inliers / ratio-test matches
  double max_rms_px = 2.5;        // RMS transfer error of the inliers, full-resolution pixels
  // Inliers must spread over the overlap: the standard deviation of their positions in the
  // first image, as a fraction of its diagonal. A cluster on one small patch (a repeated
  // pattern, a vehicle) fixes a homography poorly.
  double min_inlier_spread = 0.04;
  // Plausibility of the homography's local affine map at the first image's centre: scale
  // (sqrt of the Jacobian's determinant) within [min_scale, max_scale], anisotropy (ratio of its
  // singular values) at most max_anisotropy, and the local scale across the first image's
  // corners varying by at most max_scale_variation (perspective). Between successive
  // down-looking frames scale and anisotropy stay near 1; the perspective term does not (an
  // ungimballed fixed-wing's frames differ by 10-20 degrees of tilt, 1.5-2.6x across the frame
  // on Seneca), so it bounds only what no real pair shows. A mirrored map (negative determinant)
  // is always rejected.
  double min_scale = 0.5;
  double max_scale = 2.0;
  double max_anisotropy = 1.35;
  double max_scale_variation = 3.0;
  // --- Guided re-registration (RegisterFramesGuided) ------------------------------------------
  // A pair the unguided tiers could not register may be matched again around a PREDICTED
  // homography (from other, independent registrations: the navigator's loop closures): each
  // keypoint of a is matched only among b's keypoints within guided_radius_px of where the
  // prediction puts it, with a ratio test among those. The search window removes most of the
  // ambiguity of repeated low-texture patterns, so fewer inliers suffice; the result must also
  // stay within guided_radius_px of the prediction over the whole predicted overlap, or it is
  // rejected (chance agreements on faint fields fit homographies far from it).
  double guided_radius_px = 80;
  double guided_ratio_test = 0.9;
  int guided_min_inliers = 12;
  double guided_min_inlier_ratio = 0.1;

  // Ranges, units and descriptions (image_registration.cpp); Validate names the first field out
  // of range.
  static const ParameterTable<RegistrationOptions>& Parameters();
  Status Validate(std::string_view source = "registration") const;
  // "method=... name=value ..." of the effective values, for the caller to log at start.
  std::string Describe() const;
};

// The keypoints and descriptors of one frame, computed once and reused for every pair. Extraction
// of a second keypoint kind (ORB then SIFT) happens on first need, so the object keeps the shrunk
// frame it was made from; it is therefore not safe to register the same FrameKeypoints from two
// threads at once.
class FrameKeypoints {
 public:
  FrameKeypoints();
  ~FrameKeypoints();
  FrameKeypoints(FrameKeypoints&&) noexcept;
  FrameKeypoints& operator=(FrameKeypoints&&) noexcept;
  FrameKeypoints(const FrameKeypoints&) = delete;
  FrameKeypoints& operator=(const FrameKeypoints&) = delete;

  int width_px() const;  // full-resolution size of the frame
  int height_px() const;
  // Keypoints found so far per kind (0 when that kind was not extracted yet).
  int orb_count() const;
  int sift_count() const;
  // Bytes held (shrunk frame and descriptors), for bounding keyframe stores.
  std::size_t memory_bytes() const;

  struct Impl;  // defined in image_registration.cpp

 private:
  friend struct RegistrationAccess;  // the registration functions reach the pixels through it
  std::unique_ptr<Impl> impl_;
};

// Shrinks and equalises the frame and extracts the first keypoint kind the method needs. An error
// names the frame (`name`) when the image is empty or not 8-bit 1/3-channel.
Result<FrameKeypoints> ExtractKeypoints(const Image& image, const RegistrationOptions& options,
                                        const std::string& name = "image");

// The frame's ORB descriptors (four 64-bit words each), the strongest max_count by the
// detector's score, strongest first; empty when the frame has no ORB keypoints (a method
// without them). For appearance indexes over keyframes (place_recognition.hpp).
std::vector<std::uint64_t> StrongestBinaryDescriptors(const FrameKeypoints& frame, int max_count);

// Why a registration was rejected; kAccepted when it passed the gate.
enum class RegistrationStatus {
  kAccepted,
  kTooFewKeypoints,       // a frame has fewer keypoints than min_matches
  kTooFewMatches,         // fewer ratio-test matches than min_matches
  kNoHomography,          // the robust estimator found no model
  kTooFewInliers,         // inliers < min_inliers
  kLowInlierRatio,        // inliers / matches < min_inlier_ratio
  kHighResidual,          // inlier RMS > max_rms_px
  kClusteredInliers,      // inlier spread < min_inlier_spread
  kImplausibleHomography  // scale, anisotropy, perspective or mirroring out of bounds
};
const char* RegistrationStatusName(RegistrationStatus status);

struct Registration {
  RegistrationStatus status = RegistrationStatus::kNoHomography;
  std::string reason;  // what failed, with the measured value and the bound; empty if accepted
  KeypointMethod method_used = KeypointMethod::kOrb;  // the kind the result comes from
  KeypointTier tier_used = KeypointTier::kOrb;        // the tier the result comes from
  std::vector<KeypointTier> tiers_tried;              // in order, tier_used last
  // Maps full-resolution pixels of the first image to the second: x_b ~ H x_a. Identity when no
  // model was found.
  Eigen::Matrix3d homography_b_from_a = Eigen::Matrix3d::Identity();
  int matches = 0;  // after the ratio test
  int inliers = 0;
  double inlier_ratio = 0;
  double rms_px = 0;
  double inlier_spread = 0;
  // The local affine map at the first image's centre: scale, rotation (degrees, positive
  // clockwise in the image), anisotropy; and the scale variation across the corners.
  double scale = 0;
  double rotation_deg = 0;
  double anisotropy = 0;
  double scale_variation = 0;
  // Registered by RegisterFramesGuided (around a prediction), not by the unguided tiers.
  bool guided = false;
  // The inlier correspondences, full-resolution pixels (for motion estimation and mosaicking).
  std::vector<Eigen::Vector2d> points_a;
  std::vector<Eigen::Vector2d> points_b;

  bool accepted() const { return status == RegistrationStatus::kAccepted; }
};

// Registers frame a to frame b and applies the quality gate. With kOrbThenSift, a pair that fails
// with ORB is retried with SIFT (extracted on first need); the reason then names every attempt.
Registration RegisterFrames(const FrameKeypoints& a, const FrameKeypoints& b,
                            const RegistrationOptions& options);

// Registers frame a to frame b around a predicted homography (x_b ~ P x_a), with fine SIFT
// keypoints (extracted on first need where the frames still can), the guided options above and
// the rest of the quality gate. For pairs the unguided tiers rejected; the prediction must come
// from evidence independent of this pair.
Registration RegisterFramesGuided(const FrameKeypoints& a, const FrameKeypoints& b,
                                  const Eigen::Matrix3d& predicted_b_from_a,
                                  const RegistrationOptions& options);

// Extracts both frames' keypoints and registers them: the one-pair convenience.
Result<Registration> RegisterImages(const Image& a, const Image& b,
                                    const RegistrationOptions& options);

// Limits the worker threads OpenCV may use for keypoints and matching (process-wide). 1 keeps all
// registration work on the calling thread, which is how its per-frame budget is stated and timed.
void SetRegistrationThreads(int threads);

// Maps a pixel through a homography (x_b ~ H x_a).
Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& p);

}  // namespace aeroasis
