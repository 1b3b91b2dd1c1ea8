#pragma once
// A data product: one thing the aerobot may send to the ground -- a science image, a thumbnail or
// reduced-quality version of one, a summary of what analysis found, a mosaic tile, a terrain
// model. Analysis decides what it is worth (value); the store keeps it; the downlink queue sends
// the most valuable first.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "aeroasis/core/clock.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

enum class ProductKind {
  kImage,         // a full-quality science image
  kReducedImage,  // the same image at reduced resolution or quality
  kThumbnail,     // a small preview of an image
  kSummary,       // counts, areas and locations of matched units (text/JSON)
  kMosaic,        // a georeferenced mosaic or tile of one
  kTerrain,       // a terrain model (point cloud, elevation grid)
  kTelemetry,     // engineering data: trajectory, events
  kSondeProfile,  // a dropped sonde's descent: the atmosphere below the aerobot, its landing site
};
// Stable lower-case names ("image", "reduced_image", "thumbnail", "summary", "mosaic",
// "terrain", "telemetry", "sonde_profile"), used in the store, manifests and reports.
const char* ProductKindName(ProductKind kind);
// The inverse of ProductKindName; the error names `source` and lists the valid names.
Result<ProductKind> ParseProductKind(std::string_view name, const std::string& source);

struct DataProduct {
  std::string id;  // unique within a store
  ProductKind kind = ProductKind::kImage;
  std::uint64_t bytes = 0;  // payload size
  // Science value, >= 0: what sending it is worth (analysis sets it; re-prioritization changes
  // it). The downlink queue sends higher values first, and among equal values the oldest first.
  double value = 0;
  MissionTime created_s = 0;         // mission time it was made
  std::optional<GeoPoint> location;  // where on the ground it shows, when known
  // Where it came from, for a person reading a manifest: camera and frame, the signature that
  // matched, the product it summarises.
  std::string provenance;
};

}  // namespace aeroasis
