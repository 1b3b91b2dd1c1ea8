#include "aeroasis/data/data_product.hpp"

#include <array>
#include <string>
#include <utility>

namespace aeroasis {
namespace {

constexpr std::array<std::pair<ProductKind, const char*>, 8> kKindNames = {{
    {ProductKind::kImage, "image"},
    {ProductKind::kReducedImage, "reduced_image"},
    {ProductKind::kThumbnail, "thumbnail"},
    {ProductKind::kSummary, "summary"},
    {ProductKind::kMosaic, "mosaic"},
    {ProductKind::kTerrain, "terrain"},
    {ProductKind::kTelemetry, "telemetry"},
    {ProductKind::kSondeProfile, "sonde_profile"},
}};

}  // namespace

const char* ProductKindName(ProductKind kind) {
  for (const auto& [k, name] : kKindNames) {
    if (k == kind) return name;
  }
  return "unknown";
}

Result<ProductKind> ParseProductKind(std::string_view name, const std::string& source) {
  std::string valid;
  for (const auto& [k, kind_name] : kKindNames) {
    if (name == kind_name) return k;
    valid += valid.empty() ? "" : ", ";
    valid += kind_name;
  }
  return Fail(source + ": expected a product kind (" + valid + "), got \"" + std::string(name) +
              "\"");
}

}  // namespace aeroasis
