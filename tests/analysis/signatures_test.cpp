// Signature files: validation errors that name the file and the field, matching scores, the YAML
// round trip, and learning from labelled examples.
#include "aeroasis/analysis/signatures.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis {
namespace {

constexpr const char* kValid = R"(format_version: 1
feature_channels: 1
signatures:
  - name: dark_unit
    description: dark and smooth
    science_value: 0.8
    model:
      kind: logistic
      bias: 0.5
      features:
        - {name: grey_mean, center: 0.5, scale: 0.1, weight: -2.0}
        - {name: gradient_rms, center: 0.05, scale: 0.02, weight: -1.0}
      ranges:
        - {name: nodata_fraction, max: 0.2}
  - name: typical
    description: a hand-written Gaussian
    science_value: 0.3
    model:
      kind: gaussian
      features:
        - {name: grey_mean, center: 0.5, scale: 0.1}
)";

std::vector<double> Vector(double grey_mean, double gradient_rms, double nodata) {
  std::vector<double> v(FeatureNames(1).size(), 0.0);
  v[static_cast<std::size_t>(*FeatureIndex(1, "grey_mean"))] = grey_mean;
  v[static_cast<std::size_t>(*FeatureIndex(1, "gradient_rms"))] = gradient_rms;
  v[static_cast<std::size_t>(*FeatureIndex(1, "nodata_fraction"))] = nodata;
  return v;
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string ErrorOf(const std::string& text) {
  auto r = ParseSignatures(text, "sigs.yaml");
  EXPECT_FALSE(r.has_value());
  return r ? "" : r.error().message;
}

TEST(SignatureFile, ValidFileParsesWithResolvedFeatures) {
  auto set = ParseSignatures(kValid, "sigs.yaml");
  ASSERT_TRUE(set) << set.error().message;
  ASSERT_EQ(set->signatures.size(), 2u);
  const Signature& s = set->signatures[0];
  EXPECT_EQ(s.name, "dark_unit");
  EXPECT_EQ(s.kind, SignatureModelKind::kLogistic);
  EXPECT_EQ(s.features[1].index, *FeatureIndex(1, "gradient_rms"));
  ASSERT_EQ(s.ranges.size(), 1u);
  EXPECT_FALSE(s.ranges[0].min.has_value());
  EXPECT_DOUBLE_EQ(*s.ranges[0].max, 0.2);
  EXPECT_EQ(set->signatures[1].kind, SignatureModelKind::kGaussian);
  EXPECT_EQ(set->Find("typical"), 1u);
}

TEST(SignatureFile, MissingFieldIsNamedWithFileAndPath) {
  const std::string e = ErrorOf(Replace(kValid, "    science_value: 0.8\n", ""));
  EXPECT_NE(e.find("sigs.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("signatures[0].science_value"), std::string::npos) << e;
  EXPECT_NE(e.find("required"), std::string::npos) << e;
}

TEST(SignatureFile, UnknownFeatureNameIsNamed) {
  const std::string e = ErrorOf(Replace(kValid, "name: gradient_rms", "name: gradient_rsm"));
  EXPECT_NE(e.find("sigs.yaml: signatures[0].model.features[1].name"), std::string::npos) << e;
  EXPECT_NE(e.find("gradient_rsm"), std::string::npos) << e;
}

TEST(SignatureFile, ValueOutOfRangeIsNamed) {
  const std::string e = ErrorOf(Replace(kValid, "science_value: 0.3", "science_value: 1.5"));
  EXPECT_NE(e.find("signatures[1].science_value"), std::string::npos) << e;
  EXPECT_NE(e.find("1.5"), std::string::npos) << e;
  const std::string scale = ErrorOf(Replace(kValid, "scale: 0.02", "scale: 0"));
  EXPECT_NE(scale.find("signatures[0].model.features[1].scale"), std::string::npos) << scale;
}

TEST(SignatureFile, OtherMistakesAreRejected) {
  // A misspelt field, a duplicate name, an unknown model kind, a range with neither bound, a
  // range feature that does not exist, a Gaussian weight.
  EXPECT_NE(ErrorOf(Replace(kValid, "    science_value: 0.8\n",
                            "    science_value: 0.8\n    colour: red\n"))
                .find("sigs.yaml: signatures[0].colour: unknown field"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kValid, "name: typical", "name: dark_unit")).find("signatures[1].name"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kValid, "kind: gaussian", "kind: svm")).find("model.kind"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kValid, "{name: nodata_fraction, max: 0.2}", "{name: nodata_fraction}"))
                .find("ranges[0]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kValid, "{name: nodata_fraction,", "{name: no_such_thing,"))
                .find("ranges[0].name"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kValid, "{name: grey_mean, center: 0.5, scale: 0.1}\n",
                            "{name: grey_mean, center: 0.5, scale: 0.1, weight: 3}\n"))
                .find("signatures[1].model.features[0].weight"),
            std::string::npos);
  EXPECT_NE(ErrorOf("format_version: 2\nsignatures: []\n").find("format_version"),
            std::string::npos);
  EXPECT_FALSE(LoadSignatures("/nonexistent/sigs.yaml").has_value());
}

TEST(SignatureMatching, ScoresAreInUnitIntervalAndFollowTheModel) {
  const SignatureSet set = ParseSignatures(kValid, "sigs.yaml").value();
  const Signature& dark = set.signatures[0];
  const double dark_smooth = MatchScore(dark, Vector(0.3, 0.03, 0.0));
  const double bright_rough = MatchScore(dark, Vector(0.7, 0.09, 0.0));
  EXPECT_GT(dark_smooth, 0.9);
  EXPECT_LT(bright_rough, 0.1);
  // sigmoid(0.5 + 2*2 + 1*1) by hand.
  EXPECT_NEAR(dark_smooth, 1.0 / (1.0 + std::exp(-5.5)), 1e-12);
  // Outside a range: 0 whatever the model says.
  EXPECT_EQ(MatchScore(dark, Vector(0.3, 0.03, 0.5)), 0.0);
  // Gaussian: 1 at the center, exp(-0.5) one scale away.
  EXPECT_NEAR(MatchScore(set.signatures[1], Vector(0.5, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(MatchScore(set.signatures[1], Vector(0.6, 0, 0)), std::exp(-0.5), 1e-9);
  // Wild values are clipped, so scores stay in [0, 1] and finite.
  for (const double x : {-1e9, 1e9}) {
    const SignatureMatches m = MatchAll(set, Vector(x, x, 0));
    for (const double s : m.scores) {
      EXPECT_GE(s, 0.0);
      EXPECT_LE(s, 1.0);
    }
  }
  const SignatureMatches m = MatchAll(set, Vector(0.3, 0.03, 0.0));
  EXPECT_EQ(m.best, 0);
  EXPECT_DOUBLE_EQ(m.best_score, dark_smooth);
}

TEST(SignatureFile, YamlRoundTripKeepsEveryScore) {
  const SignatureSet set = ParseSignatures(kValid, "sigs.yaml").value();
  auto again = ParseSignatures(SignaturesToYaml(set), "again.yaml");
  ASSERT_TRUE(again) << again.error().message;
  ASSERT_EQ(again->signatures.size(), set.signatures.size());
  for (const std::vector<double>& v : {Vector(0.3, 0.03, 0.0), Vector(0.55, 0.06, 0.1)}) {
    const SignatureMatches a = MatchAll(set, v), b = MatchAll(*again, v);
    for (std::size_t i = 0; i < a.scores.size(); ++i) EXPECT_NEAR(a.scores[i], b.scores[i], 1e-9);
  }
}

TEST(SignatureLearning, SeparatesClassesAndKeepsTheFeaturesThatMatter) {
  // Three classes that differ only in grey_mean and gradient_rms; every other feature is noise.
  Rng rng(7);
  const std::size_t nf = FeatureNames(1).size();
  std::vector<LabelledExample> examples;
  const struct {
    const char* label;
    double mean, grad;
  } classes[] = {{"dark", 0.2, 0.05}, {"bright", 0.8, 0.05}, {"rough", 0.5, 0.2}};
  for (int i = 0; i < 40; ++i) {
    for (const auto& c : classes) {
      std::vector<double> v(nf);
      for (double& x : v) x = rng.Normal(0.0, 1.0);
      v[static_cast<std::size_t>(*FeatureIndex(1, "grey_mean"))] = c.mean + rng.Normal(0, 0.05);
      v[static_cast<std::size_t>(*FeatureIndex(1, "gradient_rms"))] = c.grad + rng.Normal(0, 0.02);
      v[static_cast<std::size_t>(*FeatureIndex(1, "nodata_fraction"))] = 0.0;
      examples.push_back({c.label, "", v});
    }
  }
  auto set = LearnSignatures(examples, 1);
  ASSERT_TRUE(set) << set.error().message;
  ASSERT_EQ(set->signatures.size(), 3u);
  int correct = 0;
  for (const LabelledExample& e : examples) {
    const SignatureMatches m = MatchAll(*set, e.features);
    correct += set->signatures[static_cast<std::size_t>(m.best)].name == e.label;
  }
  EXPECT_GT(correct, 115);  // of 120
  for (const Signature& s : set->signatures) {
    EXPECT_FALSE(s.artefact);
    // The strongest feature is one of the two informative ones; the L1 penalty drops most noise.
    EXPECT_TRUE(s.features[0].name == "grey_mean" || s.features[0].name == "gradient_rms")
        << s.name << ": " << s.features[0].name;
    EXPECT_LT(s.features.size(), 30u) << s.name;
  }
  // The learned file is valid and means the same after a round trip.
  auto again = ParseSignatures(SignaturesToYaml(*set), "learned.yaml");
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_NEAR(MatchAll(*again, examples[0].features).best_score,
              MatchAll(*set, examples[0].features).best_score, 1e-7);
  // One label is not enough.
  examples.resize(40 * 3);
  std::vector<LabelledExample> one(examples.begin(), examples.begin() + 1);
  EXPECT_FALSE(LearnSignatures(one, 1).has_value());
}

}  // namespace
}  // namespace aeroasis
