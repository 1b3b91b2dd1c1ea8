#pragma once
// Science signatures: what a scientist wants the aerobot to recognise ("dark dune", "crater"),
// each a model over NAMED features of perception's FeatureCatalog, kept in a YAML file a person
// can read and edit. Matching gives every signature a score in [0, 1] for a feature vector (a
// region's or a whole image's).
//
// The file (format_version 1):
//
//   format_version: 1
//   feature_channels: 1            # the FeatureCatalog layout the names come from (1 or 3)
//   tile_model: hirise-tiles       # optional: a learned tile model (tile_model.hpp) whose
//                                  # outputs (learned_s0_f03_on_centre ...) features may name
//   signatures:
//     - name: crater               # unique, non-empty
//       description: ...           # free text for the person reading it
//       science_value: 0.8         # in [0, 1]: what a confident match is worth
//       artefact: false            # true: a match means bad data, worth nothing (optional)
//       model:
//         kind: logistic           # logistic | gaussian
//         bias: -1.3               # logistic only
//         features:                # at least one; every name must be in the catalog
//           - {name: grey_std, center: 0.12, scale: 0.05, weight: 0.8}
//         ranges:                  # optional hard gates: outside any of them the score is 0
//           - {name: nodata_fraction, max: 0.2}
//
// Each feature is first standardised, z = (x - center) / scale, and clipped to +-kMaxAbsZ (so a
// wild value in one feature cannot dominate). Then:
//   logistic: score = 1 / (1 + exp(-(bias + sum weight_i z_i)))  -- the weights say how much
//             each named feature pushes toward (+) or away from (-) the signature;
//   gaussian: score = exp(-0.5 * mean_i (z_i^2))  -- center is the typical value, scale its
//             spread (weight, if given, must be 1; it is not used).
// Ranges take `min` and/or `max` (at least one). A feature name is one of the catalog's or, with
// a tile_model, one of the model's outputs; the vector a set is matched against is the catalog's
// features followed by the model's embedding of the same image (SignatureSet::FeatureCount).
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aeroasis/core/parameters.hpp"
#include "aeroasis/core/result.hpp"

namespace aeroasis {

// Standardised feature values are clipped to this many scales from the center.
inline constexpr double kMaxAbsZ = 5.0;

enum class SignatureModelKind {
  kLogistic,  // a linear classifier over standardised features (learned from examples)
  kGaussian,  // a diagonal Gaussian: typical values and spreads (hand-written or learned)
};
const char* SignatureModelKindName(SignatureModelKind kind);

struct SignatureFeature {
  std::string name;
  int index = -1;  // in FeatureNames(channels); resolved at load
  double center = 0.0;
  double scale = 1.0;  // > 0
  double weight = 1.0;
};

struct SignatureRange {
  std::string name;
  int index = -1;
  std::optional<double> min, max;
};

struct Signature {
  std::string name;
  std::string description;
  double science_value = 0.5;  // [0, 1]
  bool artefact = false;       // a match marks bad data
  SignatureModelKind kind = SignatureModelKind::kLogistic;
  double bias = 0.0;
  std::vector<SignatureFeature> features;
  std::vector<SignatureRange> ranges;
};

struct SignatureSet {
  int feature_channels = 1;
  // Name (embedded) or path of the tile model whose outputs follow the catalog's features; empty:
  // the set uses hand-made features only. `learned_features` are that model's output names.
  std::string tile_model;
  std::vector<std::string> learned_features;
  std::vector<Signature> signatures;
  // Lines written as comments at the top of the file (how it was made); not read back.
  std::vector<std::string> notes;
  // Length of the feature vectors the set is matched against.
  std::size_t FeatureCount() const;
  // Index of a signature by name, or nullopt.
  std::optional<std::size_t> Find(const std::string& name) const;
};

// Parses and validates a signature file. Every problem is an error naming the source and the
// field path ("sigs.yaml: signatures[2].model.features[0].name: expected a feature of the
// 1-channel catalog, got 'grey_meen'"): a missing field, an unknown field, an unknown feature
// name, a value out of range, a duplicate signature name.
Result<SignatureSet> ParseSignatures(const std::string& yaml_text, const std::string& source);
Result<SignatureSet> LoadSignatures(const std::string& path);
// The YAML text of a set (with a header comment that explains the model); ParseSignatures of it
// gives the same set back (numbers to 9 significant digits).
std::string SignaturesToYaml(const SignatureSet& set);

// Score of one signature for a feature vector laid out as FeatureNames(set.feature_channels) (a
// longer vector is fine: colour layouts start with the grey features). In [0, 1].
double MatchScore(const Signature& signature, const std::vector<double>& features);

struct SignatureMatches {
  std::vector<double> scores;  // aligned with SignatureSet::signatures
  int best = -1;               // index of the highest score; -1 when the set is empty
  double best_score = 0.0;
};
SignatureMatches MatchAll(const SignatureSet& set, const std::vector<double>& features);

// ---- Learning signatures from labelled examples ---------------------------------------------

struct LabelledExample {
  std::string label;             // the class; one signature per distinct label
  std::string group;             // e.g. the source observation (informational; may be empty)
  std::vector<double> features;  // FeatureNames(channels) layout, then any learned features
  // A label-preserving copy of another example (AugmentExample), with that example's group so
  // grouped folds keep it on its original's side: learned from, never scored.
  bool augmented = false;
};

// Features that follow the catalog's in each example: a tile model's outputs.
struct LearnedFeatureLayout {
  std::string tile_model;          // name (embedded) or path, written into the set
  std::vector<std::string> names;  // TileModel::OutputNames()
};

struct SignatureLearningOptions {
  // L1 penalty on the logistic weights (per unit of mean example loss): larger keeps fewer
  // features per signature. 0.02 keeps about 10-30 of the catalog's features per class.
  double l1_penalty = 0.02;
  // Small L2 penalty that keeps the optimisation well-posed when features are collinear.
  double l2_penalty = 1e-3;
  int max_iterations = 3000;  // proximal-gradient (FISTA) iterations per signature
  double tolerance = 1e-7;    // stop when the largest weight change falls below this
  // Weights below this (in absolute value) are left out of the file.
  double min_abs_weight = 1e-4;
  // Features considered (names of the catalog or learned outputs); empty = every feature except
  // the shape group (a whole tile's shape is the same for every tile), and every learned output;
  // features with no spread in the examples are left out either way.
  std::vector<std::string> candidate_features;
  // With a learned layout: false keeps the learned outputs out of the default candidates (the
  // signatures then use the hand-made features only, and name no tile model).
  bool use_learned_features = true;
  // science_value given to every learned signature; the scientist edits it afterwards.
  double default_science_value = 0.5;
  // A class whose examples are on average at least this much no-data fill is learned as an
  // artefact signature (science value 0): HiRISE's `edge` tiles are half fill.
  double artefact_min_nodata_fraction = 0.2;

  static const ParameterTable<SignatureLearningOptions>& Parameters();
  Status Validate(std::string_view source = "signature_learning") const;
  std::string Describe() const { return Parameters().Describe(*this); }
};

// One logistic signature per label (one-vs-rest, classes weighted equally whatever their
// example counts), each keeping the features its L1 penalty did not drop. Errors: fewer than two
// labels, a label with no examples' features of the catalog's size, invalid options.
// With a `learned` layout every example carries the catalog's features followed by those outputs,
// and the set names the tile model.
Result<SignatureSet> LearnSignatures(const std::vector<LabelledExample>& examples, int channels,
                                     const SignatureLearningOptions& options = {},
                                     const LearnedFeatureLayout& learned = {});

// Which features signatures should use, measured rather than assumed: the balanced accuracy, on
// grouped folds (LabelledExample::group; augmented copies are learned from, never scored), of the
// signatures learned from the hand-made features alone and from them with the learned outputs.
struct FeatureSpaceComparison {
  double hand_only = 0.0;
  double with_learned = 0.0;
  bool use_learned = false;  // with_learned > hand_only
  int folds = 0;
};
Result<FeatureSpaceComparison> CompareFeatureSpaces(const std::vector<LabelledExample>& examples,
                                                    int channels,
                                                    const SignatureLearningOptions& options,
                                                    const LearnedFeatureLayout& learned,
                                                    int folds = 4, std::uint64_t seed = 1);

}  // namespace aeroasis
