#include "aeroasis/mission/onboard_science.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "aeroasis/analysis/signature_library.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/vehicle/image_io.hpp"

namespace aeroasis {
const ParameterTable<OnboardScienceOptions>& OnboardScienceOptions::Parameters() {
  static const ParameterTable<OnboardScienceOptions> table({
      {"same_site_m", &OnboardScienceOptions::same_site_m, ParameterRange::AtLeast(0), "m",
       "two requests for one signature closer than this are one site"},
      // The plan's time goes to kinds of ground not yet visited (the third crater teaches less
      // than the first lake).
      {"repeated_unit_factor", &OnboardScienceOptions::repeated_unit_factor,
       ParameterRange::Closed(0, 1), "",
       "a site of a unit already requested is worth this much per earlier request"},
      {"jpeg_quality", &OnboardScienceOptions::jpeg_quality, ParameterRange::Closed(1, 100), "",
       "of the stored full, reduced and thumbnail images"},
  });
  return table;
}

Status OnboardScienceOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (Status s = analysis.Validate(fmt::format("{}.analysis", source)); !s) return s;
  if (Status s = prioritization.Validate(fmt::format("{}.prioritization", source)); !s) return s;
  return site_selection.Validate(fmt::format("{}.site_selection", source));
}

std::string OnboardScienceOptions::Describe() const {
  return fmt::format("{}\n  analysis: {}\n  prioritization: {}\n  site_selection: {}",
                     Parameters().Describe(*this), analysis.Describe(), prioritization.Describe(),
                     site_selection.Describe());
}

Result<std::unique_ptr<OnboardScience>> OnboardScience::Create(
    const std::string& signatures, const LocalFrame& frame, const std::string& store_dir,
    std::optional<std::uint64_t> store_capacity_bytes, const OnboardScienceOptions& options) {
  if (Status valid = options.Validate(); !valid) return tl::unexpected(valid.error());
  auto set = LoadSignatureSet(signatures);
  if (!set) return tl::unexpected(set.error());
  std::unique_ptr<OnboardScience> s(new OnboardScience());
  s->options_ = options;
  s->signatures_ = std::make_unique<SignatureSet>(std::move(*set));
  auto analyzer = ImageAnalyzer::Create(*s->signatures_, options.analysis);
  if (!analyzer) return tl::unexpected(analyzer.error());
  s->analyzer_.emplace(std::move(*analyzer));
  s->prioritizer_.emplace(*s->signatures_, frame.body(), options.prioritization);
  s->summary_.emplace(*s->signatures_, options.prioritization.min_match_score);
  s->sites_.emplace(*s->signatures_, frame.body(), options.site_selection);
  s->frame_ = frame;
  if (!store_dir.empty()) {
    ProductStoreOptions store_options;
    store_options.capacity_bytes = store_capacity_bytes;
    auto store = ProductStore::Open(store_dir, store_options);
    if (!store) return tl::unexpected(store.error());
    for (const QuarantinedFile& file : store->quarantined()) {
      spdlog::warn("{}: not in the catalog; moved to {}", file.from, file.to);
    }
    s->store_.emplace(std::move(*store));
  }
  return s;
}

bool OnboardScience::AlreadyRequested(const ObservationRequest& request) const {
  for (const ObservationRequest& r : requested_) {
    if (r.signature == request.signature &&
        SurfaceDistanceM(r.location, request.location, frame_.body()) < options_.same_site_m) {
      return true;
    }
  }
  return false;
}

Result<ScienceFrameResult> OnboardScience::ProcessFrame(const CapturedImage& image, MissionTime t) {
  ScienceFrameResult out;
  out.product_id = fmt::format("sci-{:05d}", frames_++);
  auto scene = analyzer_->AnalyzeScene(image.image, &image.metadata, &frame_);
  if (!scene) {
    return Fail(fmt::format("science frame {} at t={:.1f} s: {}", out.product_id, t,
                            scene.error().message));
  }
  const ImageAnalysis& a = scene->image;
  out.bad_data = a.bad_data;
  out.novelty = a.novelty;
  if (a.best_science >= 0) {
    out.best_signature = signatures_->signatures[static_cast<std::size_t>(a.best_science)].name;
    out.match_score = a.best_science_score;
  }
  summary_->AddScene(out.product_id, *scene);

  // Site selection over everything located so far: a unit seen in several frames is one site,
  // and its evidence grows with each view.
  for (const GroundMatch& m : GroundMatches(*scene)) {
    ++out.located_regions[signatures_->signatures[static_cast<std::size_t>(m.signature)].name];
    sites_->Add(m);
  }
  for (ObservationRequest& r : sites_->Select()) {
    if (AlreadyRequested(r)) continue;
    const auto earlier = std::count_if(requested_.begin(), requested_.end(),
                                       [&](const auto& q) { return q.signature == r.signature; });
    r.value *= std::pow(options_.repeated_unit_factor, static_cast<double>(earlier));
    if (r.value < options_.site_selection.min_value) continue;
    requested_.push_back(r);
    out.new_requests.push_back(std::move(r));
  }

  ImageRecord record;
  record.id = out.product_id;
  record.created_s = t;
  record.width_px = image.image.width;
  record.height_px = image.image.height;
  if (scene->image_ground && scene->image_ground->centroid_geo) {
    record.location = scene->image_ground->centroid_geo;
  }
  record.provenance = fmt::format("science camera t={:.1f} s", t);
  auto full = EncodeImage(image.image, ".jpg", out.product_id, options_.jpeg_quality);
  if (!full) return tl::unexpected(full.error());
  record.bytes = full->size();
  std::vector<PlannedProduct> products = prioritizer_->Queue(record, a, &image.image);
  out.value = products.front().product.value;
  if (!store_) return out;
  // One frame's products go in one catalog transaction: a frame is stored whole or not at all.
  std::vector<std::vector<std::uint8_t>> payloads;
  payloads.reserve(products.size());
  for (PlannedProduct& p : products) {
    std::vector<std::uint8_t> payload;
    if (p.product.kind == ProductKind::kImage) {
      payload = *full;
    } else if (p.image) {
      auto encoded = EncodeImage(*p.image, ".jpg", p.product.id, options_.jpeg_quality);
      if (!encoded) return tl::unexpected(encoded.error());
      payload = std::move(*encoded);
    } else {
      payload.assign(p.text.begin(), p.text.end());
    }
    p.product.bytes = payload.size();
    payloads.push_back(std::move(payload));
  }
  std::vector<ProductToPut> batch;
  for (std::size_t i = 0; i < products.size(); ++i) {
    batch.push_back({products[i].product, payloads[i]});
  }
  if (auto s = store_->PutBatch(batch); !s) {
    std::uint64_t bytes = 0;
    for (const ProductToPut& p : batch) bytes += p.payload.size();
    if (!Refused(bytes)) return tl::unexpected(s.error());
    out.store_refused = s.error().message;
    return out;
  }
  out.products_stored = static_cast<int>(batch.size());
  return out;
}

Result<std::string> OnboardScience::StoreSonde(const std::string& observation_id,
                                               const SondeDescent& sonde, double site_value) {
  DataProduct p;
  p.id = fmt::format("sonde-{:02d}", ++sondes_);
  p.kind = ProductKind::kSondeProfile;
  p.value = kSummaryValueBase + std::clamp(site_value, 0.0, 1.0);
  p.created_s = sonde.released_at_s;
  p.location = sonde.landing_position;
  p.provenance =
      fmt::format("sonde released for {} at t={:.1f} s", observation_id, sonde.released_at_s);
  nlohmann::json profile = nlohmann::json::array();
  for (const SondeSample& s : sonde.profile) {
    profile.push_back({{"since_release_s", s.since_release_s},
                       {"alt_m", s.alt_m},
                       {"wind_en_mps", {s.wind_en_mps.x(), s.wind_en_mps.y()}},
                       {"air_density_kgpm3", s.air_density_kgpm3}});
  }
  const auto point = [](const GeoPoint& g) {
    return nlohmann::json{{"lat_deg", g.lat_deg}, {"lon_deg", g.lon_deg}, {"alt_m", g.alt_m}};
  };
  const nlohmann::json j = {{"observation", observation_id},
                            {"released_at_s", sonde.released_at_s},
                            {"release", point(sonde.release_position)},
                            {"landing", point(sonde.landing_position)},
                            {"descent_s", sonde.descent_s},
                            {"profile", profile}};
  if (!store_) return p.id;
  if (auto s = store_->Put(p, JsonText(j)); !s) {
    return tl::unexpected(s.error());
  }
  return p.id;
}

Result<std::optional<std::uint64_t>> OnboardScience::FillStore() {
  if (!store_) return std::optional<std::uint64_t>();
  auto held = store_->StoredBytes();
  if (!held) return tl::unexpected(held.error());
  // A store holding nothing keeps one byte: a capacity of 0 is no store.
  if (auto s = store_->SetCapacityBytes(std::max<std::uint64_t>(*held, 1)); !s) {
    return tl::unexpected(s.error());
  }
  return std::optional<std::uint64_t>(*held);
}

bool OnboardScience::Refused(std::uint64_t bytes) const {
  auto fits = store_->Fits(bytes);
  return fits && !*fits;
}

Result<std::optional<SciencePass>> OnboardScience::Downlink(MissionTime t,
                                                            std::uint64_t budget_bytes) {
  if (!store_) return std::optional<SciencePass>();
  SciencePass out;
  // The summary so far goes first: the ground sees everything in outline before anything in full.
  DataProduct summary;
  summary.id = fmt::format("summary-{:03d}", ++summaries_);
  summary.kind = ProductKind::kSummary;
  summary.value = kSummaryValueBase + 1.0;
  summary.created_s = t;
  summary.provenance = fmt::format("onboard analysis summary of {} science frames", frames_);
  const std::string summary_json = summary_->Json();
  if (auto s = store_->Put(summary, summary_json); !s) {
    if (!Refused(summary_json.size())) return tl::unexpected(s.error());
    out.summary_refused = s.error().message;
  }
  auto pass = store_->PlanPass(budget_bytes);
  if (!pass) return tl::unexpected(pass.error());
  // The simulated ground receives everything the pass selected and acknowledges its manifest.
  const DownlinkAck ack{fmt::format("simulated ground, pass {}", pass->pass), *pass};
  for (const ManifestItem& item : pass->selected) prioritizer_->Forget(item.id);
  if (auto acked = store_->Acknowledge(ack); !acked) return tl::unexpected(acked.error());
  out.pass = std::move(*pass);
  return std::optional<SciencePass>(std::move(out));
}

}  // namespace aeroasis
