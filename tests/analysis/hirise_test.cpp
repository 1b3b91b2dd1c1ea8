// Matching, novelty and bad data on real HiRISE landmark tiles (../shared/data/hirise), on a
// subset (at most kPerObservation tiles of each class from each observation) so the suite stays
// fast. Signatures are learned on the tiles of some observations and tested on OTHER observations
// (grouped 3-fold by source_observation); the thresholds sit a little under what this subset
// measures (bench/analysis_hirise reports the full figures).
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "aeroasis/analysis/evaluation.hpp"
#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "common/shared_data.hpp"

namespace aeroasis {
namespace {

constexpr int kPerObservation = 4;
constexpr int kFolds = 3;
constexpr double kBalancedAccuracyFloor = 0.45;  // measured 0.504 on this subset
constexpr double kStreakAurocFloor = 0.6;        // measured 0.666

struct Subset {
  std::vector<LabelledExample> examples;
};

const Subset& LoadSubset() {
  static const Subset subset = [] {
    Subset s;
    const std::string dir = testing::SharedDataPath("hirise");
    auto rows = ReadLabelsCsv(dir + "/labels.csv");
    EXPECT_TRUE(rows) << rows.error().message;
    if (!rows) return s;
    auto extractor = FeatureExtractor::Create().value();
    std::map<std::pair<std::string, std::string>, int> taken;
    for (const LabelRow& r : *rows) {
      if (++taken[{r.label, r.group}] > kPerObservation) continue;
      auto image = ReadImageFile(dir + "/images/" + r.filename);
      EXPECT_TRUE(image) << image.error().message;
      if (!image) continue;
      s.examples.push_back({r.label, r.group, extractor.ExtractImageFeatures(*image).value()});
    }
    return s;
  }();
  return subset;
}

struct CrossValidation {
  double balanced_accuracy = 0;
  double streak_auroc = 0;
  double edge_flagged = 0;   // share of edge tiles marked bad data
  double other_flagged = 0;  // share of the rest marked bad data
};

CrossValidation RunCrossValidation() {
  const std::vector<LabelledExample>& all = LoadSubset().examples;
  std::vector<std::string> labels, groups;
  for (const LabelledExample& e : all) {
    labels.push_back(e.label);
    groups.push_back(e.group);
  }
  const std::vector<int> fold = GroupedFolds(labels, groups, kFolds, 1);
  std::vector<std::string> truth, pred;
  std::vector<double> novelty;
  std::vector<bool> streak;
  int edges = 0, edges_bad = 0, rest = 0, rest_bad = 0;
  for (int f = 0; f < kFolds; ++f) {
    std::vector<LabelledExample> train;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (fold[i] != f && all[i].label != "streak") train.push_back(all[i]);
    }
    const SignatureSet set = LearnSignatures(train, 1).value();
    EXPECT_FALSE(set.Find("streak").has_value());
    AnalyzerOptions options;
    options.observe_after_scoring = false;
    auto analyzer = ImageAnalyzer::Create(set, options).value();
    for (const LabelledExample& e : train) analyzer.Observe(e.features);
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (fold[i] != f) continue;
      const ImageAnalysis a = analyzer.AnalyzeFeatures(all[i].features, 1);
      if (all[i].label != "streak") {
        truth.push_back(all[i].label);
        pred.push_back(set.signatures[static_cast<std::size_t>(a.matches.best)].name);
      }
      novelty.push_back(a.novelty);
      streak.push_back(all[i].label == "streak");
      if (all[i].label == "edge") {
        ++edges;
        edges_bad += a.bad_data;
      } else {
        ++rest;
        rest_bad += a.bad_data;
      }
    }
  }
  CrossValidation cv;
  cv.balanced_accuracy = BalancedAccuracy(truth, pred);
  cv.streak_auroc = Auroc(novelty, streak);
  cv.edge_flagged = edges > 0 ? double(edges_bad) / edges : 0;
  cv.other_flagged = rest > 0 ? double(rest_bad) / rest : 0;
  return cv;
}

TEST(HiriseAnalysis, SignaturesGeneraliseToOtherObservationsAndFlagEdgesAsBadData) {
  AEROASIS_REQUIRE_SHARED_DATA("hirise");
  const CrossValidation cv = RunCrossValidation();
  RecordProperty("balanced_accuracy", std::to_string(cv.balanced_accuracy));
  RecordProperty("streak_auroc", std::to_string(cv.streak_auroc));
  std::printf(
      "subset of %zu tiles: balanced accuracy %.3f, streak novelty AUROC %.3f, edge "
      "flagged %.3f, others flagged %.3f\n",
      LoadSubset().examples.size(), cv.balanced_accuracy, cv.streak_auroc, cv.edge_flagged,
      cv.other_flagged);
  // Five classes: chance is 0.2.
  EXPECT_GT(cv.balanced_accuracy, kBalancedAccuracyFloor);
  EXPECT_GT(cv.streak_auroc, kStreakAurocFloor);
  EXPECT_GT(cv.edge_flagged, 0.9);
  EXPECT_LT(cv.other_flagged, 0.15);
}

TEST(HiriseAnalysis, LearnedSignaturesAreReadableAndNameTheirFeatures) {
  AEROASIS_REQUIRE_SHARED_DATA("hirise");
  const SignatureSet set = LearnSignatures(LoadSubset().examples, 1).value();
  ASSERT_EQ(set.signatures.size(), 6u);  // other, crater, dark_dune, streak, bright_dune, edge
  const auto edge = set.Find("edge");
  ASSERT_TRUE(edge.has_value());
  EXPECT_TRUE(set.signatures[*edge].artefact);
  EXPECT_EQ(set.signatures[*edge].science_value, 0.0);
  for (const Signature& s : set.signatures) {
    EXPECT_FALSE(s.features.empty()) << s.name;
    EXPECT_LT(s.features.size(), 80u) << s.name << ": the L1 penalty should drop most features";
    if (s.name != "edge") {
      EXPECT_FALSE(s.artefact) << s.name;
    }
  }
  // The edge signature leans on the no-data fill.
  bool uses_fill = false;
  for (const SignatureFeature& f : set.signatures[*edge].features) {
    uses_fill |=
        (f.name == "nodata_fraction" || f.name == "valid_fraction" || f.name == "black_fraction") &&
        f.weight != 0;
  }
  EXPECT_TRUE(uses_fill);
  auto again = ParseSignatures(SignaturesToYaml(set), "hirise.yaml");
  ASSERT_TRUE(again) << again.error().message;
}

}  // namespace
}  // namespace aeroasis
