// Science analysis on the HiRISE landmark tiles (../shared/data/hirise): hand-made features against
// the learned tile model (tile_model.hpp), judged on observations the models never saw.
//
// Protocol (nested, so no figure is read where it was tuned): outer grouped 5-fold by
// source_observation, streak withheld from every training step (the tile model's feature bank,
// the signatures, the novelty reference). Inside each outer training part, inner grouped folds
// choose the feature space (hand, learned, both) and the L1 penalty of the signatures, and the
// novelty space (by leaving each known class out in turn and asking novelty to find it); the
// choice is then trained on the whole outer training part and scored on the outer test fold.
// Training examples are augmented (rotations/flips, brightness, contrast) and classes weighted
// equally (LearnSignatures). Prints every candidate's outer figures too (the comparison), the
// learning curve (fraction of the outer training observations against both figures), the cost
// per tile on one core, and each figure beside its target with PASS/FAIL.
//
//   build/bench/analysis_hirise [--data DIR] [--folds K] [--seeds N] [--augment N]
//       [--curve 0|1] [--filters N] [--side PX] [--scales N] [--threshold X] [--patch PX]
//       [--stride PX] [--write-model analysis/models/hirise-tiles.txt]
// --write-model retrains the shipped tile model on every tile (seed 1) and writes it, with the
// command and data in its header (analysis/models/README.md: how the shipped signatures are
// then learned with it).
#include <fmt/format.h>
#include <time.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/novelty.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/analysis/tile_model.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/core/statistics.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/vehicle/image_io.hpp"

using namespace aeroasis;

namespace {

constexpr const char* kNovelClass = "streak";
constexpr double kTargetBalancedAccuracy = 0.80;
constexpr double kTargetNoveltyAuroc = 0.85;
constexpr double kTargetEmbedMs = 5.0;
constexpr double kTargetModelBytes = 10e6;
constexpr double kTargetTrainingMinutes = 15.0;

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (const double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}
const char* Verdict(bool pass) { return pass ? "PASS" : "FAIL"; }

struct Tile {
  std::string filename, label, group;
  Image image;
  std::vector<double> hand;
  std::vector<Image> augmented;
  std::vector<std::vector<double>> augmented_hand;
};

// Augmented copies are seeded by the tile's index and the copy's (AugmentExample).
Image Augment(const Image& image, std::size_t tile, int copy) {
  return AugmentExample(image, Mix64(tile * 64 + static_cast<std::size_t>(copy) + 1));
}

enum class Space { kHand, kLearned, kBoth };
const char* SpaceName(Space s) {
  switch (s) {
    case Space::kHand:
      return "hand";
    case Space::kLearned:
      return "learned";
    case Space::kBoth:
      return "both";
  }
  return "?";
}
constexpr Space kSpaces[] = {Space::kHand, Space::kLearned, Space::kBoth};

struct Config {
  Space space = Space::kBoth;
  double l1 = 0.02;
  std::string Name() const { return fmt::format("{}/l1={}", SpaceName(space), l1); }
};

// The features of every tile (and of every augmented copy) for one outer fold's tile model.
struct FoldFeatures {
  std::vector<std::vector<double>> full;                    // hand ++ embedding, per tile
  std::vector<std::vector<std::vector<double>>> augmented;  // per tile, per copy (training only)
  LearnedFeatureLayout layout;
};

std::vector<std::string> Candidates(Space space, const LearnedFeatureLayout& layout) {
  std::vector<std::string> names;
  if (space != Space::kLearned) {
    for (const FeatureInfo& f : FeatureCatalog(1)) {
      if (f.group == FeatureGroup::kShape) continue;
      const auto at = f.name.rfind("_o");  // orientation-specific Gabor energies
      if (f.name.rfind("gabor_w", 0) == 0 && at != std::string::npos && at + 2 < f.name.size() &&
          std::isdigit(static_cast<unsigned char>(f.name[at + 2]))) {
        continue;
      }
      names.push_back(f.name);
    }
  }
  if (space != Space::kHand) {
    names.insert(names.end(), layout.names.begin(), layout.names.end());
    names.push_back("nodata_fraction");  // the learned bank sees fill as no response at all
  }
  return names;
}

Result<SignatureSet> Learn(const std::vector<Tile>& tiles, const FoldFeatures& ff,
                           const std::vector<std::size_t>& train, const Config& c,
                           int max_iterations) {
  std::vector<LabelledExample> ex;
  for (const std::size_t i : train) {
    ex.push_back(LabelledExample{tiles[i].label, tiles[i].group, ff.full[i]});
    for (const auto& a : ff.augmented[i]) ex.push_back(LabelledExample{tiles[i].label, "", a});
  }
  SignatureLearningOptions o;
  o.l1_penalty = c.l1;
  o.max_iterations = max_iterations;
  o.tolerance = 1e-5;
  o.candidate_features = Candidates(c.space, ff.layout);
  return LearnSignatures(ex, 1, o, ff.layout);
}

std::string Predict(const SignatureSet& set, const std::vector<double>& f) {
  const SignatureMatches m = MatchAll(set, f);
  return set.signatures[static_cast<std::size_t>(m.best)].name;
}

// ---- Novelty ----------------------------------------------------------------------------------

enum class NoveltyKind { kNearest, kNearest5, kDemud };
struct NoveltyMethod {
  Space space;
  NoveltyKind kind;
  std::string Name() const {
    const char* k = kind == NoveltyKind::kNearest    ? "nearest"
                    : kind == NoveltyKind::kNearest5 ? "nearest-5"
                                                     : "demud";
    return fmt::format("{}/{}", SpaceName(space), k);
  }
};

std::vector<int> SpaceIndices(Space s, const LearnedFeatureLayout& layout) {
  std::vector<int> idx;
  for (const std::string& n : Candidates(s, layout)) {
    const std::optional<int> i = FeatureIndex(1, n);
    if (i) {
      idx.push_back(*i);
    } else {
      const auto it = std::find(layout.names.begin(), layout.names.end(), n);
      idx.push_back(static_cast<int>(FeatureNames(1).size() + (it - layout.names.begin())));
    }
  }
  return idx;
}

// Raw novelty of each query tile against the reference tiles (larger: newer).
std::vector<double> RawNoveltyScores(const NoveltyMethod& m, const FoldFeatures& ff,
                                     const std::vector<std::size_t>& reference,
                                     const std::vector<std::size_t>& query) {
  const std::vector<int> idx = SpaceIndices(m.space, ff.layout);
  std::vector<double> out;
  if (m.kind == NoveltyKind::kDemud) {
    std::vector<std::string> names;
    for (const int i : idx) names.push_back(std::to_string(i));
    NoveltyModel model = NoveltyModel::Create(names, idx).value();
    for (const std::size_t r : reference) model.Observe(ff.full[r]);
    for (const std::size_t q : query) out.push_back(model.Score(ff.full[q]).residual);
    return out;
  }
  const auto d = static_cast<Eigen::Index>(idx.size());
  auto gather = [&](std::size_t t) {
    Eigen::VectorXd v(d);
    for (Eigen::Index j = 0; j < d; ++j) v(j) = ff.full[t][static_cast<std::size_t>(idx[j])];
    return v;
  };
  Eigen::MatrixXd ref(d, static_cast<Eigen::Index>(reference.size()));
  for (std::size_t r = 0; r < reference.size(); ++r)
    ref.col(static_cast<Eigen::Index>(r)) = gather(reference[r]);
  const Eigen::VectorXd mu = ref.rowwise().mean();
  Eigen::VectorXd sd = ((ref.colwise() - mu).array().square().rowwise().mean()).sqrt();
  for (Eigen::Index j = 0; j < d; ++j) sd(j) = sd(j) > 1e-12 ? 1.0 / sd(j) : 0.0;
  ref = sd.asDiagonal() * (ref.colwise() - mu);
  const int k = m.kind == NoveltyKind::kNearest ? 1 : 5;
  for (const std::size_t q : query) {
    const Eigen::VectorXd z = sd.asDiagonal() * (gather(q) - mu);
    std::vector<double> dist(reference.size());
    for (std::size_t r = 0; r < reference.size(); ++r) {
      dist[r] = (ref.col(static_cast<Eigen::Index>(r)) - z).squaredNorm();
    }
    const std::size_t kk = std::min<std::size_t>(static_cast<std::size_t>(k), dist.size());
    std::partial_sort(dist.begin(), dist.begin() + static_cast<std::ptrdiff_t>(kk), dist.end());
    double s = 0;
    for (std::size_t t = 0; t < kk; ++t) s += std::sqrt(dist[t]);
    out.push_back(s / static_cast<double>(kk));
  }
  return out;
}

// Novelty as a calibrated share in [0, 1]: the fraction of reference tiles that are less new
// against the reference tiles of OTHER observations than the query is against all of them
// (DEMUD: against all of them, in-sample). Scores of different folds and methods are then
// comparable and can be pooled.
std::vector<double> NoveltyScores(const NoveltyMethod& m, const FoldFeatures& ff,
                                  const std::vector<std::size_t>& reference,
                                  const std::vector<std::size_t>& query,
                                  const std::vector<std::string>& group_of) {
  std::vector<double> calib;
  if (m.kind == NoveltyKind::kDemud) {
    calib = RawNoveltyScores(m, ff, reference, reference);
  } else {
    std::map<std::string, std::vector<std::size_t>> by_group;
    for (const std::size_t r : reference) by_group[group_of[r]].push_back(r);
    for (const auto& [g, members] : by_group) {
      std::vector<std::size_t> others;
      for (const std::size_t r : reference) {
        if (group_of[r] != g) others.push_back(r);
      }
      const std::vector<double> s = RawNoveltyScores(m, ff, others, members);
      calib.insert(calib.end(), s.begin(), s.end());
    }
  }
  std::sort(calib.begin(), calib.end());
  std::vector<double> out;
  for (const double raw : RawNoveltyScores(m, ff, reference, query)) {
    const auto below = std::lower_bound(calib.begin(), calib.end(), raw) - calib.begin();
    out.push_back(static_cast<double>(below) /
                  static_cast<double>(std::max<std::size_t>(1, calib.size())));
  }
  return out;
}

std::vector<NoveltyMethod> NoveltyMethods() {
  std::vector<NoveltyMethod> v;
  for (const Space s : kSpaces) {
    for (const NoveltyKind k :
         {NoveltyKind::kNearest, NoveltyKind::kNearest5, NoveltyKind::kDemud}) {
      v.push_back({s, k});
    }
  }
  return v;
}

// ---- One outer training part ------------------------------------------------------------------

struct Options {
  std::string dir = std::string(AEROASIS_SHARED_DATA_DIR) + "/hirise";
  int folds = 5;
  int inner_folds = 4;
  int seeds = 1;
  int augment = 2;
  int max_iterations = 600;
  bool curve = true;
  std::vector<double> l1s = {0.005, 0.02};
  TileModelOptions model;
};

FoldFeatures Featurise(const std::vector<Tile>& tiles, const std::vector<std::size_t>& train,
                       const TileModel& model) {
  FoldFeatures ff;
  ff.layout = LearnedFeatureLayout{"fold", model.OutputNames()};
  ff.full.resize(tiles.size());
  ff.augmented.resize(tiles.size());
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    ff.full[i] = tiles[i].hand;
    const std::vector<double> e = model.Embed(tiles[i].image).value();
    ff.full[i].insert(ff.full[i].end(), e.begin(), e.end());
  }
  for (const std::size_t i : train) {
    for (std::size_t a = 0; a < tiles[i].augmented.size(); ++a) {
      std::vector<double> f = tiles[i].augmented_hand[a];
      const std::vector<double> e = model.Embed(tiles[i].augmented[a]).value();
      f.insert(f.end(), e.begin(), e.end());
      ff.augmented[i].push_back(std::move(f));
    }
  }
  return ff;
}

struct Choice {
  Config config;
  NoveltyMethod novelty{Space::kBoth, NoveltyKind::kNearest};
  std::map<std::string, double> inner_accuracy, inner_novelty;
};

// Chooses the signature config and the novelty method on inner grouped folds of `train`.
Choice ChooseOnInnerFolds(const std::vector<Tile>& tiles, const FoldFeatures& ff,
                          const std::vector<std::size_t>& train, const Options& o,
                          std::uint64_t seed, const std::vector<std::string>& group_of) {
  std::vector<std::string> labels, groups;
  for (const std::size_t i : train) {
    labels.push_back(tiles[i].label);
    groups.push_back(tiles[i].group);
  }
  const std::vector<int> inner = GroupedFolds(labels, groups, o.inner_folds, seed + 101);
  Choice choice;
  double best = -1;
  for (const Space s : kSpaces) {
    for (const double l1 : o.l1s) {
      const Config c{s, l1};
      std::vector<std::string> truth, pred;
      for (int g = 0; g < o.inner_folds; ++g) {
        std::vector<std::size_t> tr;
        for (std::size_t t = 0; t < train.size(); ++t) {
          if (inner[t] != g) tr.push_back(train[t]);
        }
        const SignatureSet set = Learn(tiles, ff, tr, c, o.max_iterations).value();
        for (std::size_t t = 0; t < train.size(); ++t) {
          if (inner[t] != g) continue;
          truth.push_back(tiles[train[t]].label);
          pred.push_back(Predict(set, ff.full[train[t]]));
        }
      }
      const double b = BalancedAccuracy(truth, pred);
      choice.inner_accuracy[c.Name()] = b;
      if (b > best) {
        best = b;
        choice.config = c;
      }
    }
  }
  // Novelty: each known class in turn plays the unseen one.
  std::set<std::string> classes(labels.begin(), labels.end());
  double best_auc = -1;
  for (const NoveltyMethod& m : NoveltyMethods()) {
    std::vector<double> aucs;
    for (const std::string& left_out : classes) {
      std::vector<double> scores;
      std::vector<bool> positive;
      for (int g = 0; g < o.inner_folds; ++g) {
        std::vector<std::size_t> ref, query;
        for (std::size_t t = 0; t < train.size(); ++t) {
          if (inner[t] == g) {
            query.push_back(train[t]);
          } else if (labels[t] != left_out) {
            ref.push_back(train[t]);
          }
        }
        const std::vector<double> s = NoveltyScores(m, ff, ref, query, group_of);
        scores.insert(scores.end(), s.begin(), s.end());
        for (const std::size_t q : query) positive.push_back(tiles[q].label == left_out);
      }
      aucs.push_back(Auroc(scores, positive));
    }
    const double auc = Mean(aucs);
    choice.inner_novelty[m.Name()] = auc;
    if (auc > best_auc) {
      best_auc = auc;
      choice.novelty = m;
    }
  }
  return choice;
}

struct OuterResult {
  std::vector<std::string> truth, pred;
  std::vector<double> novelty;
  std::vector<bool> novel;
  std::map<std::string, std::vector<std::string>> candidate_pred;  // config -> predictions
  std::map<std::string, std::vector<double>> candidate_novelty;    // method -> scores
};

void Append(OuterResult& into, const OuterResult& r) {
  into.truth.insert(into.truth.end(), r.truth.begin(), r.truth.end());
  into.pred.insert(into.pred.end(), r.pred.begin(), r.pred.end());
  into.novelty.insert(into.novelty.end(), r.novelty.begin(), r.novelty.end());
  into.novel.insert(into.novel.end(), r.novel.begin(), r.novel.end());
  for (const auto& [k, v] : r.candidate_pred) {
    into.candidate_pred[k].insert(into.candidate_pred[k].end(), v.begin(), v.end());
  }
  for (const auto& [k, v] : r.candidate_novelty) {
    into.candidate_novelty[k].insert(into.candidate_novelty[k].end(), v.begin(), v.end());
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress lines as they come
  Options o;
  std::string write_model;
  std::string command = "build/bench/analysis_hirise";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--data")
      o.dir = argv[i + 1];
    else if (a == "--folds")
      o.folds = std::atoi(argv[i + 1]);
    else if (a == "--seeds")
      o.seeds = std::atoi(argv[i + 1]);
    else if (a == "--augment")
      o.augment = std::atoi(argv[i + 1]);
    else if (a == "--curve")
      o.curve = std::atoi(argv[i + 1]) != 0;
    else if (a == "--filters")
      o.model.filters = std::atoi(argv[i + 1]);
    else if (a == "--side")
      o.model.working_side_px = std::atoi(argv[i + 1]);
    else if (a == "--scales")
      o.model.scales = std::atoi(argv[i + 1]);
    else if (a == "--threshold")
      o.model.threshold = std::atof(argv[i + 1]);
    else if (a == "--stride")
      o.model.stride_px = std::atoi(argv[i + 1]);
    else if (a == "--patch")
      o.model.patch_px = std::atoi(argv[i + 1]);
    else if (a == "--iterations")
      o.max_iterations = std::atoi(argv[i + 1]);
    else if (a == "--write-model")
      write_model = argv[i + 1];
    else {
      fmt::print(stderr, "unknown option {}\n", a);
      return 2;
    }
  }
  const double cpu0 = ProcessCpuSeconds();
  auto rows = ReadLabelsCsv(o.dir + "/labels.csv");
  if (!rows) {
    fmt::print(stderr, "{}\n", rows.error().message);
    return 1;
  }
  auto extractor = FeatureExtractor::Create().value();
  std::vector<Tile> tiles;
  std::vector<double> hand_ms;
  for (const LabelRow& r : *rows) {
    auto image = ReadImageFile(o.dir + "/images/" + r.filename);
    if (!image) {
      fmt::print(stderr, "{}\n", image.error().message);
      return 1;
    }
    Tile t{r.filename, r.label, r.group, std::move(*image), {}, {}, {}};
    const double t0 = ThreadCpuMs();
    t.hand = extractor.ExtractImageFeatures(t.image).value();
    hand_ms.push_back(ThreadCpuMs() - t0);
    for (int a = 0; a < o.augment; ++a) {
      t.augmented.push_back(Augment(t.image, tiles.size(), a));
      t.augmented_hand.push_back(extractor.ExtractImageFeatures(t.augmented.back()).value());
    }
    tiles.push_back(std::move(t));
  }
  std::vector<std::string> labels, groups;
  for (const Tile& t : tiles) {
    labels.push_back(t.label);
    groups.push_back(t.group);
  }
  fmt::print(
      "HiRISE tiles: {} from {} observations; outer grouped {}-fold by source_observation x {} "
      "seeds, inner grouped {}-fold; {} augmented copies a training tile; streak withheld\n",
      tiles.size(), std::set<std::string>(groups.begin(), groups.end()).size(), o.folds, o.seeds,
      o.inner_folds, o.augment);
  fmt::print("tile model: {}\n", o.model.Describe());
  fmt::print("hand-made features: {:.1f} s CPU for {} tiles and their copies\n",
             ProcessCpuSeconds() - cpu0, tiles.size());

  const std::vector<double> fractions =
      o.curve ? std::vector<double>{0.25, 0.5, 0.75, 1.0} : std::vector<double>{1.0};
  std::map<double, std::vector<double>> curve_bal, curve_auc;
  std::vector<double> bal_seeds, auc_seeds;
  std::map<std::string, std::vector<double>> cand_bal, cand_auc;
  std::map<std::string, int> chosen_config, chosen_novelty;
  for (int seed = 1; seed <= o.seeds; ++seed) {
    const std::vector<int> fold = GroupedFolds(labels, groups, o.folds, seed);
    std::map<double, OuterResult> pooled;
    for (int f = 0; f < o.folds; ++f) {
      std::vector<std::size_t> train_all, test;
      for (std::size_t i = 0; i < tiles.size(); ++i) {
        if (fold[i] == f) {
          test.push_back(i);
        } else if (tiles[i].label != kNovelClass) {
          train_all.push_back(i);
        }
      }
      // The learning curve keeps a fraction of the training OBSERVATIONS (seeded).
      std::vector<std::string> train_groups;
      for (const std::size_t i : train_all) train_groups.push_back(tiles[i].group);
      std::sort(train_groups.begin(), train_groups.end());
      train_groups.erase(std::unique(train_groups.begin(), train_groups.end()), train_groups.end());
      std::vector<std::pair<std::uint64_t, std::string>> order;
      for (const std::string& g : train_groups) {
        order.push_back({Mix64(std::hash<std::string>{}(g) ^ static_cast<std::uint64_t>(seed)), g});
      }
      std::sort(order.begin(), order.end());
      Choice choice;
      for (auto fi = fractions.rbegin(); fi != fractions.rend(); ++fi) {
        const double frac = *fi;
        std::set<std::string> keep;
        for (std::size_t g = 0; g < order.size(); ++g) {
          if (static_cast<double>(g) < frac * static_cast<double>(order.size()) + 1e-9) {
            keep.insert(order[g].second);
          }
        }
        std::vector<std::size_t> train;
        std::vector<Image> train_images;
        for (const std::size_t i : train_all) {
          if (keep.count(tiles[i].group)) {
            train.push_back(i);
            train_images.push_back(tiles[i].image);
          }
        }
        const TileModel model =
            TileModel::Train(train_images, o.model, static_cast<std::uint64_t>(seed * 1000 + f))
                .value();
        const FoldFeatures ff = Featurise(tiles, train, model);
        if (frac == 1.0) {
          choice =
              ChooseOnInnerFolds(tiles, ff, train, o, static_cast<std::uint64_t>(seed), groups);
          ++chosen_config[choice.config.Name()];
          ++chosen_novelty[choice.novelty.Name()];
          std::string inner;
          for (const auto& [k, v] : choice.inner_accuracy) inner += fmt::format(" {} {:.3f}", k, v);
          fmt::print("seed {} fold {}: inner balanced accuracy{} -> {}\n", seed, f, inner,
                     choice.config.Name());
          inner.clear();
          for (const auto& [k, v] : choice.inner_novelty) inner += fmt::format(" {} {:.3f}", k, v);
          fmt::print("seed {} fold {}: inner novelty AUROC (each class left out){} -> {}\n", seed,
                     f, inner, choice.novelty.Name());
        }
        OuterResult r;
        const SignatureSet set = Learn(tiles, ff, train, choice.config, o.max_iterations).value();
        std::vector<std::size_t> known_test;
        for (const std::size_t i : test) {
          r.novel.push_back(tiles[i].label == kNovelClass);
          if (tiles[i].label == kNovelClass) continue;
          known_test.push_back(i);
          r.truth.push_back(tiles[i].label);
          r.pred.push_back(Predict(set, ff.full[i]));
        }
        r.novelty = NoveltyScores(choice.novelty, ff, train, test, groups);
        if (frac == 1.0) {
          // Every candidate on the outer fold: the comparison (not used for any choice).
          for (const Space s : kSpaces) {
            for (const double l1 : o.l1s) {
              const Config c{s, l1};
              if (c.Name() == choice.config.Name()) {
                r.candidate_pred[c.Name()] = r.pred;
                continue;
              }
              const SignatureSet cs = Learn(tiles, ff, train, c, o.max_iterations).value();
              for (const std::size_t i : known_test) {
                r.candidate_pred[c.Name()].push_back(Predict(cs, ff.full[i]));
              }
            }
          }
          for (const NoveltyMethod& m : NoveltyMethods()) {
            r.candidate_novelty[m.Name()] = NoveltyScores(m, ff, train, test, groups);
          }
        }
        Append(pooled[frac], r);
      }
    }
    for (const double frac : fractions) {
      const OuterResult& r = pooled[frac];
      curve_bal[frac].push_back(BalancedAccuracy(r.truth, r.pred));
      curve_auc[frac].push_back(Auroc(r.novelty, r.novel));
    }
    const OuterResult& full = pooled[1.0];
    bal_seeds.push_back(BalancedAccuracy(full.truth, full.pred));
    auc_seeds.push_back(Auroc(full.novelty, full.novel));
    for (const auto& [k, v] : full.candidate_pred)
      cand_bal[k].push_back(BalancedAccuracy(full.truth, v));
    for (const auto& [k, v] : full.candidate_novelty) cand_auc[k].push_back(Auroc(v, full.novel));
    fmt::print("seed {}: outer balanced accuracy {:.3f}, streak novelty AUROC {:.3f}\n", seed,
               bal_seeds.back(), auc_seeds.back());
  }
  const double eval_cpu_s = ProcessCpuSeconds() - cpu0;

  fmt::print(
      "\ncomparison on the outer folds (every candidate, pooled, mean over seeds; chosen "
      "by the inner folds: count of outer folds)\n");
  for (const auto& [k, v] : cand_bal) {
    fmt::print("  signatures {:<20} balanced accuracy {:.3f}   chosen {}\n", k, Mean(v),
               chosen_config[k]);
  }
  for (const auto& [k, v] : cand_auc) {
    fmt::print("  novelty {:<20} streak AUROC {:.3f}   chosen {}\n", k, Mean(v), chosen_novelty[k]);
  }
  if (o.curve) {
    fmt::print(
        "\nlearning curve (fraction of the outer training observations; config chosen at "
        "1.0 by the inner folds):\n");
    for (const double frac : fractions) {
      fmt::print("  {:.2f}: balanced accuracy {:.3f}, streak novelty AUROC {:.3f}\n", frac,
                 Mean(curve_bal[frac]), Mean(curve_auc[frac]));
    }
  }

  // Cost of the shipped path on one core: embedding a tile, and the model file's size.
  std::vector<Image> all_images;
  for (const Tile& t : tiles) all_images.push_back(t.image);
  const double train_cpu0 = ProcessCpuSeconds();
  const TileModel shipped = TileModel::Train(all_images, o.model, 1).value();
  const double train_cpu_s = ProcessCpuSeconds() - train_cpu0;
  std::vector<double> embed_ms;
  for (int rep = 0; rep < 2; ++rep) {
    for (std::size_t i = 0; i < 64 && i < tiles.size(); ++i) {
      const double t0 = ThreadCpuMs();
      const std::vector<double> e = shipped.Embed(tiles[i].image).value();
      embed_ms.push_back(ThreadCpuMs() - t0);
    }
  }
  const std::string text = shipped.ToText(
      {fmt::format("made by: {}", command),
       fmt::format("data: {} ({} tiles, every class; HiRISE v1, DOI 10.5281/zenodo.1048301)",
                   "../shared/data/hirise/labels.csv", tiles.size()),
       "seed: 1; options: " + o.model.Describe()});

  fmt::print("\n== analysis_hirise (nested grouped {}-fold, streak withheld) ==\n", o.folds);
  const double bal = Mean(bal_seeds), auc = Mean(auc_seeds);
  fmt::print(
      "balanced accuracy (other, crater, dark_dune, bright_dune, edge): {:.3f}  target >= "
      "{:.2f}  {}\n",
      bal, kTargetBalancedAccuracy, Verdict(bal >= kTargetBalancedAccuracy));
  fmt::print("streak novelty AUROC: {:.3f}  target >= {:.2f}  {}\n", auc, kTargetNoveltyAuroc,
             Verdict(auc >= kTargetNoveltyAuroc));
  fmt::print(
      "tile model embedding per 227x227 tile, one core (thread CPU time), median: {:.2f} ms  "
      "target <= {:.0f} "
      "ms  {}  (hand-made features {:.2f} ms)\n",
      Median(embed_ms), kTargetEmbedMs, Verdict(Median(embed_ms) <= kTargetEmbedMs),
      Median(hand_ms));
  fmt::print("tile model file: {} bytes  target <= {:.0f} MB  {}\n", text.size(),
             kTargetModelBytes / 1e6,
             Verdict(static_cast<double>(text.size()) <= kTargetModelBytes));
  fmt::print(
      "training the shipped model: {:.1f} s CPU; the whole evaluation {:.1f} min CPU  "
      "target <= {:.0f} min  {}\n",
      train_cpu_s, eval_cpu_s / 60, kTargetTrainingMinutes,
      Verdict(eval_cpu_s / 60 <= kTargetTrainingMinutes));

  if (!write_model.empty()) {
    std::ofstream out(write_model, std::ios::binary);
    out << text;
    if (!out) {
      fmt::print(stderr, "{}: cannot write\n", write_model);
      return 1;
    }
    fmt::print("wrote {}\n", write_model);
  }
  return 0;
}
