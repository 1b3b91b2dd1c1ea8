#include "aeroasis/analysis/image_analyzer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "aeroasis/analysis/tile_model.hpp"

namespace aeroasis {

const ParameterTable<AnalyzerOptions>& AnalyzerOptions::Parameters() {
  static const ParameterTable<AnalyzerOptions> table({
      {"novelty_match_weight", &AnalyzerOptions::novelty_match_weight, ParameterRange::Closed(0, 1),
       "", "weight of (1 - best signature score) in an image's novelty; the rest is the model's"},
      {"observe_after_scoring",
       &AnalyzerOptions::observe_after_scoring,
       {},
       "",
       "add each good image to the novelty model after scoring it"},
  });
  return table;
}

Status AnalyzerOptions::Validate(std::string_view source) const {
  if (Status s = Parameters().Validate(*this, source); !s) return s;
  if (Status s = features.Validate(fmt::format("{}.features", source)); !s) return s;
  if (Status s = quality.Validate(fmt::format("{}.quality", source)); !s) return s;
  return novelty.Validate(fmt::format("{}.novelty", source));
}

std::string AnalyzerOptions::Describe() const {
  return fmt::format("{}\n  features: {}\n  quality: {}\n  novelty: {}",
                     Parameters().Describe(*this), features.Describe(), quality.Describe(),
                     novelty.Describe());
}

struct ImageAnalyzer::Impl {
  AnalyzerOptions options;
  SignatureSet signatures;
  FeatureExtractor extractor;
  NoveltyModel novelty;
  std::optional<TileModel> tile_model;  // the set's, when it names one

  Impl(AnalyzerOptions o, SignatureSet s, FeatureExtractor e, NoveltyModel n,
       std::optional<TileModel> m)
      : options(std::move(o)),
        signatures(std::move(s)),
        extractor(std::move(e)),
        novelty(std::move(n)),
        tile_model(std::move(m)) {}

  // Appends the tile model's embedding of `image` to its hand-made features.
  Status AppendEmbedding(const Image& image, std::vector<double>& features) const {
    if (!tile_model) return Ok();
    Result<std::vector<double>> e = tile_model->Embed(image);
    if (!e) return tl::unexpected(e.error());
    features.insert(features.end(), e->begin(), e->end());
    return Ok();
  }

  bool IsArtefactMatch(const SignatureMatches& m) const {
    return m.best >= 0 && signatures.signatures[static_cast<std::size_t>(m.best)].artefact &&
           m.best_score >= 0.5;
  }

  ImageAnalysis Analyze(std::vector<double> features, int channels) {
    ImageAnalysis a;
    a.channels = channels;
    a.matches = MatchAll(signatures, features);
    a.quality = AssessDataQuality(features, channels, options.quality);
    a.bad_data = a.quality.bad || IsArtefactMatch(a.matches);
    for (std::size_t i = 0; i < signatures.signatures.size(); ++i) {
      if (signatures.signatures[i].artefact) continue;
      if (a.best_science < 0 || a.matches.scores[i] > a.best_science_score) {
        a.best_science = static_cast<int>(i);
        a.best_science_score = a.matches.scores[i];
      }
    }
    a.novelty_detail = novelty.Score(features);
    const double w = options.novelty_match_weight;
    a.novelty = w * (1.0 - a.best_science_score) + (1.0 - w) * a.novelty_detail.score;
    if (options.observe_after_scoring && !a.bad_data) novelty.Observe(features);
    a.features = std::move(features);
    return a;
  }
};

ImageAnalyzer::ImageAnalyzer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ImageAnalyzer::ImageAnalyzer(ImageAnalyzer&&) noexcept = default;
ImageAnalyzer& ImageAnalyzer::operator=(ImageAnalyzer&&) noexcept = default;
ImageAnalyzer::~ImageAnalyzer() = default;

Result<ImageAnalyzer> ImageAnalyzer::Create(SignatureSet signatures,
                                            const AnalyzerOptions& options) {
  if (Status s = options.Validate(); !s) return tl::unexpected(s.error());
  Result<FeatureExtractor> extractor = FeatureExtractor::Create(options.features);
  if (!extractor) return tl::unexpected(extractor.error());
  std::optional<TileModel> tile_model;
  if (!signatures.tile_model.empty()) {
    Result<TileModel> m = LoadTileModel(signatures.tile_model);
    if (!m) return tl::unexpected(m.error());
    if (m->OutputNames() != signatures.learned_features) {
      return Fail(fmt::format("tile model '{}': its outputs are not the ones the signatures name",
                              signatures.tile_model));
    }
    tile_model = std::move(*m);
  }
  // Novelty stays in the hand-made features even with a tile model: there an unseen HiRISE
  // class ranks higher than in the learned embedding (bench/analysis_hirise, analysis/README.md).
  Result<NoveltyModel> novelty =
      NoveltyModel::ForCatalog(signatures.feature_channels, options.novelty);
  if (!novelty) return tl::unexpected(novelty.error());
  return ImageAnalyzer(std::make_unique<Impl>(options, std::move(signatures), std::move(*extractor),
                                              std::move(*novelty), std::move(tile_model)));
}

namespace {

Status CheckChannels(const Image& image, int layout_channels) {
  if (image.channels != layout_channels && !(layout_channels == 1 && image.channels == 3)) {
    return Fail(
        fmt::format("image has {} channels but the signatures are over the {}-channel "
                    "feature layout",
                    image.channels, layout_channels));
  }
  return Ok();
}

}  // namespace

Result<ImageAnalysis> ImageAnalyzer::AnalyzeImage(const Image& image) {
  if (Status s = CheckChannels(image, impl_->signatures.feature_channels); !s) {
    return tl::unexpected(s.error());
  }
  Result<std::vector<double>> f = impl_->extractor.ExtractImageFeatures(image);
  if (!f) return tl::unexpected(f.error());
  if (Status s = impl_->AppendEmbedding(image, *f); !s) return tl::unexpected(s.error());
  return impl_->Analyze(std::move(*f), image.channels);
}

Result<SceneAnalysis> ImageAnalyzer::AnalyzeScene(const Image& image, const ImageMetadata* metadata,
                                                  const LocalFrame* frame) {
  if (Status s = CheckChannels(image, impl_->signatures.feature_channels); !s) {
    return tl::unexpected(s.error());
  }
  Result<FeatureExtractionResult> r = impl_->extractor.Extract(image, metadata, frame);
  if (!r) return tl::unexpected(r.error());
  SceneAnalysis scene;
  scene.geolocation = r->geolocation;
  scene.image_ground = r->image_ground;
  for (RegionFeatures& region : r->regions) {
    if (impl_->tile_model) {
      // The region's learned features: the model's embedding of a square crop around its box.
      const int side = std::min(
          {std::max({region.bbox_x1 - region.bbox_x0 + 1, region.bbox_y1 - region.bbox_y0 + 1, 32}),
           image.width, image.height});
      const int cx = (region.bbox_x0 + region.bbox_x1) / 2,
                cy = (region.bbox_y0 + region.bbox_y1) / 2;
      const int x0 = std::clamp(cx - side / 2, 0, image.width - side);
      const int y0 = std::clamp(cy - side / 2, 0, image.height - side);
      Image crop{side, side, image.channels, {}};
      const auto row_bytes =
          static_cast<std::size_t>(side) * static_cast<std::size_t>(image.channels);
      crop.pixels.resize(row_bytes * static_cast<std::size_t>(side));
      for (int y = 0; y < side; ++y) {
        const std::size_t src = (static_cast<std::size_t>(y0 + y) * image.width + x0) *
                                static_cast<std::size_t>(image.channels);
        std::copy_n(image.pixels.begin() + static_cast<std::ptrdiff_t>(src), row_bytes,
                    crop.pixels.begin() + static_cast<std::ptrdiff_t>(row_bytes * y));
      }
      if (Status s = impl_->AppendEmbedding(crop, region.values); !s) {
        return tl::unexpected(s.error());
      }
    }
    RegionAnalysis ra;
    ra.region_id = region.id;
    ra.area_px = region.area_px;
    ra.centroid_px = region.centroid_px;
    ra.matches = MatchAll(impl_->signatures, region.values);
    ra.bad_data = AssessDataQuality(region.values, r->channels, impl_->options.quality).bad ||
                  impl_->IsArtefactMatch(ra.matches);
    ra.ground = region.ground;
    scene.regions.push_back(std::move(ra));
  }
  if (Status s = impl_->AppendEmbedding(image, r->image_features); !s) {
    return tl::unexpected(s.error());
  }
  scene.image = impl_->Analyze(std::move(r->image_features), r->channels);
  return scene;
}

ImageAnalysis ImageAnalyzer::AnalyzeFeatures(std::vector<double> features, int channels) {
  return impl_->Analyze(std::move(features), channels);
}

void ImageAnalyzer::Observe(const std::vector<double>& features) {
  impl_->novelty.Observe(features);
}

const SignatureSet& ImageAnalyzer::signatures() const { return impl_->signatures; }
const NoveltyModel& ImageAnalyzer::novelty_model() const { return impl_->novelty; }

}  // namespace aeroasis
