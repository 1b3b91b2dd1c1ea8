#include "aeroasis/perception/image_registration.hpp"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <thread>
#include <utility>

#include "hamming_match.hpp"

namespace aeroasis {

const char* KeypointMethodName(KeypointMethod method) {
  switch (method) {
    case KeypointMethod::kOrb:
      return "orb";
    case KeypointMethod::kSift:
      return "sift";
    case KeypointMethod::kOrbThenSift:
      return "orb-then-sift";
    case KeypointMethod::kAffineSift:
      return "affine-sift";
  }
  return "unknown";
}

const char* KeypointTierName(KeypointTier tier) {
  switch (tier) {
    case KeypointTier::kOrb:
      return "orb";
    case KeypointTier::kSift:
      return "sift";
    case KeypointTier::kCoarseSift:
      return "coarse-sift";
    case KeypointTier::kAffineSift:
      return "affine-sift";
  }
  return "unknown";
}

const char* RegistrationStatusName(RegistrationStatus status) {
  switch (status) {
    case RegistrationStatus::kAccepted:
      return "accepted";
    case RegistrationStatus::kTooFewKeypoints:
      return "too-few-keypoints";
    case RegistrationStatus::kTooFewMatches:
      return "too-few-matches";
    case RegistrationStatus::kNoHomography:
      return "no-homography";
    case RegistrationStatus::kTooFewInliers:
      return "too-few-inliers";
    case RegistrationStatus::kLowInlierRatio:
      return "low-inlier-ratio";
    case RegistrationStatus::kHighResidual:
      return "high-residual";
    case RegistrationStatus::kClusteredInliers:
      return "clustered-inliers";
    case RegistrationStatus::kImplausibleHomography:
      return "implausible-homography";
  }
  return "unknown";
}

const ParameterTable<RegistrationOptions>& RegistrationOptions::Parameters() {
  static const ParameterTable<RegistrationOptions> table({
      {"max_side_px", &RegistrationOptions::max_side_px, ParameterRange::Closed(64, 8192), "px",
       "frames are shrunk so their longer side is at most this"},
      {"clahe_clip_limit", &RegistrationOptions::clahe_clip_limit, ParameterRange::Closed(0, 40),
       "", "CLAHE before detection; 0 disables it"},
      {"clahe_tiles", &RegistrationOptions::clahe_tiles, ParameterRange::Closed(1, 64), "",
       "CLAHE tiles per image side"},
      {"orb_scale", &RegistrationOptions::orb_scale, ParameterRange::OpenClosed(0.1, 1), "",
       "ORB runs on the registration image shrunk by this"},
      {"max_orb_keypoints", &RegistrationOptions::max_orb_keypoints,
       ParameterRange::Closed(10, 100000), "", "ORB keypoints at most"},
      {"max_sift_keypoints", &RegistrationOptions::max_sift_keypoints,
       ParameterRange::Closed(10, 100000), "", "fine SIFT keypoints at most"},
      {"sift_contrast_threshold", &RegistrationOptions::sift_contrast_threshold,
       ParameterRange::Open(0, 1), "", "fine SIFT contrast threshold (faint fields need it low)"},
      {"fine_sift_scale", &RegistrationOptions::fine_sift_scale, ParameterRange::OpenClosed(0.1, 1),
       "", "fine SIFT runs on the registration image shrunk by this"},
      {"coarse_sift_scale", &RegistrationOptions::coarse_sift_scale,
       ParameterRange::ClosedOpen(0, 1), "",
       "the second try: SIFT on a copy shrunk by this (0: none)"},
      {"fine_sift_fallback",
       &RegistrationOptions::fine_sift_fallback,
       {},
       "",
       "fine SIFT as the last resort"},
      {"coarse_sift_attempt",
       &RegistrationOptions::coarse_sift_attempt,
       {},
       "",
       "try the coarse SIFT tier (else straight from ORB to fine SIFT)"},
      {"affine_tilts", &RegistrationOptions::affine_tilts, ParameterRange::Closed(0, 6), "",
       "ASIFT tilt levels of sqrt(2)"},
      {"ratio_test", &RegistrationOptions::ratio_test, ParameterRange::OpenClosed(0, 1), "",
       "Lowe's ratio"},
      {"bucket_grid", &RegistrationOptions::bucket_grid, ParameterRange::Closed(1, 64), "",
       "matches are bucketed on a grid this many cells a side"},
      {"max_matches_per_bucket", &RegistrationOptions::max_matches_per_bucket,
       ParameterRange::AtLeast(0), "", "the most distinctive matches kept per cell (0: no limit)"},
      {"ransac_threshold_px", &RegistrationOptions::ransac_threshold_px,
       ParameterRange::OpenClosed(0, 100), "px", "inlier threshold of the robust homography"},
      {"max_ransac_iterations", &RegistrationOptions::max_ransac_iterations,
       ParameterRange::Closed(10, 1000000), "", "RANSAC iterations at most"},
      {"ransac_confidence", &RegistrationOptions::ransac_confidence, ParameterRange::Open(0.5, 1),
       "", "RANSAC confidence"},
      {"min_matches", &RegistrationOptions::min_matches, ParameterRange::AtLeast(4), "",
       "ratio-test matches needed (a homography needs 4)"},
      {"min_inliers", &RegistrationOptions::min_inliers, ParameterRange::AtLeast(4), "",
       "inliers needed (a homography needs 4)"},
      {"min_inlier_ratio", &RegistrationOptions::min_inlier_ratio, ParameterRange::Closed(0, 1), "",
       "inliers / ratio-test matches at least this"},
      {"max_rms_px", &RegistrationOptions::max_rms_px, ParameterRange::Above(0), "px",
       "RMS transfer error of the inliers at most this"},
      {"min_inlier_spread", &RegistrationOptions::min_inlier_spread,
       ParameterRange::ClosedOpen(0, 1), "", "inlier position spread, of the first image diagonal"},
      {"min_scale", &RegistrationOptions::min_scale, ParameterRange::OpenClosed(0, 1), "",
       "the local scale at the centre at least this"},
      {"max_scale", &RegistrationOptions::max_scale, ParameterRange::AtLeast(1), "",
       "and at most this"},
      {"max_anisotropy", &RegistrationOptions::max_anisotropy, ParameterRange::AtLeast(1), "",
       "the local map's singular value ratio at most this"},
      {"max_scale_variation", &RegistrationOptions::max_scale_variation, ParameterRange::AtLeast(1),
       "", "the local scale across the corners varies by at most this"},
      {"guided_radius_px", &RegistrationOptions::guided_radius_px,
       ParameterRange::OpenClosed(0, 1000), "px",
       "guided matching searches this far from the prediction"},
      {"guided_ratio_test", &RegistrationOptions::guided_ratio_test,
       ParameterRange::OpenClosed(0, 1), "", "ratio test of guided matching"},
      {"guided_min_inliers", &RegistrationOptions::guided_min_inliers, ParameterRange::AtLeast(8),
       "", "inliers a guided registration needs (the refinement needs 8)"},
      {"guided_min_inlier_ratio", &RegistrationOptions::guided_min_inlier_ratio,
       ParameterRange::Closed(0, 1), "", "guided inliers / matches at least this"},
  });
  return table;
}

Status RegistrationOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (!(coarse_sift_scale == 0 || coarse_sift_scale > 0.1)) {
    return Fail(fmt::format("{}.coarse_sift_scale: expected 0 or (0.1, 1), got {}", source,
                            coarse_sift_scale));
  }
  return Ok();
}

std::string RegistrationOptions::Describe() const {
  return fmt::format("method={} {}", KeypointMethodName(method), Parameters().Describe(*this));
}

// ---------------------------------------------------------------------------------------------
// Keypoints

namespace {

// One kind of keypoints of a frame: positions in full-resolution pixels and their descriptors.
struct KeypointSet {
  bool extracted = false;
  std::vector<cv::Point2f> points;
  std::vector<float> responses;  // the detector's score of each point
  cv::Mat descriptors;           // one row per point; CV_8U (binary, ORB) or CV_32F (SIFT)
};

constexpr int kKinds = 4;

KeypointMethod MethodOf(KeypointTier kind) {
  switch (kind) {
    case KeypointTier::kOrb:
      return KeypointMethod::kOrb;
    case KeypointTier::kSift:
    case KeypointTier::kCoarseSift:
      return KeypointMethod::kSift;
    case KeypointTier::kAffineSift:
      return KeypointMethod::kAffineSift;
  }
  return KeypointMethod::kOrb;
}

// The kinds a method tries, in order.
std::vector<KeypointTier> KindsOf(KeypointMethod method, double coarse_scale, bool fine_sift,
                                  bool coarse_sift = true) {
  switch (method) {
    case KeypointMethod::kOrb:
      return {KeypointTier::kOrb};
    case KeypointMethod::kSift:
      return {KeypointTier::kSift};
    case KeypointMethod::kOrbThenSift: {
      // The coarse copy first: it costs a fraction as much and registers what fine SIFT does on
      // all but the faintest fields.
      std::vector<KeypointTier> tiers{KeypointTier::kOrb};
      if (coarse_scale > 0 && coarse_sift) tiers.push_back(KeypointTier::kCoarseSift);
      // Without a coarse copy at all, fine SIFT is the method's only SIFT.
      if (fine_sift || !(coarse_scale > 0)) tiers.push_back(KeypointTier::kSift);
      return tiers;
    }
    case KeypointMethod::kAffineSift:
      return {KeypointTier::kAffineSift};
  }
  return {KeypointTier::kSift};
}

}  // namespace

struct FrameKeypoints::Impl {
  int width = 0;
  int height = 0;
  double scale = 1;  // shrunk = full * scale
  cv::Mat shrunk;    // equalised 8-bit grey frame keypoints are found on; released once unneeded
  KeypointSet sets[kKinds];
};

FrameKeypoints::FrameKeypoints() : impl_(std::make_unique<Impl>()) {}
FrameKeypoints::~FrameKeypoints() = default;
FrameKeypoints::FrameKeypoints(FrameKeypoints&&) noexcept = default;
FrameKeypoints& FrameKeypoints::operator=(FrameKeypoints&&) noexcept = default;
int FrameKeypoints::width_px() const { return impl_->width; }
int FrameKeypoints::height_px() const { return impl_->height; }
int FrameKeypoints::orb_count() const {
  return static_cast<int>(impl_->sets[static_cast<int>(KeypointTier::kOrb)].points.size());
}
int FrameKeypoints::sift_count() const {
  return static_cast<int>(impl_->sets[static_cast<int>(KeypointTier::kSift)].points.size());
}
std::size_t FrameKeypoints::memory_bytes() const {
  std::size_t bytes = impl_->shrunk.total() * impl_->shrunk.elemSize();
  for (const KeypointSet& set : impl_->sets) {
    bytes += set.points.size() * sizeof(cv::Point2f) +
             set.descriptors.total() * set.descriptors.elemSize();
  }
  return bytes;
}

struct RegistrationAccess {
  static FrameKeypoints::Impl& Of(const FrameKeypoints& f) { return *f.impl_; }
};

namespace {

// Extracts one kind of keypoints on the shrunk frame, storing positions in full-resolution pixels.
void Extract(FrameKeypoints::Impl& f, KeypointTier kind, const RegistrationOptions& options) {
  KeypointSet& set = f.sets[static_cast<int>(kind)];
  if (set.extracted) return;
  assert(!f.shrunk.empty());
  cv::Ptr<cv::Feature2D> detector;
  switch (kind) {
    case KeypointTier::kOrb:
      // A low FAST threshold keeps corners on faint field texture; the Harris score then keeps
      // the strongest max_orb_keypoints of them.
      detector = cv::ORB::create(options.max_orb_keypoints, 1.2F, 8, 31, 0, 2,
                                 cv::ORB::HARRIS_SCORE, 31, 10);
      break;
    case KeypointTier::kSift:
    case KeypointTier::kCoarseSift:
      detector = cv::SIFT::create(options.max_sift_keypoints, 3, options.sift_contrast_threshold);
      break;
    case KeypointTier::kAffineSift:
      detector = cv::AffineFeature::create(
          cv::SIFT::create(options.max_sift_keypoints, 3, options.sift_contrast_threshold),
          options.affine_tilts, 0);
      break;
  }
  std::vector<cv::KeyPoint> keypoints;
  double scale = f.scale;
  const double relative = kind == KeypointTier::kOrb          ? options.orb_scale
                          : kind == KeypointTier::kCoarseSift ? options.coarse_sift_scale
                          : kind == KeypointTier::kSift       ? options.fine_sift_scale
                                                              : 1.0;
  if (relative < 1.0) {
    cv::Mat smaller;
    cv::resize(f.shrunk, smaller, cv::Size(), relative, relative, cv::INTER_AREA);
    scale = f.scale * static_cast<double>(smaller.cols) / f.shrunk.cols;
    detector->detectAndCompute(smaller, cv::noArray(), keypoints, set.descriptors);
  } else {
    detector->detectAndCompute(f.shrunk, cv::noArray(), keypoints, set.descriptors);
  }
  set.points.reserve(keypoints.size());
  set.responses.reserve(keypoints.size());
  for (const cv::KeyPoint& k : keypoints) set.responses.push_back(k.response);
  // Pixel centres: a shrunk pixel i covers full-resolution [i/s - 0.5, (i+1)/s - 0.5).
  const double inv = 1.0 / scale;
  for (const cv::KeyPoint& k : keypoints) {
    set.points.emplace_back(static_cast<float>((k.pt.x + 0.5) * inv - 0.5),
                            static_cast<float>((k.pt.y + 0.5) * inv - 0.5));
  }
  set.extracted = true;
}

// Whether the shrunk frame may still be needed for a kind not yet extracted. A frame may later be
// registered with options other than those of this call (a loop closure's cheaper ones, then a
// full attempt), so it is kept until every kind the tiered method can use has been extracted;
// at 800 px that is under half a megabyte a frame, released with the frame.
bool MayNeedShrunk(const FrameKeypoints::Impl& f, const RegistrationOptions& options) {
  const KeypointMethod widest = options.method == KeypointMethod::kAffineSift
                                    ? KeypointMethod::kAffineSift
                                    : KeypointMethod::kOrbThenSift;
  for (KeypointTier kind : KindsOf(widest, options.coarse_sift_scale, true)) {
    if (!f.sets[static_cast<int>(kind)].extracted) return true;
  }
  return false;
}

Eigen::Matrix3d ToEigen(const cv::Mat& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m.at<double>(r, c);
  return e;
}

}  // namespace

std::vector<std::uint64_t> StrongestBinaryDescriptors(const FrameKeypoints& frame, int max_count) {
  const KeypointSet& set = RegistrationAccess::Of(frame).sets[static_cast<int>(KeypointTier::kOrb)];
  std::vector<std::uint64_t> words;
  if (!set.extracted || set.descriptors.rows == 0 || max_count <= 0) return words;
  assert(set.descriptors.type() == CV_8U && set.descriptors.cols == 32);
  assert(set.responses.size() == static_cast<std::size_t>(set.descriptors.rows));
  std::vector<int> order(static_cast<std::size_t>(set.descriptors.rows));
  std::iota(order.begin(), order.end(), 0);
  // Strongest first; equal scores keep the detector's order, so the choice is deterministic.
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return set.responses[a] > set.responses[b]; });
  order.resize(std::min(order.size(), static_cast<std::size_t>(max_count)));
  words.resize(order.size() * 4);
  for (std::size_t i = 0; i < order.size(); ++i) {
    std::memcpy(words.data() + 4 * i, set.descriptors.ptr<std::uint8_t>(order[i]), 32);
  }
  return words;
}

void SetRegistrationThreads(int threads) { cv::setNumThreads(std::max(1, threads)); }

Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  return q.hnormalized();
}

Result<FrameKeypoints> ExtractKeypoints(const Image& image, const RegistrationOptions& options,
                                        const std::string& name) {
  if (auto valid = options.Validate(); !valid) return tl::unexpected(valid.error());
  if (image.width < 16 || image.height < 16 || (image.channels != 1 && image.channels != 3) ||
      image.pixels.size() !=
          static_cast<std::size_t>(image.width) * image.height * image.channels) {
    return Fail(
        fmt::format("{}: expected an 8-bit 1- or 3-channel image of at least 16x16 pixels with "
                    "width*height*channels bytes, got {}x{}x{} with {} bytes",
                    name, image.width, image.height, image.channels, image.pixels.size()));
  }
  FrameKeypoints frame;
  FrameKeypoints::Impl& f = RegistrationAccess::Of(frame);
  f.width = image.width;
  f.height = image.height;
  // cv::Mat only reads through this pointer; the Image keeps ownership.
  const cv::Mat wrapped(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
                        const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat grey;
  if (image.channels == 3) {
    cv::cvtColor(wrapped, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = wrapped;
  }
  const int longer = std::max(image.width, image.height);
  if (longer > options.max_side_px) {
    f.scale = static_cast<double>(options.max_side_px) / longer;
    cv::resize(grey, f.shrunk, cv::Size(), f.scale, f.scale, cv::INTER_AREA);
    // The achieved size is rounded; the scale that maps pixel centres must match it.
    f.scale = static_cast<double>(f.shrunk.cols) / image.width;
  } else {
    f.shrunk = grey.clone();
  }
  if (options.clahe_clip_limit > 0) {
    const auto clahe = cv::createCLAHE(options.clahe_clip_limit,
                                       cv::Size(options.clahe_tiles, options.clahe_tiles));
    clahe->apply(f.shrunk, f.shrunk);
  }
  Extract(f, KindsOf(options.method, options.coarse_sift_scale, true).front(), options);
  if (!MayNeedShrunk(f, options)) f.shrunk.release();
  return frame;
}

// ---------------------------------------------------------------------------------------------
// Matching, estimation and the gate

namespace {

struct Matches {
  std::vector<cv::Point2f> a;
  std::vector<cv::Point2f> b;
  std::vector<double> quality;  // best / second-best distance: lower is more distinctive
};

// Descriptor rows as packed 64-bit words (ORB's 32 bytes per row).
std::vector<std::uint64_t> PackBinary(const cv::Mat& d) {
  assert(d.type() == CV_8U && d.cols == 32);
  std::vector<std::uint64_t> words(static_cast<std::size_t>(d.rows) * 4);
  for (int r = 0; r < d.rows; ++r) {
    std::memcpy(words.data() + 4 * static_cast<std::size_t>(r), d.ptr<std::uint8_t>(r), 32);
  }
  return words;
}

// Nearest neighbours a -> b with Lowe's ratio test, each point of b used at most once (the
// closest claim wins): a many-to-one match would count one piece of evidence several times.
Matches MatchKeypoints(const KeypointSet& a, const KeypointSet& b, double ratio) {
  Matches out;
  if (a.descriptors.rows < 2 || b.descriptors.rows < 2) return out;
  std::vector<registration_internal::TwoNearest> nearest(
      static_cast<std::size_t>(a.descriptors.rows));
  if (a.descriptors.type() == CV_8U && a.descriptors.cols == 32) {
    const std::vector<std::uint64_t> qa = PackBinary(a.descriptors);
    const std::vector<std::uint64_t> tb = PackBinary(b.descriptors);
    static const registration_internal::HammingKernel kernel =
        registration_internal::AvailableHammingKernels().front();
    registration_internal::HammingTwoNearest(qa.data(), a.descriptors.rows, tb.data(),
                                             b.descriptors.rows, nearest.data(), kernel);
  } else {
    // Randomised k-d trees: approximate, an order of magnitude faster than brute force on 128-D
    // SIFT descriptors; the ratio test discards the ambiguous cases the approximation affects.
    // FLANN draws its random trees from std::rand and OpenCV's global RNG: seeding both here
    // makes every registration depend on its two frames only, not on what the process did
    // before (a replay of one flight gives the same figures alone or inside the benchmark).
    std::srand(0x5eed);
    cv::theRNG().state = 0x5eed;
    // Not const only because knnSearch is not: it reads the trees, so two searches may share it.
    cv::flann::Index index(b.descriptors, cv::flann::KDTreeIndexParams(4), cvflann::FLANN_DIST_L2);
    const int queries = a.descriptors.rows;
    const auto search = [&](int begin, int end) {
      cv::Mat indices;
      cv::Mat distances;  // squared L2
      index.knnSearch(a.descriptors.rowRange(begin, end), indices, distances, 2,
                      cv::flann::SearchParams(48));
      for (int i = begin; i < end; ++i) {
        const int* idx = indices.ptr<int>(i - begin);
        const float* d = distances.ptr<float>(i - begin);
        if (idx[0] < 0 || idx[1] < 0) continue;
        // Distances are compared as a ratio only, so float-to-int scaling is harmless here.
        nearest[static_cast<std::size_t>(i)].best = idx[0];
        nearest[static_cast<std::size_t>(i)].best_distance =
            static_cast<int>(std::sqrt(d[0]) * 1024.0F);
        nearest[static_cast<std::size_t>(i)].second_distance =
            static_cast<int>(std::sqrt(d[1]) * 1024.0F);
      }
    };
    if (queries >= 1000 && cv::getNumThreads() > 1) {
      // Half the queries on a second core (a fine SIFT pair: ~60 ms of search).
      std::thread first_half([&] { search(0, queries / 2); });
      search(queries / 2, queries);
      first_half.join();
    } else {
      search(0, queries);
    }
  }
  std::vector<int> best_for_b(static_cast<std::size_t>(b.descriptors.rows), -1);
  std::vector<int> best_distance(static_cast<std::size_t>(b.descriptors.rows), 1 << 30);
  for (std::size_t i = 0; i < nearest.size(); ++i) {
    const registration_internal::TwoNearest& n = nearest[i];
    if (n.best < 0 || !(n.best_distance < ratio * n.second_distance)) continue;
    const auto j = static_cast<std::size_t>(n.best);
    if (n.best_distance < best_distance[j]) {
      best_distance[j] = n.best_distance;
      best_for_b[j] = static_cast<int>(i);
    }
  }
  for (std::size_t j = 0; j < best_for_b.size(); ++j) {
    if (best_for_b[j] < 0) continue;
    const registration_internal::TwoNearest& n = nearest[static_cast<std::size_t>(best_for_b[j])];
    out.a.push_back(a.points[static_cast<std::size_t>(best_for_b[j])]);
    out.b.push_back(b.points[j]);
    out.quality.push_back(
        n.second_distance > 0 ? static_cast<double>(n.best_distance) / n.second_distance : 0.0);
  }
  return out;
}

// Keeps at most `per_cell` matches (the most distinctive) in each cell of a grid over the first
// image. Texture is rarely spread evenly: a dense patch (a lawn, a strip of wall at the bottom
// of the frame) would otherwise outvote the rest of the overlap, and a patch off the main plane
// then bends the homography toward itself.
Matches Bucket(const Matches& m, int width, int height, int cells, int per_cell) {
  if (per_cell <= 0 || cells <= 0) return m;
  std::vector<std::vector<std::size_t>> grid(static_cast<std::size_t>(cells * cells));
  for (std::size_t i = 0; i < m.a.size(); ++i) {
    const int cx = std::clamp(static_cast<int>(m.a[i].x * cells / width), 0, cells - 1);
    const int cy = std::clamp(static_cast<int>(m.a[i].y * cells / height), 0, cells - 1);
    grid[static_cast<std::size_t>(cy * cells + cx)].push_back(i);
  }
  Matches out;
  for (auto& cell : grid) {
    std::sort(cell.begin(), cell.end(),
              [&](std::size_t x, std::size_t y) { return m.quality[x] < m.quality[y]; });
    for (std::size_t k = 0; k < cell.size() && k < static_cast<std::size_t>(per_cell); ++k) {
      out.a.push_back(m.a[cell[k]]);
      out.b.push_back(m.b[cell[k]]);
      out.quality.push_back(m.quality[cell[k]]);
    }
  }
  return out;
}

// Jacobian of x -> H x at p (pixels).
Eigen::Matrix2d LocalJacobian(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  const double w = q.z();
  Eigen::Matrix2d j;
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) j(r, c) = (h(r, c) * w - q(r) * h(2, c)) / (w * w);
  }
  return j;
}

// Fills the gate's geometric measures of a homography and returns what is implausible, if any.
std::string CheckPlausibility(Registration& r, int width, int height,
                              const RegistrationOptions& options) {
  Eigen::Matrix3d& h = r.homography_b_from_a;
  const Eigen::Vector2d centre((width - 1) / 2.0, (height - 1) / 2.0);
  // Fix the projective sign so that the centre maps with a positive denominator.
  if ((h * centre.homogeneous()).z() < 0) h = -h;
  const std::array<Eigen::Vector2d, 4> corners = {
      Eigen::Vector2d(0, 0), Eigen::Vector2d(width - 1, 0), Eigen::Vector2d(0, height - 1),
      Eigen::Vector2d(width - 1, height - 1)};
  for (const auto& c : corners) {
    if ((h * c.homogeneous()).z() <= 0) {
      return "the homography's horizon crosses the first image (a corner maps behind the camera)";
    }
  }
  const Eigen::Matrix2d j = LocalJacobian(h, centre);
  const double det = j.determinant();
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(j);
  const Eigen::Vector2d sv = svd.singularValues();
  r.scale = std::sqrt(std::abs(det));
  r.anisotropy = sv(1) > 0 ? sv(0) / sv(1) : std::numeric_limits<double>::infinity();
  r.rotation_deg =
      std::atan2(j(1, 0) - j(0, 1), j(0, 0) + j(1, 1)) * 180.0 / 3.14159265358979323846;
  double lo = r.scale;
  double hi = r.scale;
  for (const auto& c : corners) {
    const double s = std::sqrt(std::abs(LocalJacobian(h, c).determinant()));
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  r.scale_variation = lo > 0 ? hi / lo : std::numeric_limits<double>::infinity();
  if (det <= 0) return fmt::format("mirrored or degenerate map (local determinant {:.3g})", det);
  if (r.scale < options.min_scale || r.scale > options.max_scale) {
    return fmt::format("scale {:.3f} outside [{}, {}]", r.scale, options.min_scale,
                       options.max_scale);
  }
  if (r.anisotropy > options.max_anisotropy) {
    return fmt::format("anisotropy (shear) {:.3f} > {}", r.anisotropy, options.max_anisotropy);
  }
  if (r.scale_variation > options.max_scale_variation) {
    return fmt::format("perspective: local scale varies {:.3f}x across the image > {}",
                       r.scale_variation, options.max_scale_variation);
  }
  return {};
}

// Transfer errors of all matches under h, full-resolution pixels.
std::vector<double> TransferErrors(const Eigen::Matrix3d& h, const Matches& m) {
  std::vector<double> e(m.a.size());
  for (std::size_t i = 0; i < m.a.size(); ++i) {
    const Eigen::Vector2d pa(m.a[i].x, m.a[i].y);
    const Eigen::Vector2d pb(m.b[i].x, m.b[i].y);
    const Eigen::Vector3d q = h * pa.homogeneous();
    e[i] = q.z() > 0 ? (q.hnormalized() - pb).norm() : std::numeric_limits<double>::infinity();
  }
  return e;
}

Registration FitAndGate(const Matches& m, KeypointTier kind, int width, int height,
                        const RegistrationOptions& options);

// One registration attempt with one keypoint kind.
Registration RegisterWith(const KeypointSet& ka, const KeypointSet& kb, KeypointTier kind,
                          int width, int height, const RegistrationOptions& options) {
  const int na = static_cast<int>(ka.points.size());
  const int nb = static_cast<int>(kb.points.size());
  if (std::min(na, nb) < options.min_matches) {
    Registration r;
    r.method_used = MethodOf(kind);
    r.tier_used = kind;
    r.status = RegistrationStatus::kTooFewKeypoints;
    r.reason = fmt::format("{}: too few keypoints ({} and {}, need {})", KeypointTierName(kind), na,
                           nb, options.min_matches);
    return r;
  }
  const Matches m = Bucket(MatchKeypoints(ka, kb, options.ratio_test), width, height,
                           options.bucket_grid, options.max_matches_per_bucket);
  return FitAndGate(m, kind, width, height, options);
}

// Robust homography, refinement and the quality gate over a set of matches.
Registration FitAndGate(const Matches& m, KeypointTier kind, int width, int height,
                        const RegistrationOptions& options) {
  Registration r;
  r.method_used = MethodOf(kind);
  r.tier_used = kind;
  const auto reject = [&](RegistrationStatus status, std::string why) {
    r.status = status;
    r.reason = fmt::format("{}: {}", KeypointTierName(kind), why);
    return r;
  };
  r.matches = static_cast<int>(m.a.size());
  if (r.matches < options.min_matches) {
    return reject(RegistrationStatus::kTooFewMatches,
                  fmt::format("too few matches after the ratio test ({} < {})", r.matches,
                              options.min_matches));
  }
  cv::Mat mask;
  const cv::Mat h_cv =
      cv::findHomography(m.a, m.b, cv::USAC_MAGSAC, options.ransac_threshold_px, mask,
                         options.max_ransac_iterations, options.ransac_confidence);
  if (h_cv.empty()) {
    return reject(
        RegistrationStatus::kNoHomography,
        fmt::format("the robust estimator found no homography from {} matches", r.matches));
  }
  Eigen::Matrix3d h = ToEigen(h_cv);
  // Refinement: least squares (with OpenCV's Levenberg-Marquardt polish) on the inliers, then
  // the inliers again under the refined model. MAGSAC's model is fitted to a minimal sample
  // weighted by its own inlier scores; the polish takes the corner error on the graffiti pair
  // from a few pixels to about one.
  std::vector<double> errors = TransferErrors(h, m);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<cv::Point2f> ia;
    std::vector<cv::Point2f> ib;
    for (std::size_t i = 0; i < errors.size(); ++i) {
      if (errors[i] <= options.ransac_threshold_px) {
        ia.push_back(m.a[i]);
        ib.push_back(m.b[i]);
      }
    }
    if (static_cast<int>(ia.size()) < 8) break;
    const cv::Mat refined = cv::findHomography(ia, ib, 0);
    if (refined.empty()) break;
    const Eigen::Matrix3d candidate = ToEigen(refined);
    const std::vector<double> candidate_errors = TransferErrors(candidate, m);
    const auto count = [&](const std::vector<double>& e) {
      return std::count_if(e.begin(), e.end(),
                           [&](double x) { return x <= options.ransac_threshold_px; });
    };
    // Keep the refinement only when it does not lose support (a bad least-squares step on a
    // nearly degenerate set can).
    if (count(candidate_errors) < count(errors)) break;
    h = candidate;
    errors = candidate_errors;
  }
  h /= h(2, 2) != 0 ? h(2, 2) : 1.0;
  r.homography_b_from_a = h;

  double sum_sq = 0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < errors.size(); ++i) {
    if (errors[i] > options.ransac_threshold_px) continue;
    r.points_a.emplace_back(m.a[i].x, m.a[i].y);
    r.points_b.emplace_back(m.b[i].x, m.b[i].y);
    sum_sq += errors[i] * errors[i];
    mean += r.points_a.back();
  }
  r.inliers = static_cast<int>(r.points_a.size());
  r.inlier_ratio = static_cast<double>(r.inliers) / r.matches;
  if (r.inliers > 0) {
    r.rms_px = std::sqrt(sum_sq / r.inliers);
    mean /= r.inliers;
    double var = 0;
    for (const auto& p : r.points_a) var += (p - mean).squaredNorm();
    r.inlier_spread = std::sqrt(var / r.inliers) / std::hypot(static_cast<double>(width), height);
  }
  const std::string implausible = CheckPlausibility(r, width, height, options);

  if (r.inliers < options.min_inliers) {
    return reject(RegistrationStatus::kTooFewInliers,
                  fmt::format("too few inliers ({} < {}, of {} matches)", r.inliers,
                              options.min_inliers, r.matches));
  }
  if (r.inlier_ratio < options.min_inlier_ratio) {
    return reject(RegistrationStatus::kLowInlierRatio,
                  fmt::format("inlier ratio {:.2f} < {} ({} of {} matches)", r.inlier_ratio,
                              options.min_inlier_ratio, r.inliers, r.matches));
  }
  if (r.rms_px > options.max_rms_px) {
    return reject(RegistrationStatus::kHighResidual,
                  fmt::format("inlier RMS {:.2f} px > {} px", r.rms_px, options.max_rms_px));
  }
  if (r.inlier_spread < options.min_inlier_spread) {
    return reject(RegistrationStatus::kClusteredInliers,
                  fmt::format("inliers clustered (spread {:.3f} of the diagonal < {})",
                              r.inlier_spread, options.min_inlier_spread));
  }
  if (!implausible.empty()) return reject(RegistrationStatus::kImplausibleHomography, implausible);
  r.status = RegistrationStatus::kAccepted;
  r.reason.clear();
  return r;
}

// Matches each keypoint of a among the keypoints of b within `radius` of where the prediction
// maps it (L2 on SIFT descriptors, Hamming on ORB's; the ratio test among those candidates),
// each b point used once.
Matches MatchGuided(const KeypointSet& a, const KeypointSet& b, const Eigen::Matrix3d& predicted,
                    int width_b, int height_b, double radius, double ratio) {
  Matches out;
  if (a.descriptors.rows < 2 || b.descriptors.rows < 2 ||
      a.descriptors.type() != b.descriptors.type()) {
    return out;
  }
  const bool binary = a.descriptors.type() == CV_8U;
  assert(binary || a.descriptors.type() == CV_32F);
  const std::vector<std::uint64_t> words_a =
      binary ? PackBinary(a.descriptors) : std::vector<std::uint64_t>();
  const std::vector<std::uint64_t> words_b =
      binary ? PackBinary(b.descriptors) : std::vector<std::uint64_t>();
  // SIFT's distances are squared (the ratio test squared with them), ORB's plain.
  const auto distance = [&](std::size_t i, int j) -> double {
    if (binary) {
      return registration_internal::HammingDistance(
          words_a.data() + 4 * i, words_b.data() + 4 * static_cast<std::size_t>(j));
    }
    return cv::norm(a.descriptors.row(static_cast<int>(i)), b.descriptors.row(j), cv::NORM_L2SQR);
  };
  const double ratio_of_distances = binary ? ratio : ratio * ratio;
  // b's points in grid cells of the search radius: a query looks at its 3x3 neighbourhood.
  const int cols = std::max(1, static_cast<int>(std::ceil(width_b / radius)));
  const int rows = std::max(1, static_cast<int>(std::ceil(height_b / radius)));
  std::vector<std::vector<int>> cells(static_cast<std::size_t>(cols * rows));
  for (std::size_t j = 0; j < b.points.size(); ++j) {
    const int cx = std::clamp(static_cast<int>(b.points[j].x / radius), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(b.points[j].y / radius), 0, rows - 1);
    cells[static_cast<std::size_t>(cy * cols + cx)].push_back(static_cast<int>(j));
  }
  const double r2 = radius * radius;
  std::vector<int> best_for_b(b.points.size(), -1);
  std::vector<double> best_distance(b.points.size(), std::numeric_limits<double>::infinity());
  std::vector<double> quality_of_a(a.points.size(), 1.0);
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const Eigen::Vector2d q =
        ApplyHomography(predicted, Eigen::Vector2d(a.points[i].x, a.points[i].y));
    if (!(q.x() >= 0 && q.x() < width_b && q.y() >= 0 && q.y() < height_b)) continue;
    const int cx = static_cast<int>(q.x() / radius);
    const int cy = static_cast<int>(q.y() / radius);
    double d1 = std::numeric_limits<double>::infinity();
    double d2 = d1;
    int best = -1;
    for (int y = std::max(0, cy - 1); y <= std::min(rows - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(cols - 1, cx + 1); ++x) {
        for (int j : cells[static_cast<std::size_t>(y * cols + x)]) {
          const cv::Point2f& p = b.points[static_cast<std::size_t>(j)];
          if ((p.x - q.x()) * (p.x - q.x()) + (p.y - q.y()) * (p.y - q.y()) > r2) continue;
          const double d = distance(i, j);
          if (d < d2) {
            if (d < d1) {
              d2 = d1;
              d1 = d;
              best = j;
            } else {
              d2 = d;
            }
          }
        }
      }
    }
    if (best < 0 || !std::isfinite(d2) || !(d1 < ratio_of_distances * d2)) continue;
    const auto jb = static_cast<std::size_t>(best);
    if (d1 < best_distance[jb]) {
      best_distance[jb] = d1;
      best_for_b[jb] = static_cast<int>(i);
      quality_of_a[i] = d2 > 0 ? (binary ? d1 / d2 : std::sqrt(d1 / d2)) : 0.0;
    }
  }
  for (std::size_t j = 0; j < best_for_b.size(); ++j) {
    if (best_for_b[j] < 0) continue;
    const auto i = static_cast<std::size_t>(best_for_b[j]);
    out.a.push_back(a.points[i]);
    out.b.push_back(b.points[j]);
    out.quality.push_back(quality_of_a[i]);
  }
  return out;
}

// The largest distance, over a 7x7 grid of a's pixels that the prediction maps into b, between
// where the fit and the prediction put them; infinity when the prediction maps none into b.
double DepartureFromPrediction(const Eigen::Matrix3d& fit, const Eigen::Matrix3d& predicted,
                               int width_a, int height_a, int width_b, int height_b) {
  double worst = 0;
  int samples = 0;
  for (int gy = 0; gy <= 6; ++gy) {
    for (int gx = 0; gx <= 6; ++gx) {
      const Eigen::Vector2d p(gx * (width_a - 1) / 6.0, gy * (height_a - 1) / 6.0);
      const Eigen::Vector3d qp = predicted * p.homogeneous();
      if (!(qp.z() > 0)) continue;
      const Eigen::Vector2d q = qp.hnormalized();
      if (!(q.x() >= 0 && q.x() < width_b && q.y() >= 0 && q.y() < height_b)) continue;
      const Eigen::Vector3d hp = fit * p.homogeneous();
      const double e =
          hp.z() > 0 ? (hp.hnormalized() - q).norm() : std::numeric_limits<double>::infinity();
      worst = std::max(worst, e);
      ++samples;
    }
  }
  return samples == 0 ? std::numeric_limits<double>::infinity() : worst;
}

// One guided attempt with one tier (its keypoints extracted on first need where the frames still
// can) and the gate of `gate`; the fit must stay within the search radius of the prediction over
// the predicted overlap, not only at its inliers (which the search window put there).
Registration GuidedWith(FrameKeypoints::Impl& fa, FrameKeypoints::Impl& fb, KeypointTier tier,
                        const Eigen::Matrix3d& predicted_b_from_a,
                        const RegistrationOptions& gate) {
  Registration r;
  r.guided = true;
  r.method_used = MethodOf(tier);
  r.tier_used = tier;
  auto& sa = fa.sets[static_cast<int>(tier)];
  auto& sb = fb.sets[static_cast<int>(tier)];
  if ((!sa.extracted && fa.shrunk.empty()) || (!sb.extracted && fb.shrunk.empty())) {
    r.status = RegistrationStatus::kTooFewKeypoints;
    r.reason = fmt::format("guided {}: the keypoints are not available on both frames",
                           KeypointTierName(tier));
    return r;
  }
  Extract(fa, tier, gate);
  Extract(fb, tier, gate);
  if (!MayNeedShrunk(fa, gate)) fa.shrunk.release();
  if (!MayNeedShrunk(fb, gate)) fb.shrunk.release();
  const Matches m = Bucket(MatchGuided(sa, sb, predicted_b_from_a, fb.width, fb.height,
                                       gate.guided_radius_px, gate.guided_ratio_test),
                           fa.width, fa.height, gate.bucket_grid, gate.max_matches_per_bucket);
  r = FitAndGate(m, tier, fa.width, fa.height, gate);
  r.guided = true;
  if (!r.accepted()) {
    r.reason = "guided " + r.reason;
    return r;
  }
  const double worst = DepartureFromPrediction(r.homography_b_from_a, predicted_b_from_a, fa.width,
                                               fa.height, fb.width, fb.height);
  if (worst > gate.guided_radius_px) {
    r.status = RegistrationStatus::kImplausibleHomography;
    r.reason = fmt::format(
        "guided {}: the fit departs from the prediction by {:.0f} px over the overlap (> {} px)",
        KeypointTierName(tier), worst, gate.guided_radius_px);
  }
  return r;
}

// The method's tiers in order until one registers the pair: `try_tier` registers with one tier,
// or gives nullopt when that tier is not available on both frames (skipped, not counted as
// tried). The result names every tier tried and, when none registered, every reason.
template <typename TryTier>
Registration FirstAcceptedTier(const RegistrationOptions& options, TryTier&& try_tier) {
  Registration result;
  std::string reasons;
  std::vector<KeypointTier> tried;
  for (KeypointTier tier : KindsOf(options.method, options.coarse_sift_scale,
                                   options.fine_sift_fallback, options.coarse_sift_attempt)) {
    std::optional<Registration> attempt = try_tier(tier);
    if (!attempt) continue;
    result = std::move(*attempt);
    tried.push_back(tier);
    result.tiers_tried = tried;
    if (result.accepted()) return result;
    reasons += (reasons.empty() ? "" : "; ") + result.reason;
  }
  if (reasons.empty()) {
    result.status = RegistrationStatus::kTooFewKeypoints;
    reasons = fmt::format("no keypoint kind of method {} is available on both frames",
                          KeypointMethodName(options.method));
  }
  result.reason = reasons;
  return result;
}

}  // namespace

Registration RegisterFramesGuided(const FrameKeypoints& a, const FrameKeypoints& b,
                                  const Eigen::Matrix3d& predicted_b_from_a,
                                  const RegistrationOptions& options) {
  assert(options.Validate());
  RegistrationOptions gate = options;
  gate.min_inliers = options.guided_min_inliers;
  gate.min_inlier_ratio = options.guided_min_inlier_ratio;
  Registration r = GuidedWith(RegistrationAccess::Of(a), RegistrationAccess::Of(b),
                              KeypointTier::kSift, predicted_b_from_a, gate);
  r.tiers_tried = {KeypointTier::kSift};
  return r;
}

Registration RegisterFramesAround(const FrameKeypoints& a, const FrameKeypoints& b,
                                  const Eigen::Matrix3d& predicted_b_from_a,
                                  const RegistrationOptions& options) {
  assert(options.Validate());
  FrameKeypoints::Impl& fa = RegistrationAccess::Of(a);
  FrameKeypoints::Impl& fb = RegistrationAccess::Of(b);
  return FirstAcceptedTier(options, [&](KeypointTier tier) -> std::optional<Registration> {
    return GuidedWith(fa, fb, tier, predicted_b_from_a, options);
  });
}

Registration RegisterFrames(const FrameKeypoints& a, const FrameKeypoints& b,
                            const RegistrationOptions& options) {
  assert(options.Validate());
  FrameKeypoints::Impl& fa = RegistrationAccess::Of(a);
  FrameKeypoints::Impl& fb = RegistrationAccess::Of(b);
  return FirstAcceptedTier(options, [&](KeypointTier kind) -> std::optional<Registration> {
    auto& sa = fa.sets[static_cast<int>(kind)];
    auto& sb = fb.sets[static_cast<int>(kind)];
    // A frame whose shrunk copy was released can no longer grow a new kind: it was made with a
    // method that did not need it, so this pair is registered with what both frames have.
    if ((!sa.extracted && fa.shrunk.empty()) || (!sb.extracted && fb.shrunk.empty())) {
      return std::nullopt;
    }
    if (!sa.extracted && !sb.extracted && &fa != &fb && cv::getNumThreads() > 1) {
      // Both frames need this kind (the first pair of a faint stretch): extracted side by side,
      // which fills the second core where SIFT's own parallel parts leave it idle. A plain
      // thread, not OpenCV's pool, whose workers would spin on the core another thread (the
      // mosaic's) is using.
      std::thread first([&] { Extract(fa, kind, options); });
      Extract(fb, kind, options);
      first.join();
    } else {
      Extract(fa, kind, options);
      Extract(fb, kind, options);
    }
    if (!MayNeedShrunk(fa, options)) fa.shrunk.release();
    if (!MayNeedShrunk(fb, options)) fb.shrunk.release();
    return RegisterWith(sa, sb, kind, fa.width, fa.height, options);
  });
}

Result<Registration> RegisterImages(const Image& a, const Image& b,
                                    const RegistrationOptions& options) {
  auto ka = ExtractKeypoints(a, options, "first image");
  if (!ka) return tl::unexpected(ka.error());
  auto kb = ExtractKeypoints(b, options, "second image");
  if (!kb) return tl::unexpected(kb.error());
  return RegisterFrames(*ka, *kb, options);
}

}  // namespace aeroasis
