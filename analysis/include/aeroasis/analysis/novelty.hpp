#pragma once
// Novelty: an incremental model of what has been seen, in the spirit of DEMUD (Wagstaff et al.
// 2013): the seen feature vectors span a low-dimensional principal subspace, and a new vector is
// novel by how much of it that subspace cannot reconstruct. The model keeps only the running mean
// and covariance of the named features (Welford updates, O(d^2) memory whatever the count), so it
// can observe an endless stream; the principal subspace is re-derived from them when asked.
//
// The features that made a vector new are the ones with the largest reconstruction residuals,
// reported by name.
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

struct NoveltyOptions {
  // Principal components kept as "what has been seen".
  int components = 10;
  // Shrinkage of the correlation matrix toward the identity, so a few observations do not span
  // every direction exactly (and a never-varying feature still has a residual scale).
  double shrinkage = 0.1;
  // Below this many observations the model knows too little: every vector scores 1 (new).
  int min_observations = 12;
  // Features reported as having made a vector new.
  int top_features = 3;
  static const ParameterTable<NoveltyOptions>& Parameters();
  Status Validate(std::string_view source = "novelty") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

struct NoveltyContribution {
  std::string feature;
  double share = 0.0;  // of the squared residual, in [0, 1]
  double z = 0.0;      // the vector's standardised value of this feature (sign: above/below)
};

struct NoveltyResult {
  // In [0, 1]: 1 - exp(-0.5 r^2 / E[r^2]) for residual r, where E[r^2] is the residual that
  // seen data leave on average (about 0.4 for a typical seen vector, > 0.85 at twice the typical
  // residual).
  double score = 1.0;
  double residual = 0.0;          // |r| in standardised units
  double typical_residual = 0.0;  // sqrt(E[r^2])
  bool established = false;       // false below min_observations (score is then 1)
  std::vector<NoveltyContribution> top;
};

class NoveltyModel {
 public:
  // `feature_names` names the vector entries the model uses, by position in the full feature
  // vectors it will be given (`feature_indices`, same length). Fails on invalid options or
  // mismatched lists.
  static Result<NoveltyModel> Create(std::vector<std::string> feature_names,
                                     std::vector<int> feature_indices,
                                     const NoveltyOptions& options = {});
  // The non-shape features of FeatureCatalog(channels): a tile's or region's appearance.
  static Result<NoveltyModel> ForCatalog(int channels, const NoveltyOptions& options = {});

  NoveltyModel(NoveltyModel&&) noexcept;
  NoveltyModel& operator=(NoveltyModel&&) noexcept;
  ~NoveltyModel();

  // How new `features` is against everything observed so far (does not observe it).
  NoveltyResult Score(const std::vector<double>& features) const;
  // Adds a vector to what has been seen.
  void Observe(const std::vector<double>& features);
  std::int64_t observations() const;

 private:
  struct Impl;
  explicit NoveltyModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace aeroasis
