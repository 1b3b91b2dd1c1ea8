#include "aeroasis/analysis/prioritization.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "aeroasis/core/json_text.hpp"
#include "surface_chord.hpp"

namespace aeroasis {

const ParameterTable<PrioritizationOptions>& PrioritizationOptions::Parameters() {
  static const ParameterTable<PrioritizationOptions> table({
      {"novelty_weight", &PrioritizationOptions::novelty_weight, ParameterRange::Closed(0, 1), "",
       "v = (1 - w) * best_score * science_value + w * novelty"},
      {"redundancy_factor", &PrioritizationOptions::redundancy_factor,
       ParameterRange::OpenClosed(0, 1), "",
       "value multiplier per queued image of the same signature nearby; 1 disables the discount"},
      {"redundancy_radius_m", &PrioritizationOptions::redundancy_radius_m,
       ParameterRange::Closed(0, 1e8), "m", "\"the same place\" for the redundancy discount"},
      {"min_match_score", &PrioritizationOptions::min_match_score, ParameterRange::Closed(0, 1), "",
       "a match counts for redundancy and summaries from this score"},
      {"thumbnail_max_side_px", &PrioritizationOptions::thumbnail_max_side_px,
       ParameterRange::Closed(8, 4096), "px", "longer side of a thumbnail product"},
      {"reduced_max_side_px", &PrioritizationOptions::reduced_max_side_px,
       ParameterRange::Closed(16, 16384), "px", "longer side of a reduced-image product"},
  });
  return table;
}

Status PrioritizationOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

Image Downscale(const Image& image, int max_side_px) {
  const int side = std::max(image.width, image.height);
  if (side <= max_side_px || image.empty()) return image;
  const int f = (side + max_side_px - 1) / max_side_px;
  Image out;
  out.width = std::max(1, image.width / f);
  out.height = std::max(1, image.height / f);
  out.channels = image.channels;
  const int ch = out.channels;
  const std::size_t out_row = static_cast<std::size_t>(out.width) * ch;
  out.pixels.resize(out_row * out.height);
  // Each output row sums its f x f blocks a source row at a time.
  std::vector<int> sums(out_row);
  for (int y = 0; y < out.height; ++y) {
    std::fill(sums.begin(), sums.end(), 0);
    for (int dy = 0; dy < f; ++dy) {
      const std::uint8_t* in =
          &image.pixels[static_cast<std::size_t>(y * f + dy) * image.width * ch];
      for (int x = 0; x < out.width; ++x) {
        int* sum = &sums[static_cast<std::size_t>(x) * ch];
        const std::uint8_t* block = in + static_cast<std::size_t>(x) * f * ch;
        for (int dx = 0; dx < f; ++dx) {
          for (int c = 0; c < ch; ++c) sum[c] += block[dx * ch + c];
        }
      }
    }
    std::uint8_t* o = &out.pixels[static_cast<std::size_t>(y) * out_row];
    for (std::size_t i = 0; i < out_row; ++i) {
      o[i] = static_cast<std::uint8_t>((sums[i] + f * f / 2) / (f * f));
    }
  }
  return out;
}

Prioritizer::Prioritizer(const SignatureSet& signatures, const Ellipsoid& body,
                         const PrioritizationOptions& options)
    : signatures_(signatures), body_(body), options_(options) {}

bool Prioritizer::Counts(const ImageAnalysis& a) const {
  return !a.bad_data && a.best_science >= 0 && a.best_science_score >= options_.min_match_score;
}

int Prioritizer::RedundantCount(const ImageAnalysis& analysis,
                                const std::optional<GeoPoint>& location) const {
  if (!Counts(analysis)) return 0;
  int n = 0;
  const Eigen::Vector3d on_surface =
      location ? SurfacePointCartesianM(*location, body_) : Eigen::Vector3d::Zero();
  for (const auto& [id, q] : queued_) {
    if (q.signature != analysis.best_science) continue;
    // The chord settles most far-apart pairs without the geodesic solver.
    if (location && q.location &&
        (SurfaceDistanceCertainlyExceeds(on_surface, SurfacePointCartesianM(*q.location, body_),
                                         options_.redundancy_radius_m) ||
         SurfaceDistanceM(*location, *q.location, body_) > options_.redundancy_radius_m)) {
      continue;
    }
    ++n;
  }
  return n;
}

double Prioritizer::ScienceValue(const ImageAnalysis& analysis,
                                 const std::optional<GeoPoint>& location) const {
  if (analysis.bad_data) return 0.0;
  double match_value = 0.0;
  if (analysis.best_science >= 0) {
    for (std::size_t i = 0; i < signatures_.signatures.size(); ++i) {
      const Signature& s = signatures_.signatures[i];
      if (s.artefact) continue;
      match_value = std::max(match_value, analysis.matches.scores[i] * s.science_value);
    }
  }
  const double w = options_.novelty_weight;
  const double v = (1.0 - w) * match_value + w * analysis.novelty;
  const int redundant = RedundantCount(analysis, location);
  return std::clamp(v * std::pow(options_.redundancy_factor, redundant), 0.0, 1.0);
}

std::vector<PlannedProduct> Prioritizer::Queue(const ImageRecord& record,
                                               const ImageAnalysis& analysis, const Image* image) {
  const double v = ScienceValue(analysis, record.location);
  std::string provenance = record.provenance;
  if (analysis.bad_data) {
    provenance += (provenance.empty() ? "" : "; ") + std::string("bad data ") +
                  (analysis.quality.bad ? analysis.quality.Describe() : "artefact signature");
  } else if (analysis.best_science >= 0) {
    provenance +=
        fmt::format("{}signature {} {:.2f}, novelty {:.2f}", provenance.empty() ? "" : "; ",
                    signatures_.signatures[static_cast<std::size_t>(analysis.best_science)].name,
                    analysis.best_science_score, analysis.novelty);
  }
  std::vector<PlannedProduct> out;
  PlannedProduct full;
  full.product = DataProduct{record.id,        ProductKind::kImage, record.bytes, v,
                             record.created_s, record.location,     provenance};
  out.push_back(std::move(full));
  if (!analysis.bad_data) {
    const double pixels = std::max(1.0, double(record.width_px) * double(record.height_px));
    auto add = [&](ProductKind kind, const char* suffix, int max_side, double base) {
      PlannedProduct p;
      const int side = std::max(record.width_px, record.height_px);
      const double f = side > max_side ? std::ceil(double(side) / max_side) : 1.0;
      const auto bytes = static_cast<std::uint64_t>(
          std::max(256.0, double(record.bytes) * (pixels / (f * f)) / pixels));
      p.product = DataProduct{record.id + suffix, kind,      bytes, base + v, record.created_s,
                              record.location,    provenance};
      if (image != nullptr) p.image = Downscale(*image, max_side);
      out.push_back(std::move(p));
    };
    add(ProductKind::kReducedImage, ".reduced", options_.reduced_max_side_px, kReducedValueBase);
    add(ProductKind::kThumbnail, ".thumb", options_.thumbnail_max_side_px, kThumbnailValueBase);
  }
  if (Counts(analysis)) queued_[record.id] = Queued{analysis.best_science, record.location};
  return out;
}

void Prioritizer::Forget(const std::string& id) { queued_.erase(id); }

// ---- Summaries -------------------------------------------------------------------------------

SummaryBuilder::SummaryBuilder(const SignatureSet& signatures, double min_match_score)
    : signatures_(signatures), min_match_score_(min_match_score) {
  for (const Signature& s : signatures_.signatures) units_.push_back(Unit{s.name});
}

void SummaryBuilder::AddImage(const std::string& /*image_id*/, const ImageAnalysis& analysis,
                              const std::optional<GeoPoint>& location) {
  ++images_;
  if (analysis.bad_data) {
    ++bad_images_;
    return;
  }
  if (analysis.best_science < 0 || analysis.best_science_score < min_match_score_) return;
  Unit& u = units_[static_cast<std::size_t>(analysis.best_science)];
  ++u.images;
  const Signature& s = signatures_.signatures[static_cast<std::size_t>(analysis.best_science)];
  best_value_ = std::max(best_value_, analysis.best_science_score * s.science_value);
  if (location && u.locations.size() < kMaxLocations) u.locations.push_back(*location);
}

void SummaryBuilder::AddScene(const std::string& image_id, const SceneAnalysis& scene) {
  const bool had_regions = !scene.regions.empty();
  std::optional<GeoPoint> image_location;
  if (scene.image_ground && scene.image_ground->centroid_geo) {
    image_location = scene.image_ground->centroid_geo;
  }
  // Region centroids carry the locations when there are regions; the image adds its count.
  AddImage(image_id, scene.image, had_regions ? std::nullopt : image_location);
  if (scene.image.bad_data) return;
  for (const RegionAnalysis& r : scene.regions) {
    if (r.bad_data || r.matches.best < 0 || r.matches.best_score < min_match_score_) continue;
    const Signature& s = signatures_.signatures[static_cast<std::size_t>(r.matches.best)];
    if (s.artefact) continue;
    Unit& u = units_[static_cast<std::size_t>(r.matches.best)];
    ++u.regions;
    u.area_px += r.area_px;
    if (r.ground) {
      u.area_m2 += r.ground->area_m2;
      if (r.ground->centroid_geo && u.locations.size() < kMaxLocations) {
        u.locations.push_back(*r.ground->centroid_geo);
      }
    }
  }
}

std::string SummaryBuilder::Json() const {
  nlohmann::json units = nlohmann::json::array();
  for (const Unit& u : units_) {
    if (u.images == 0 && u.regions == 0) continue;
    nlohmann::json locations = nlohmann::json::array();
    for (const GeoPoint& p : u.locations) {
      locations.push_back({std::round(p.lat_deg * 1e7) / 1e7, std::round(p.lon_deg * 1e7) / 1e7});
    }
    units.push_back({{"signature", u.signature},
                     {"images", u.images},
                     {"regions", u.regions},
                     {"area_px", u.area_px},
                     {"area_m2", std::round(u.area_m2 * 10) / 10},
                     {"locations", locations}});
  }
  const nlohmann::json j = {
      {"images", images_}, {"bad_data_images", bad_images_}, {"units", units}};
  return JsonText(j);
}

PlannedProduct SummaryBuilder::Product(const std::string& id, MissionTime created_s) const {
  PlannedProduct p;
  p.text = Json();
  p.product = DataProduct{id,
                          ProductKind::kSummary,
                          p.text.size(),
                          kSummaryValueBase + std::clamp(best_value_, 0.0, 1.0),
                          created_s,
                          std::nullopt,
                          fmt::format("summary of {} images", images_)};
  return p;
}

}  // namespace aeroasis
