// The learned tile model: reproducible training, the model file's round trip and validation, the
// invariances the embedding promises, the label-preserving transforms, and signatures that name
// its outputs.
#include "aeroasis/analysis/tile_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/analysis/image_analyzer.hpp"
#include "aeroasis/analysis/signatures.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis {
namespace {

// Grey stripes of a period and orientation with noise: a stand-in for a dune field.
Image Stripes(int side, double angle_rad, double period_px, std::uint64_t seed) {
  Rng rng(seed);
  Image im{side, side, 1, std::vector<std::uint8_t>(static_cast<std::size_t>(side) * side)};
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) {
      const double t = (x * std::cos(angle_rad) + y * std::sin(angle_rad)) * 2 * M_PI / period_px;
      const double v = 128 + 50 * std::sin(t) + rng.Normal(0, 6);
      im.pixels[static_cast<std::size_t>(y) * side + x] =
          static_cast<std::uint8_t>(std::clamp(v, 1.0, 255.0));
    }
  }
  return im;
}

// Bright round spots on a mid-grey ground.
Image Spots(int side, std::uint64_t seed) {
  Rng rng(seed);
  Image im{side, side, 1, std::vector<std::uint8_t>(static_cast<std::size_t>(side) * side, 100)};
  for (int s = 0; s < 12; ++s) {
    const double cx = rng.Uniform(0, side), cy = rng.Uniform(0, side), r = rng.Uniform(2, 5);
    for (int y = 0; y < side; ++y) {
      for (int x = 0; x < side; ++x) {
        if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r) {
          im.pixels[static_cast<std::size_t>(y) * side + x] = 200;
        }
      }
    }
  }
  return im;
}

TileModelOptions SmallOptions() {
  TileModelOptions o;
  o.working_side_px = 48;
  o.filters = 8;
  o.training_patches = 4000;
  o.kmeans_iterations = 8;
  return o;
}

std::vector<Image> TrainingImages() {
  std::vector<Image> images;
  for (int i = 0; i < 6; ++i) {
    images.push_back(Stripes(64, 0.5 * i, 6 + i, 10 + static_cast<std::uint64_t>(i)));
    images.push_back(Spots(64, 20 + static_cast<std::uint64_t>(i)));
  }
  return images;
}

double Distance(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s);
}

TEST(TileModel, TrainingIsReproducibleFromItsSeed) {
  const auto a = TileModel::Train(TrainingImages(), SmallOptions(), 5);
  const auto b = TileModel::Train(TrainingImages(), SmallOptions(), 5);
  const auto c = TileModel::Train(TrainingImages(), SmallOptions(), 6);
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(a->ToText({}), b->ToText({}));
  EXPECT_NE(a->ToText({}), c->ToText({}));
  EXPECT_EQ(a->dimension(), 2 * 8 * 4);
  EXPECT_EQ(a->OutputNames().size(), 64u);
  EXPECT_EQ(a->OutputNames()[0], "learned_s0_f00_on_centre");
  EXPECT_EQ(a->OutputIndex("learned_s1_f07_off_ring"), 63);
}

TEST(TileModel, FileRoundTripGivesTheSameEmbedding) {
  const TileModel model = TileModel::Train(TrainingImages(), SmallOptions(), 1).value();
  const std::string text = model.ToText({"made by a test"});
  EXPECT_NE(text.find("# made by a test"), std::string::npos);
  const auto parsed = TileModel::Parse(text, "test.txt");
  ASSERT_TRUE(parsed) << parsed.error().message;
  const Image tile = Stripes(80, 1.0, 9, 99);
  const std::vector<double> e1 = model.Embed(tile).value(), e2 = parsed->Embed(tile).value();
  ASSERT_EQ(e1.size(), e2.size());
  for (std::size_t i = 0; i < e1.size(); ++i) EXPECT_NEAR(e1[i], e2[i], 1e-5) << i;
}

TEST(TileModel, EmbeddingSeparatesTexturesAndIgnoresBrightnessAndContrast) {
  const TileModel model = TileModel::Train(TrainingImages(), SmallOptions(), 1).value();
  const Image stripes = Stripes(96, 0.3, 8, 7);
  const std::vector<double> e = model.Embed(stripes).value();
  const std::vector<double> brighter =
      model.Embed(AdjustBrightnessContrast(stripes, 12, 1.15)).value();
  const std::vector<double> spots = model.Embed(Spots(96, 8)).value();
  for (const double v : e) EXPECT_TRUE(std::isfinite(v));
  // Patches are contrast-normalised: a brightness/contrast change barely moves the embedding,
  // another texture moves it far.
  EXPECT_LT(Distance(e, brighter), 0.1 * Distance(e, spots));
}

TEST(TileModel, ParseRejectsAMalformedFileNamingTheField) {
  const std::string text = TileModel::Train(TrainingImages(), SmallOptions(), 1)->ToText({});
  auto without = [&](const std::string& key) {
    const auto at = text.find("\n" + key + ":");
    const auto end = text.find('\n', at + 1);
    return text.substr(0, at) + text.substr(end);
  };
  auto missing = TileModel::Parse(without("filter_03"), "m.txt");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("m.txt: filter_03: missing"), std::string::npos)
      << missing.error().message;
  std::string bad = text;
  bad.replace(bad.find("threshold: "), 11, "threshold: x");
  auto not_number = TileModel::Parse(bad, "m.txt");
  ASSERT_FALSE(not_number);
  EXPECT_NE(not_number.error().message.find("threshold"), std::string::npos);
  auto unknown = TileModel::Parse(text + "colour: 3\n", "m.txt");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("colour: unknown field"), std::string::npos)
      << unknown.error().message;
  auto out_of_range = TileModel::Parse(text.substr(0, text.find("filters: ")) + "filters: 1000" +
                                           text.substr(text.find('\n', text.find("filters: "))),
                                       "m.txt");
  ASSERT_FALSE(out_of_range);
  EXPECT_NE(out_of_range.error().message.find("filters"), std::string::npos);
}

TEST(TileModel, RefusesAnImageTooSmallForItsCoarsestScale) {
  const TileModel model = TileModel::Train(TrainingImages(), SmallOptions(), 1).value();
  Image thin{200, 4, 1, std::vector<std::uint8_t>(800, 90)};
  EXPECT_FALSE(model.Embed(thin));
  EXPECT_FALSE(model.Embed(Image{}));
}

TEST(TileModel, TheShippedHiriseModelLoadsByName) {
  const auto model = LoadTileModel("hirise-tiles");
  ASSERT_TRUE(model) << model.error().message;
  const std::vector<std::string> names = EmbeddedTileModelNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "hirise-tiles"), names.end());
  const std::vector<double> e = model->Embed(Stripes(227, 0.7, 10, 3)).value();
  EXPECT_EQ(static_cast<int>(e.size()), model->dimension());
  const auto unknown = LoadTileModel("no-such-model");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("hirise-tiles"), std::string::npos);
}

std::vector<int> Pixels(const Image& im) { return {im.pixels.begin(), im.pixels.end()}; }

TEST(DihedralTransform, KnownAnswersOnAThreeByTwoImage) {
  const Image im{3, 2, 1, {1, 2, 3, 4, 5, 6}};  // rows: 1 2 3 / 4 5 6
  const Image cw = DihedralTransform(im, 1);
  EXPECT_EQ(cw.width, 2);
  EXPECT_EQ(cw.height, 3);
  EXPECT_EQ(Pixels(cw), (std::vector<int>{4, 1, 5, 2, 6, 3}));
  EXPECT_EQ(Pixels(DihedralTransform(im, 2)), (std::vector<int>{6, 5, 4, 3, 2, 1}));
  EXPECT_EQ(Pixels(DihedralTransform(im, 4)), (std::vector<int>{3, 2, 1, 6, 5, 4}));
  std::set<std::vector<int>> distinct;
  for (int w = 0; w < 8; ++w) {
    const Image t = DihedralTransform(im, w);
    std::vector<int> key = Pixels(t);
    key.push_back(t.width);
    distinct.insert(key);
  }
  EXPECT_EQ(distinct.size(), 8u);  // the eight symmetries of a rectangle's pixel grid are distinct
}

TEST(AdjustBrightnessContrast, KeepsNoDataFillAndClamps) {
  const Image im{4, 1, 1, {0, 100, 200, 250}};
  const Image out = AdjustBrightnessContrast(im, 10, 1.5);
  EXPECT_EQ(out.pixels[0], 0);    // fill stays fill
  EXPECT_EQ(out.pixels[1], 96);   // 1.5 * (100 - 127.5) + 127.5 + 10 = 96.25
  EXPECT_EQ(out.pixels[3], 255);  // clamped
}

constexpr const char* kLearnedSet = R"(format_version: 1
feature_channels: 1
tile_model: hirise-tiles
signatures:
  - name: ripples
    description: uses a learned output beside a hand-made feature
    science_value: 0.7
    model:
      kind: logistic
      bias: 0.0
      features:
        - {name: learned_s0_f00_on_centre, center: 0.1, scale: 0.05, weight: 1.0}
        - {name: grey_mean, center: 0.5, scale: 0.1, weight: -0.5}
)";

TEST(SignatureFile, NamesTheTileModelWhoseOutputsItUses) {
  const auto set = ParseSignatures(kLearnedSet, "learned.yaml");
  ASSERT_TRUE(set) << set.error().message;
  EXPECT_EQ(set->tile_model, "hirise-tiles");
  const std::size_t catalog = FeatureNames(1).size();
  EXPECT_EQ(set->signatures[0].features[0].index, static_cast<int>(catalog));
  EXPECT_EQ(set->FeatureCount(), catalog + set->learned_features.size());
  const auto again = ParseSignatures(SignaturesToYaml(*set), "again.yaml");
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(again->tile_model, "hirise-tiles");

  std::string no_model = kLearnedSet;
  no_model.erase(no_model.find("tile_model: hirise-tiles\n"), 25);
  const auto rejected = ParseSignatures(no_model, "learned.yaml");
  ASSERT_FALSE(rejected);
  EXPECT_NE(rejected.error().message.find("signatures[0].model.features[0].name"),
            std::string::npos)
      << rejected.error().message;
  std::string bad_model = kLearnedSet;
  bad_model.replace(bad_model.find("hirise-tiles"), 12, "mars-tiles");
  const auto unknown = ParseSignatures(bad_model, "learned.yaml");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("tile_model"), std::string::npos)
      << unknown.error().message;
}

TEST(ImageAnalyzer, ASetWithATileModelMatchesItsEmbedding) {
  auto analyzer = ImageAnalyzer::Create(ParseSignatures(kLearnedSet, "learned.yaml").value());
  ASSERT_TRUE(analyzer) << analyzer.error().message;
  const auto a = analyzer->AnalyzeImage(Stripes(227, 0.4, 12, 5));
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->features.size(), analyzer->signatures().FeatureCount());
  EXPECT_GE(a->matches.best_score, 0.0);
  EXPECT_LE(a->matches.best_score, 1.0);
}

}  // namespace
}  // namespace aeroasis
