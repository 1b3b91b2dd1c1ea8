#pragma once
// Prioritization and summarization: what each data product is worth to the ground.
//
// An image's science value blends its best signature match (times that signature's
// science_value) with its novelty, and is discounted for redundancy with what is already queued:
// every queued image that matched the same signature within redundancy_radius_m (or anywhere, when
// locations are unknown) multiplies the value by redundancy_factor, so the tenth image of one
// dune field is worth redundancy_factor^9 of the first. Bad data is worth 0.
//
// Products of one image, and the summaries, fall in value bands so the ground sees everything in
// outline before anything in full (the downlink queue sends higher values first):
//   summary        kSummaryValueBase   + v   (counts, areas and locations of the matched units)
//   thumbnail      kThumbnailValueBase + v
//   reduced image  kReducedValueBase   + v
//   full image                           v   with v in [0, 1] the image's science value.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/data/data_product.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

inline constexpr double kReducedValueBase = 1.0;
inline constexpr double kThumbnailValueBase = 2.0;
inline constexpr double kSummaryValueBase = 3.0;

struct PrioritizationOptions {
  // v = (1 - novelty_weight) * best_score * science_value + novelty_weight * novelty.
  double novelty_weight = 0.3;
  double redundancy_factor = 0.75;    // (0, 1]: 1 disables the discount
  double redundancy_radius_m = 1000;  // "the same place"
  // A match counts (for redundancy and summaries) when its score is at least this.
  double min_match_score = 0.5;
  int thumbnail_max_side_px = 64;
  int reduced_max_side_px = 256;
  static const ParameterTable<PrioritizationOptions>& Parameters();
  Status Validate(std::string_view source = "prioritization") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// What is known about an image besides its analysis.
struct ImageRecord {
  std::string id;  // product id of the full image; the others append ".reduced", ".thumb"
  MissionTime created_s = 0;
  std::uint64_t bytes = 0;  // the full image's payload size
  int width_px = 0, height_px = 0;
  std::optional<GeoPoint> location;
  std::string provenance;  // camera, frame name
};

// A product and its payload (an image to encode, or JSON text).
struct PlannedProduct {
  DataProduct product;
  std::optional<Image> image;
  std::string text;
};

class Prioritizer {
 public:
  // `body`: the surface that the products' locations are on (distances in metres differ per body).
  Prioritizer(const SignatureSet& signatures, const Ellipsoid& body,
              const PrioritizationOptions& options = {});

  // The image's value now, given what is queued (does not queue it).
  double ScienceValue(const ImageAnalysis& analysis, const std::optional<GeoPoint>& location) const;
  // How many queued images are redundant with this one (same best signature, nearby).
  int RedundantCount(const ImageAnalysis& analysis, const std::optional<GeoPoint>& location) const;

  // Values the image and records it as queued; returns its full, reduced and thumbnail products
  // (bad data: only the full image, at value 0). `image` supplies the pixels for the reduced and
  // thumbnail payloads; without it they are planned with estimated sizes and no payload.
  std::vector<PlannedProduct> Queue(const ImageRecord& record, const ImageAnalysis& analysis,
                                    const Image* image);
  // Forgets a queued image (sent and acknowledged, or deleted), so it no longer discounts others.
  void Forget(const std::string& id);
  std::size_t queued_count() const { return queued_.size(); }

 private:
  struct Queued {
    int signature = -1;
    std::optional<GeoPoint> location;
  };
  bool Counts(const ImageAnalysis& a) const;
  const SignatureSet& signatures_;
  Ellipsoid body_;
  PrioritizationOptions options_;
  std::map<std::string, Queued> queued_;
};

// Counts, areas and locations of each matched unit over a set of analysed scenes (and images):
// the first thing to send, so the ground sees everything in outline.
class SummaryBuilder {
 public:
  explicit SummaryBuilder(const SignatureSet& signatures, double min_match_score = 0.5);
  // Adds the regions of a scene (area and location when located) and the image itself.
  void AddScene(const std::string& image_id, const SceneAnalysis& scene);
  // Adds a whole image without regions (tiles).
  void AddImage(const std::string& image_id, const ImageAnalysis& analysis,
                const std::optional<GeoPoint>& location);

  struct Unit {
    std::string signature;
    int images = 0;   // images whose best match it is
    int regions = 0;  // regions whose best match it is
    double area_px = 0;
    double area_m2 = 0;               // over the located regions
    std::vector<GeoPoint> locations;  // region (or image) centroids, at most kMaxLocations
  };
  static constexpr std::size_t kMaxLocations = 50;
  const std::vector<Unit>& units() const { return units_; }
  int images() const { return images_; }
  int bad_images() const { return bad_images_; }

  // {"images": N, "bad_data_images": M, "units": [{"signature", "images", "regions", "area_px",
  //  "area_m2", "locations": [[lat, lon], ...]}]}
  std::string Json() const;
  // The summary as a product (value kSummaryValueBase + the best science value summarised).
  PlannedProduct Product(const std::string& id, MissionTime created_s) const;

 private:
  const SignatureSet& signatures_;
  double min_match_score_;
  std::vector<Unit> units_;
  int images_ = 0;
  int bad_images_ = 0;
  double best_value_ = 0;
};

// A smaller copy (area averaging) whose longer side is at most max_side_px (unchanged if already).
Image Downscale(const Image& image, int max_side_px);

}  // namespace aeroasis
