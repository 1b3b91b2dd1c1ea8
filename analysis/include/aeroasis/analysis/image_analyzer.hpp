#pragma once
// The analysis of one science image: perception's features, every signature's match, bad-data
// checks and novelty against what the analyzer has seen -- for the whole image (the cheap path,
// for tiles) or for the whole image and each of its segmented regions with their ground
// locations (the input of summaries and site selection).
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/analysis/data_quality.hpp"
#include "aeroasis/analysis/novelty.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/vehicle/image.hpp"

namespace aeroasis {

struct AnalyzerOptions {
  FeatureExtractionOptions features;
  DataQualityOptions quality;
  NoveltyOptions novelty;
  // Novelty of an image = match_weight * (1 - its best non-artefact signature score)
  //                     + (1 - match_weight) * the novelty model's score:
  // new can mean "no signature explains it" as well as "unlike the data seen so far". 0 by
  // default: on the HiRISE tiles the no-match term ranks an unseen class barely above chance and
  // dilutes the reconstruction term (bench/analysis_hirise; bench/RESULTS.md).
  double novelty_match_weight = 0.0;
  // Each analysed image that is not bad data is added to the novelty model after scoring, so the
  // tenth image of a kind is no longer new.
  bool observe_after_scoring = true;
  static const ParameterTable<AnalyzerOptions>& Parameters();
  Status Validate(std::string_view source = "analysis") const;
  // This struct's values, then each nested struct's on its own line.
  std::string Describe() const;
};

struct ImageAnalysis {
  // FeatureNames(channels) layout, then the tile model's embedding when the signature set names
  // one (SignatureSet::tile_model): the features its signatures and novelty read.
  std::vector<double> features;
  int channels = 1;
  SignatureMatches matches;
  DataQuality quality;
  // quality.bad, or the best match is an artefact signature scoring >= 0.5.
  bool bad_data = false;
  double novelty = 0.0;  // [0, 1], see AnalyzerOptions::novelty_match_weight
  NoveltyResult novelty_detail;
  // Best signature that is not an artefact, -1 when none; and its score.
  int best_science = -1;
  double best_science_score = 0.0;
};

struct RegionAnalysis {
  std::int32_t region_id = 0;
  int area_px = 0;
  Eigen::Vector2d centroid_px = Eigen::Vector2d::Zero();
  SignatureMatches matches;
  bool bad_data = false;
  std::optional<GroundFootprint> ground;
};

struct SceneAnalysis {
  ImageAnalysis image;
  std::vector<RegionAnalysis> regions;
  std::optional<GroundFootprint> image_ground;
  GeolocationStatus geolocation = GeolocationStatus::kUnavailable;
};

class ImageAnalyzer {
 public:
  // Fails on invalid options or a signature set for another feature layout than `channels`.
  static Result<ImageAnalyzer> Create(SignatureSet signatures, const AnalyzerOptions& options = {});

  ImageAnalyzer(ImageAnalyzer&&) noexcept;
  ImageAnalyzer& operator=(ImageAnalyzer&&) noexcept;
  ~ImageAnalyzer();

  // Whole-image features only. Errors: images FeatureExtractor rejects, or whose channel count
  // differs from the signatures' feature layout (grey signatures accept colour images: the grey
  // features come first).
  Result<ImageAnalysis> AnalyzeImage(const Image& image);
  // Whole image and every region, located on the ground when metadata and frame allow it.
  Result<SceneAnalysis> AnalyzeScene(const Image& image, const ImageMetadata* metadata,
                                     const LocalFrame* frame);
  // Analysis of an already-extracted whole-image feature vector (benchmarks, tests).
  ImageAnalysis AnalyzeFeatures(std::vector<double> features, int channels);

  // Primes the novelty model with data known to be ordinary (e.g. the training examples).
  void Observe(const std::vector<double>& features);
  const SignatureSet& signatures() const;
  const NoveltyModel& novelty_model() const;

 private:
  struct Impl;
  explicit ImageAnalyzer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace aeroasis
