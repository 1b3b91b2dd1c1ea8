#include "aeroasis/analysis/signatures.hpp"

#include <fmt/format.h>

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/tile_model.hpp"
#include "aeroasis/core/config_reader.hpp"
#include "aeroasis/core/read_file.hpp"
#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis {

namespace {

constexpr double kMinScale = 1e-9;

double Standardise(const SignatureFeature& f, const std::vector<double>& x) {
  const double z = (x[static_cast<std::size_t>(f.index)] - f.center) / f.scale;
  return std::clamp(z, -kMaxAbsZ, kMaxAbsZ);
}

double Sigmoid(double t) {
  if (t >= 0) return 1.0 / (1.0 + std::exp(-t));
  const double e = std::exp(t);
  return e / (1.0 + e);
}

// Index of a name in the catalog, then in the learned outputs after it; nullopt when neither.
std::optional<int> LayoutIndex(int channels, const std::vector<std::string>& learned,
                               const std::string& name) {
  if (const std::optional<int> index = FeatureIndex(channels, name)) return index;
  const auto it = std::find(learned.begin(), learned.end(), name);
  if (it == learned.end()) return std::nullopt;
  return static_cast<int>(FeatureNames(channels).size()) + static_cast<int>(it - learned.begin());
}

// Resolves a feature name against the catalog (and the tile model's outputs), recording an error
// naming the field.
int ResolveFeature(const ConfigNode& node, const std::string& name, int channels,
                   const SignatureSet& set) {
  if (name.empty()) return -1;  // the String() read has already recorded the error
  const std::optional<int> index = LayoutIndex(channels, set.learned_features, name);
  if (!index) {
    node.Reject("name",
                set.tile_model.empty()
                    ? fmt::format("a feature of the {}-channel catalog", channels)
                    : fmt::format("a feature of the {}-channel catalog or an output of tile "
                                  "model '{}'",
                                  channels, set.tile_model),
                fmt::format("'{}'", name));
    return -1;
  }
  return *index;
}

// Gabor energies at one orientation (gabor_w8_o45): a landmark's orientation in the frame is
// arbitrary (the sun, the map projection, the aerobot's heading), so learned signatures keep to
// the rotation-invariant features.
bool IsOrientationSpecific(const std::string& name) {
  const auto at = name.rfind("_o");
  return name.rfind("gabor_w", 0) == 0 && at != std::string::npos && at + 2 < name.size() &&
         std::isdigit(static_cast<unsigned char>(name[at + 2]));
}

std::string Number(double v) { return fmt::format("{:.9g}", v); }

// A YAML double-quoted scalar.
std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

const char* SignatureModelKindName(SignatureModelKind kind) {
  switch (kind) {
    case SignatureModelKind::kLogistic:
      return "logistic";
    case SignatureModelKind::kGaussian:
      return "gaussian";
  }
  return "unknown";
}

std::size_t SignatureSet::FeatureCount() const {
  return FeatureNames(feature_channels).size() + learned_features.size();
}

std::optional<std::size_t> SignatureSet::Find(const std::string& name) const {
  for (std::size_t i = 0; i < signatures.size(); ++i) {
    if (signatures[i].name == name) return i;
  }
  return std::nullopt;
}

Result<SignatureSet> ParseSignatures(const std::string& yaml_text, const std::string& source) {
  Result<ConfigDocument> doc = ConfigDocument::Parse(yaml_text, source);
  if (!doc) return tl::unexpected(doc.error());
  const ConfigNode root = doc->Root();
  SignatureSet set;
  root.Integer("format_version", 1, 1);
  set.feature_channels = static_cast<int>(root.Integer("feature_channels", 1, 3, 1));
  if (set.feature_channels == 2) {
    root.Reject("feature_channels", "1 (grey) or 3 (colour)", "2");
    set.feature_channels = 1;
  }
  const int channels = set.feature_channels;
  if (root.Has("tile_model")) {
    set.tile_model = root.String("tile_model");
    if (!set.tile_model.empty()) {
      Result<TileModel> model = LoadTileModel(set.tile_model);
      if (!model) {
        root.Reject("tile_model", "an embedded tile model or a readable model file",
                    fmt::format("'{}' ({})", set.tile_model, model.error().message));
      } else {
        set.learned_features = model->OutputNames();
      }
    }
  }
  std::set<std::string> names;
  const std::vector<ConfigNode> items = root.List("signatures", true);
  if (items.empty() && root.Has("signatures")) {
    root.Reject("signatures", "at least one signature", "an empty list");
  }
  for (const ConfigNode& item : items) {
    Signature s;
    s.name = item.String("name");
    if (!s.name.empty() && !names.insert(s.name).second) {
      item.Reject("name", "a name no other signature has", fmt::format("'{}' again", s.name));
    }
    s.description = item.String("description");
    s.science_value = item.Number("science_value", 0.0, 1.0);
    s.artefact = item.Bool("artefact", false);
    const ConfigNode model = item.Child("model");
    const std::string kind = model.Choice("kind", {"logistic", "gaussian"});
    s.kind = kind == "gaussian" ? SignatureModelKind::kGaussian : SignatureModelKind::kLogistic;
    if (s.kind == SignatureModelKind::kLogistic) s.bias = model.Number("bias", -1e6, 1e6);
    const std::vector<ConfigNode> features = model.List("features", true);
    if (features.empty() && model.Has("features")) {
      model.Reject("features", "at least one feature", "an empty list");
    }
    std::set<std::string> used;
    for (const ConfigNode& f : features) {
      SignatureFeature sf;
      sf.name = f.String("name");
      sf.index = ResolveFeature(f, sf.name, channels, set);
      if (sf.index >= 0 && !used.insert(sf.name).second) {
        f.Reject("name", "a feature listed once per signature", fmt::format("'{}' again", sf.name));
      }
      sf.center = f.Number("center", -1e12, 1e12);
      sf.scale = f.Number("scale", kMinScale, 1e12);
      if (s.kind == SignatureModelKind::kLogistic) {
        sf.weight = f.Number("weight", -1e6, 1e6);
      } else {
        sf.weight = f.Number("weight", 1.0, 1.0, 1.0);
      }
      s.features.push_back(sf);
    }
    for (const ConfigNode& r : model.List("ranges", false)) {
      SignatureRange sr;
      sr.name = r.String("name");
      sr.index = ResolveFeature(r, sr.name, channels, set);
      sr.min = r.OptionalNumber("min", -1e12, 1e12);
      sr.max = r.OptionalNumber("max", -1e12, 1e12);
      if (!sr.min && !sr.max) {
        r.Reject("min", "a min and/or a max", "neither");
      } else if (sr.min && sr.max && *sr.min > *sr.max) {
        r.Reject("max", fmt::format("a max >= min ({})", *sr.min), Number(*sr.max));
      }
      s.ranges.push_back(sr);
    }
    set.signatures.push_back(std::move(s));
  }
  if (Status st = doc->Finish(); !st) return tl::unexpected(st.error());
  return set;
}

Result<SignatureSet> LoadSignatures(const std::string& path) {
  auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  return ParseSignatures(*text, path);
}

std::string SignaturesToYaml(const SignatureSet& set) {
  std::string out;
  for (const std::string& note : set.notes) out += "# " + note + "\n";
  out +=
      "# aeroasis science signatures (format_version 1). Edit freely; every field is validated on "
      "load.\n"
      "# Each feature is standardised, z = (value - center) / scale, clipped to +-5, then\n"
      "#   logistic: score = 1 / (1 + exp(-(bias + sum weight * z)))   (weight > 0: more of this\n"
      "#             feature looks more like the signature)\n"
      "#   gaussian: score = exp(-0.5 * mean(z^2))\n"
      "# and is 0 outside any of the optional `ranges`. science_value in [0, 1] is what a\n"
      "# confident match is worth; artefact: true marks bad data (worth nothing).\n"
      "# Feature names and meanings: perception/include/aeroasis/perception/"
      "feature_extraction.hpp;\n"
      "# learned_s<scale>_f<filter>_<on|off>_<centre|ring>: outputs of the tile_model\n"
      "# (analysis/include/aeroasis/analysis/tile_model.hpp).\n";
  out += "format_version: 1\n";
  out += fmt::format("feature_channels: {}\n", set.feature_channels);
  if (!set.tile_model.empty()) out += fmt::format("tile_model: {}\n", Quote(set.tile_model));
  out += "signatures:\n";
  for (const Signature& s : set.signatures) {
    out += fmt::format("  - name: {}\n", Quote(s.name));
    out += fmt::format("    description: {}\n", Quote(s.description));
    out += fmt::format("    science_value: {}\n", Number(s.science_value));
    out += fmt::format("    artefact: {}\n", s.artefact ? "true" : "false");
    out += "    model:\n";
    out += fmt::format("      kind: {}\n", SignatureModelKindName(s.kind));
    if (s.kind == SignatureModelKind::kLogistic) {
      out += fmt::format("      bias: {}\n", Number(s.bias));
    }
    out += "      features:\n";
    for (const SignatureFeature& f : s.features) {
      out += fmt::format("        - {{name: {}, center: {}, scale: {}", f.name, Number(f.center),
                         Number(f.scale));
      if (s.kind == SignatureModelKind::kLogistic) out += ", weight: " + Number(f.weight);
      out += "}\n";
    }
    if (!s.ranges.empty()) {
      out += "      ranges:\n";
      for (const SignatureRange& r : s.ranges) {
        out += "        - {name: " + r.name;
        if (r.min) out += ", min: " + Number(*r.min);
        if (r.max) out += ", max: " + Number(*r.max);
        out += "}\n";
      }
    }
  }
  return out;
}

double MatchScore(const Signature& signature, const std::vector<double>& features) {
  for (const SignatureRange& r : signature.ranges) {
    assert(r.index >= 0 && static_cast<std::size_t>(r.index) < features.size());
    const double v = features[static_cast<std::size_t>(r.index)];
    if ((r.min && v < *r.min) || (r.max && v > *r.max)) return 0.0;
  }
  if (signature.features.empty()) return 0.0;
  if (signature.kind == SignatureModelKind::kLogistic) {
    double t = signature.bias;
    for (const SignatureFeature& f : signature.features) {
      assert(f.index >= 0 && static_cast<std::size_t>(f.index) < features.size());
      t += f.weight * Standardise(f, features);
    }
    return Sigmoid(t);
  }
  double sum = 0;
  for (const SignatureFeature& f : signature.features) {
    const double z = Standardise(f, features);
    sum += z * z;
  }
  return std::exp(-0.5 * sum / static_cast<double>(signature.features.size()));
}

SignatureMatches MatchAll(const SignatureSet& set, const std::vector<double>& features) {
  SignatureMatches m;
  m.scores.reserve(set.signatures.size());
  for (std::size_t i = 0; i < set.signatures.size(); ++i) {
    const double s = MatchScore(set.signatures[i], features);
    m.scores.push_back(s);
    if (m.best < 0 || s > m.best_score) {
      m.best = static_cast<int>(i);
      m.best_score = s;
    }
  }
  return m;
}

// ---- Learning ----------------------------------------------------------------------------------

const ParameterTable<SignatureLearningOptions>& SignatureLearningOptions::Parameters() {
  static const ParameterTable<SignatureLearningOptions> table({
      {"l1_penalty", &SignatureLearningOptions::l1_penalty, ParameterRange::Closed(0, 10), "",
       "L1 penalty on the logistic weights, per unit of mean example loss"},
      {"l2_penalty", &SignatureLearningOptions::l2_penalty, ParameterRange::Closed(0, 10), "",
       "small L2 penalty keeping collinear features well-posed"},
      {"max_iterations", &SignatureLearningOptions::max_iterations, ParameterRange::Closed(1, 1e7),
       "", "proximal-gradient (FISTA) iterations per signature"},
      {"tolerance", &SignatureLearningOptions::tolerance, ParameterRange::Closed(0, 1), "",
       "stop when the largest weight change falls below this"},
      {"min_abs_weight", &SignatureLearningOptions::min_abs_weight, ParameterRange::Closed(0, 1e3),
       "", "smaller weights are left out of the file"},
      {"use_learned_features",
       &SignatureLearningOptions::use_learned_features,
       {},
       "",
       "with a learned layout, offer the learned outputs as candidate features"},
      {"default_science_value", &SignatureLearningOptions::default_science_value,
       ParameterRange::Closed(0, 1), "", "given to every learned signature"},
      {"artefact_min_nodata_fraction", &SignatureLearningOptions::artefact_min_nodata_fraction,
       ParameterRange::Closed(0, 1), "",
       "a class at least this much no-data fill on average is an artefact signature"},
  });
  return table;
}

Status SignatureLearningOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

namespace {

// Weighted L1/L2-penalised logistic regression by FISTA (accelerated proximal gradient):
// minimises sum_i w_i log(1 + exp(-y_i (b + x_i.beta))) / sum_i w_i + l1 |beta|_1 + l2/2 |beta|^2
// with y in {-1, +1} and the intercept b unpenalised. Returns (b, beta).
std::pair<double, Eigen::VectorXd> FitLogistic(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                               const Eigen::VectorXd& w,
                                               const SignatureLearningOptions& o) {
  const Eigen::Index n = x.rows(), d = x.cols();
  const Eigen::VectorXd wn = w / w.sum();
  // Lipschitz constant of the smooth part: 1/4 * largest eigenvalue of [1 X]^T W [1 X] + l2,
  // bounded by the trace-free power iteration below.
  Eigen::MatrixXd xa(n, d + 1);
  xa.col(0).setOnes();
  xa.rightCols(d) = x;
  Eigen::VectorXd v = Eigen::VectorXd::Ones(d + 1) / std::sqrt(double(d + 1));
  double lambda = 1.0;
  for (int it = 0; it < 50; ++it) {
    const Eigen::VectorXd u = xa.transpose() * (wn.asDiagonal() * (xa * v));
    lambda = u.norm();
    if (lambda <= 0) break;
    v = u / lambda;
  }
  const double step = 1.0 / (0.25 * lambda * 1.05 + o.l2_penalty + 1e-12);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(d + 1), prev = theta, z = theta;
  double t = 1.0;
  for (int it = 0; it < o.max_iterations; ++it) {
    const Eigen::VectorXd margin = (xa * z).cwiseProduct(y);
    Eigen::VectorXd g(n);
    for (Eigen::Index i = 0; i < n; ++i) g(i) = -y(i) * wn(i) * Sigmoid(-margin(i));
    Eigen::VectorXd grad = xa.transpose() * g;
    grad.tail(d) += o.l2_penalty * z.tail(d);
    Eigen::VectorXd next = z - step * grad;
    const double thr = step * o.l1_penalty;
    for (Eigen::Index j = 1; j <= d; ++j) {
      const double a = next(j);
      next(j) = a > thr ? a - thr : (a < -thr ? a + thr : 0.0);
    }
    const double t_next = 0.5 * (1.0 + std::sqrt(1.0 + 4.0 * t * t));
    z = next + ((t - 1.0) / t_next) * (next - theta);
    const double change = (next - theta).cwiseAbs().maxCoeff();
    prev = theta;
    theta = next;
    t = t_next;
    if (it > 10 && change < o.tolerance) break;
  }
  return {theta(0), theta.tail(d)};
}

}  // namespace

Result<SignatureSet> LearnSignatures(const std::vector<LabelledExample>& examples, int channels,
                                     const SignatureLearningOptions& options,
                                     const LearnedFeatureLayout& learned) {
  if (Status s = options.Validate(); !s) return tl::unexpected(s.error());
  if (channels != 1 && channels != 3) {
    return Fail(fmt::format("LearnSignatures: {} channels: expected 1 or 3", channels));
  }
  const std::vector<FeatureInfo>& catalog = FeatureCatalog(channels);
  const std::size_t nf = catalog.size() + learned.names.size();
  auto name_of = [&](int j) -> const std::string& {
    const auto at = static_cast<std::size_t>(j);
    return at < catalog.size() ? catalog[at].name : learned.names[at - catalog.size()];
  };
  std::map<std::string, std::vector<std::size_t>> by_label;
  for (std::size_t i = 0; i < examples.size(); ++i) {
    if (examples[i].features.size() < nf) {
      return Fail(fmt::format("LearnSignatures: example {} ({}) has {} features, expected {}", i,
                              examples[i].label, examples[i].features.size(), nf));
    }
    by_label[examples[i].label].push_back(i);
  }
  if (by_label.size() < 2) {
    return Fail(
        fmt::format("LearnSignatures: {} distinct labels: at least 2 are needed", by_label.size()));
  }

  // Candidate features and their standardisation over all examples.
  std::vector<int> candidates;
  if (!options.candidate_features.empty()) {
    for (const std::string& name : options.candidate_features) {
      const std::optional<int> idx = LayoutIndex(channels, learned.names, name);
      if (!idx) return Fail("SignatureLearningOptions.candidate_features: unknown '" + name + "'");
      candidates.push_back(*idx);
    }
  } else {
    for (std::size_t j = 0; j < catalog.size(); ++j) {
      if (catalog[j].group == FeatureGroup::kShape || IsOrientationSpecific(catalog[j].name)) {
        continue;
      }
      candidates.push_back(static_cast<int>(j));
    }
    if (options.use_learned_features) {
      for (std::size_t j = catalog.size(); j < nf; ++j) candidates.push_back(static_cast<int>(j));
    }
  }
  const auto n = static_cast<Eigen::Index>(examples.size());
  std::vector<int> kept;
  std::vector<double> centers, scales;
  for (const int j : candidates) {
    double mean = 0;
    for (const LabelledExample& e : examples) mean += e.features[static_cast<std::size_t>(j)];
    mean /= static_cast<double>(n);
    double var = 0;
    for (const LabelledExample& e : examples) {
      const double dv = e.features[static_cast<std::size_t>(j)] - mean;
      var += dv * dv;
    }
    const double sd = std::sqrt(var / static_cast<double>(n));
    if (!(sd > 1e-9 * std::max(1.0, std::abs(mean)))) continue;  // no spread: says nothing
    kept.push_back(j);
    centers.push_back(mean);
    scales.push_back(sd);
  }
  if (kept.empty()) return Fail("LearnSignatures: no feature varies across the examples");
  const auto d = static_cast<Eigen::Index>(kept.size());
  Eigen::MatrixXd x(n, d);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index k = 0; k < d; ++k) {
      const double z =
          (examples[static_cast<std::size_t>(i)].features[kept[k]] - centers[k]) / scales[k];
      x(i, k) = std::clamp(z, -kMaxAbsZ, kMaxAbsZ);
    }
  }
  const std::optional<int> nodata_index = FeatureIndex(channels, "nodata_fraction");
  assert(nodata_index);

  SignatureSet set;
  set.feature_channels = channels;
  bool any_learned = false;
  for (const int j : kept) any_learned |= static_cast<std::size_t>(j) >= catalog.size();
  if (any_learned) {  // a set that names no learned output needs no model
    set.tile_model = learned.tile_model;
    set.learned_features = learned.names;
  }
  const double class_count = static_cast<double>(by_label.size());
  for (const auto& [label, members] : by_label) {
    // One-vs-rest with each class weighted equally: the positives carry half the weight, the
    // negatives the other half shared equally among the other classes.
    Eigen::VectorXd y = -Eigen::VectorXd::Ones(n);
    Eigen::VectorXd w(n);
    for (const auto& [other, others] : by_label) {
      const double share = other == label ? 0.5 : 0.5 / (class_count - 1.0);
      for (const std::size_t i : others) {
        w(static_cast<Eigen::Index>(i)) = share / static_cast<double>(others.size());
      }
    }
    double nodata = 0;
    for (const std::size_t i : members) {
      y(static_cast<Eigen::Index>(i)) = 1.0;
      nodata += examples[i].features[static_cast<std::size_t>(*nodata_index)];
    }
    nodata /= static_cast<double>(members.size());
    const auto [bias, beta] = FitLogistic(x, y, w, options);

    Signature s;
    s.name = label;
    s.kind = SignatureModelKind::kLogistic;
    s.artefact = nodata >= options.artefact_min_nodata_fraction;
    s.science_value = s.artefact ? 0.0 : options.default_science_value;
    s.bias = bias;
    s.description = fmt::format("learned from {} examples labelled '{}' against {} others ({}); {}",
                                members.size(), label, examples.size() - members.size(),
                                "one-vs-rest L1 logistic regression",
                                s.artefact ? "an artefact class (mostly no-data fill): bad data"
                                           : "edit science_value to what it is worth");
    std::vector<Eigen::Index> order;
    for (Eigen::Index k = 0; k < d; ++k) {
      if (std::abs(beta(k)) >= options.min_abs_weight) order.push_back(k);
    }
    // Strongest features first, so the file reads in order of importance.
    // (Through a reference: clang 14, which builds the fuzzers, cannot capture a binding.)
    const Eigen::VectorXd& weights = beta;
    std::sort(order.begin(), order.end(), [&weights](Eigen::Index a, Eigen::Index b) {
      return std::abs(weights(a)) > std::abs(weights(b));
    });
    for (const Eigen::Index k : order) {
      s.features.push_back(SignatureFeature{name_of(kept[k]), kept[k],
                                            centers[static_cast<std::size_t>(k)],
                                            scales[static_cast<std::size_t>(k)], beta(k)});
    }
    if (s.features.empty()) {
      // The penalty removed everything: keep the single most informative feature so the file
      // stays valid (its weight is then tiny, and the signature scores by its prior).
      Eigen::Index best = 0;
      beta.cwiseAbs().maxCoeff(&best);
      s.features.push_back(SignatureFeature{name_of(kept[best]), kept[best],
                                            centers[static_cast<std::size_t>(best)],
                                            scales[static_cast<std::size_t>(best)], beta(best)});
    }
    set.signatures.push_back(std::move(s));
  }
  return set;
}

Result<FeatureSpaceComparison> CompareFeatureSpaces(const std::vector<LabelledExample>& examples,
                                                    int channels,
                                                    const SignatureLearningOptions& options,
                                                    const LearnedFeatureLayout& learned, int folds,
                                                    std::uint64_t seed) {
  if (folds < 2) return Fail(fmt::format("CompareFeatureSpaces: {} folds: expected >= 2", folds));
  std::vector<std::string> labels, groups;
  for (const LabelledExample& e : examples) {
    labels.push_back(e.label);
    groups.push_back(e.group);
  }
  const std::vector<int> fold = GroupedFolds(labels, groups, folds, seed);
  FeatureSpaceComparison c;
  c.folds = folds;
  for (const bool with_learned : {false, true}) {
    SignatureLearningOptions o = options;
    o.use_learned_features = with_learned;
    std::vector<std::string> truth, predicted;
    for (int f = 0; f < folds; ++f) {
      std::vector<LabelledExample> train;
      for (std::size_t i = 0; i < examples.size(); ++i) {
        if (fold[i] != f) train.push_back(examples[i]);
      }
      Result<SignatureSet> set = LearnSignatures(train, channels, o, learned);
      if (!set) return tl::unexpected(set.error());
      for (std::size_t i = 0; i < examples.size(); ++i) {
        if (fold[i] != f || examples[i].augmented || !set->Find(examples[i].label)) continue;
        const SignatureMatches m = MatchAll(*set, examples[i].features);
        truth.push_back(examples[i].label);
        predicted.push_back(set->signatures[static_cast<std::size_t>(m.best)].name);
      }
    }
    (with_learned ? c.with_learned : c.hand_only) = BalancedAccuracy(truth, predicted);
  }
  c.use_learned = c.with_learned > c.hand_only;
  return c;
}

}  // namespace aeroasis
