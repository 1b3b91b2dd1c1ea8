// Science analysis on the HiRISE landmark tiles (../shared/data/hirise): signatures learned from
// the tiles of some observations and tested on the tiles of OTHER observations (grouped k-fold by
// source_observation), novelty of the streak class when it is left out of the signatures, and the
// per-tile cost of features + matching + novelty on one core.
//
//   build/bench/analysis_hirise [--data DIR] [--folds K] [--seeds N] [--l1 X] [--l2 X]
//                        [--dump features.csv]
// (--l1/--l2: SignatureLearningOptions penalties; defaults are the library's)
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/perception/feature_extraction.hpp"
#include "aeroasis/vehicle/image_io.hpp"

using namespace aeroasis;

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (const double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

const char* const kClasses[] = {"other", "crater", "dark_dune", "bright_dune", "edge"};
constexpr const char* kNovelClass = "streak";

}  // namespace

int main(int argc, char** argv) {
  std::string dir = std::string(AEROASIS_SHARED_DATA_DIR) + "/hirise";
  int folds = 5, seeds = 3;
  std::string dump_path;
  SignatureLearningOptions learning;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--l1") learning.l1_penalty = std::atof(argv[i + 1]);
    if (a == "--l2") learning.l2_penalty = std::atof(argv[i + 1]);
    if (a == "--data") dir = argv[i + 1];
    if (a == "--folds") folds = std::atoi(argv[i + 1]);
    if (a == "--seeds") seeds = std::atoi(argv[i + 1]);
    if (a == "--dump") dump_path = argv[i + 1];
  }
  auto rows = ReadLabelsCsv(dir + "/labels.csv");
  if (!rows) {
    fmt::print(stderr, "{}\n", rows.error().message);
    return 1;
  }
  auto extractor = FeatureExtractor::Create().value();
  std::vector<LabelledExample> all;
  std::vector<double> feature_ms;
  std::vector<Image> images;
  for (const LabelRow& r : *rows) {
    auto image = ReadImageFile(dir + "/images/" + r.filename);
    if (!image) {
      fmt::print(stderr, "skipped: {}\n", image.error().message);
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto f = extractor.ExtractImageFeatures(*image);
    feature_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (!f) {
      fmt::print(stderr, "skipped {}: {}\n", r.filename, f.error().message);
      continue;
    }
    all.push_back(LabelledExample{r.label, r.group, std::move(*f)});
    if (images.size() < 64) images.push_back(std::move(*image));
  }
  if (!dump_path.empty()) {
    // For studying the features outside: label, group, then the features by name.
    std::FILE* out = std::fopen(dump_path.c_str(), "w");
    if (out == nullptr) {
      fmt::print(stderr, "{}: cannot write\n", dump_path);
      return 1;
    }
    fmt::print(out, "label,group");
    for (const std::string& name : FeatureNames(1)) fmt::print(out, ",{}", name);
    fmt::print(out, "\n");
    for (const LabelledExample& e : all) {
      fmt::print(out, "{},{}", e.label, e.group);
      for (const double v : e.features) fmt::print(out, ",{:.9g}", v);
      fmt::print(out, "\n");
    }
    std::fclose(out);
  }
  std::set<std::string> groups;
  for (const LabelledExample& e : all) groups.insert(e.group);
  fmt::print(
      "HiRISE tiles: {} from {} observations; grouped {}-fold by source_observation, {} "
      "split seeds\n",
      all.size(), groups.size(), folds, seeds);

  std::vector<std::string> labels, group_of;
  for (const LabelledExample& e : all) {
    labels.push_back(e.label);
    group_of.push_back(e.group);
  }
  std::vector<double> bal_pooled, bal_fold_mean, auroc_pooled, auroc_fold_mean, auroc_recon,
      auroc_match, auroc_nn;
  std::map<std::string, std::map<std::string, int>> confusion;  // over all seeds
  for (int seed = 1; seed <= seeds; ++seed) {
    const std::vector<int> fold = GroupedFolds(labels, group_of, folds, seed);
    std::vector<std::string> truth, pred;
    std::vector<double> novelty, recon, match, nn;
    std::vector<bool> novel;
    std::vector<double> fold_bal, fold_auroc;
    for (int f = 0; f < folds; ++f) {
      std::vector<LabelledExample> train;
      for (std::size_t i = 0; i < all.size(); ++i) {
        if (fold[i] != f && all[i].label != kNovelClass) train.push_back(all[i]);
      }
      auto set = LearnSignatures(train, 1, learning);
      if (!set) {
        fmt::print(stderr, "fold {}: {}\n", f, set.error().message);
        return 1;
      }
      AnalyzerOptions options;
      options.observe_after_scoring = false;
      auto analyzer = ImageAnalyzer::Create(*set, options).value();
      for (const LabelledExample& e : train) analyzer.Observe(e.features);
      // Nearest-neighbour baseline: standardised distance to the closest training tile.
      const std::size_t nf = all[0].features.size();
      std::vector<double> mu(nf, 0), sd(nf, 0);
      for (const LabelledExample& e : train) {
        for (std::size_t j = 0; j < nf; ++j) mu[j] += e.features[j] / double(train.size());
      }
      for (const LabelledExample& e : train) {
        for (std::size_t j = 0; j < nf; ++j) {
          sd[j] += (e.features[j] - mu[j]) * (e.features[j] - mu[j]) / double(train.size());
        }
      }
      for (double& s : sd) s = s > 1e-18 ? std::sqrt(s) : 0.0;
      std::vector<std::string> ft, fp;
      std::vector<double> fn;
      std::vector<bool> fnov;
      for (std::size_t i = 0; i < all.size(); ++i) {
        if (fold[i] != f) continue;
        const ImageAnalysis a = analyzer.AnalyzeFeatures(all[i].features, 1);
        const bool is_novel = all[i].label == kNovelClass;
        if (!is_novel) {
          const std::string p = set->signatures[static_cast<std::size_t>(a.matches.best)].name;
          ft.push_back(all[i].label);
          fp.push_back(p);
          ++confusion[all[i].label][p];
        }
        double best = 1e300;
        for (const LabelledExample& e : train) {
          double d = 0;
          for (std::size_t j = 0; j < nf; ++j) {
            if (sd[j] == 0) continue;
            const double z = (all[i].features[j] - e.features[j]) / sd[j];
            d += z * z;
          }
          best = std::min(best, d);
        }
        fn.push_back(a.novelty);
        fnov.push_back(is_novel);
        recon.push_back(a.novelty_detail.score);
        match.push_back(1.0 - a.best_science_score);
        nn.push_back(best);
      }
      fold_bal.push_back(BalancedAccuracy(ft, fp));
      fold_auroc.push_back(Auroc(fn, fnov));
      truth.insert(truth.end(), ft.begin(), ft.end());
      pred.insert(pred.end(), fp.begin(), fp.end());
      novelty.insert(novelty.end(), fn.begin(), fn.end());
      novel.insert(novel.end(), fnov.begin(), fnov.end());
    }
    const double pooled = BalancedAccuracy(truth, pred);
    const double auc = Auroc(novelty, novel);
    bal_pooled.push_back(pooled);
    bal_fold_mean.push_back(Mean(fold_bal));
    auroc_pooled.push_back(auc);
    auroc_fold_mean.push_back(Mean(fold_auroc));
    auroc_recon.push_back(Auroc(recon, novel));
    auroc_match.push_back(Auroc(match, novel));
    auroc_nn.push_back(Auroc(nn, novel));
    std::string per_fold, per_fold_auc;
    for (const double b : fold_bal) per_fold += fmt::format(" {:.3f}", b);
    for (const double b : fold_auroc) per_fold_auc += fmt::format(" {:.3f}", b);
    fmt::print("seed {}: balanced accuracy per fold{} | fold mean {:.3f} | pooled {:.3f}\n", seed,
               per_fold, Mean(fold_bal), pooled);
    fmt::print(
        "seed {}: streak novelty AUROC per fold{} | fold mean {:.3f} | pooled {:.3f} "
        "(reconstruction only {:.3f}, no-match only {:.3f}, nearest-neighbour {:.3f})\n",
        seed, per_fold_auc, Mean(fold_auroc), auc, auroc_recon.back(), auroc_match.back(),
        auroc_nn.back());
  }
  fmt::print("\nconfusion over all seeds (rows truth, columns predicted):\n{:>12}", "");
  for (const char* c : kClasses) fmt::print(" {:>11}", c);
  fmt::print("  recall\n");
  for (const char* t : kClasses) {
    int total = 0;
    for (const char* c : kClasses) total += confusion[t][c];
    fmt::print("{:>12}", t);
    for (const char* c : kClasses) fmt::print(" {:>11}", confusion[t][c]);
    fmt::print("  {:.3f}\n", total > 0 ? double(confusion[t][t]) / total : 0.0);
  }

  // Cost per tile on one core: features + matching + novelty, with the signatures of all
  // non-streak tiles.
  std::vector<LabelledExample> train;
  for (const LabelledExample& e : all) {
    if (e.label != kNovelClass) train.push_back(e);
  }
  const SignatureSet set = LearnSignatures(train, 1, learning).value();
  AnalyzerOptions options;
  options.observe_after_scoring = false;
  auto analyzer = ImageAnalyzer::Create(set, options).value();
  for (const LabelledExample& e : train) analyzer.Observe(e.features);
  std::vector<double> total_ms, match_ms;
  for (int rep = 0; rep < 3; ++rep) {
    for (const Image& image : images) {
      const auto t0 = std::chrono::steady_clock::now();
      auto f = extractor.ExtractImageFeatures(image).value();
      const auto t1 = std::chrono::steady_clock::now();
      const ImageAnalysis a = analyzer.AnalyzeFeatures(std::move(f), 1);
      const auto t2 = std::chrono::steady_clock::now();
      (void)a;
      total_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t0).count());
      match_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    }
  }
  std::size_t used = 0;
  for (const Signature& s : set.signatures) used += s.features.size();

  fmt::print(
      "\n== analysis_hirise (targets: balanced accuracy >= 0.80, streak AUROC >= 0.90, "
      "<= 5 ms/tile) ==\n");
  fmt::print(
      "balanced accuracy (other, crater, dark_dune, bright_dune, edge): pooled mean {:.3f} "
      "over {} seeds, per-fold mean {:.3f}\n",
      Mean(bal_pooled), seeds, Mean(bal_fold_mean));
  fmt::print(
      "streak novelty AUROC: pooled mean {:.3f}, per-fold mean {:.3f}; reconstruction only "
      "{:.3f}, no-match only {:.3f}; nearest-neighbour baseline {:.3f}\n",
      Mean(auroc_pooled), Mean(auroc_fold_mean), Mean(auroc_recon), Mean(auroc_match),
      Mean(auroc_nn));
  fmt::print(
      "per tile (227x227, one core): features median {:.2f} ms (all {} tiles); features + "
      "matching + novelty median {:.2f} ms, of which matching + novelty {:.3f} ms\n",
      Median(feature_ms), feature_ms.size(), Median(total_ms), Median(match_ms));
  fmt::print("signatures learned on all non-streak tiles: {} signatures using {} feature terms\n",
             set.signatures.size(), used);
  return 0;
}
