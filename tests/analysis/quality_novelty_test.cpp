// Bad-data detection on images the test makes (fill borders, blur, saturation, a flat frame), and
// the incremental novelty model on data whose structure the test knows.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "aeroasis/analysis/data_quality.hpp"
#include "aeroasis/analysis/novelty.hpp"
#include "aeroasis/core/random.hpp"
#include "aeroasis/perception/feature_extraction.hpp"

namespace aeroasis {
namespace {

// Rough terrain-like texture: sinusoids at several scales plus grain, 40..215 DN.
cv::Mat Texture(int size, std::uint64_t seed) {
  Rng rng(seed);
  cv::Mat m(size, size, CV_8U);
  const double p1 = rng.Uniform(0, 6.28), p2 = rng.Uniform(0, 6.28);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const double v = 128 + 40 * std::sin(0.21 * x + p1) * std::cos(0.17 * y + p2) +
                       25 * std::sin(0.9 * (x + y)) + rng.Normal(0, 15);
      m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::clamp(v, 40.0, 215.0));
    }
  }
  return m;
}

Image ToImage(const cv::Mat& m) {
  Image img;
  img.width = m.cols;
  img.height = m.rows;
  img.channels = 1;
  img.pixels.assign(m.datastart, m.dataend);
  return img;
}

std::vector<double> Features(const cv::Mat& m) {
  auto extractor = FeatureExtractor::Create().value();
  return extractor.ExtractImageFeatures(ToImage(m)).value();
}

DataQuality Assess(const cv::Mat& m) { return AssessDataQuality(Features(m), 1); }

double FineContrast(const cv::Mat& m) {
  const std::vector<double> f = Features(m);
  return f[static_cast<std::size_t>(*FeatureIndex(1, "gabor_w4_mean"))] /
         f[static_cast<std::size_t>(*FeatureIndex(1, "gabor_w8_mean"))];
}

TEST(DataQuality, SharpTextureIsGood) {
  const DataQuality q = Assess(Texture(227, 1));
  EXPECT_FALSE(q.bad) << q.Describe();
  EXPECT_GT(q.usable_fraction, 0.99);
}

TEST(DataQuality, NoDataBorderIsBad) {
  cv::Mat m = Texture(227, 2);
  // A map projection's black wedge over a third of the tile.
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) {
      if (x + y < 180) m.at<std::uint8_t>(y, x) = 0;
    }
  }
  const DataQuality q = Assess(m);
  EXPECT_TRUE(q.bad);
  ASSERT_FALSE(q.issues.empty());
  EXPECT_EQ(q.issues[0], DataQualityIssue::kNoDataFill);
  EXPECT_LT(q.usable_fraction, 0.8);
  // A thin sliver of fill is tolerated.
  cv::Mat sliver = Texture(227, 3);
  sliver(cv::Rect(0, 0, 8, 227)).setTo(0);
  EXPECT_FALSE(Assess(sliver).bad);
}

TEST(DataQuality, BlurSaturationAndFlatFramesAreBad) {
  cv::Mat blurred;
  cv::GaussianBlur(Texture(227, 4), blurred, cv::Size(0, 0), 6.0);
  const DataQuality b = Assess(blurred);
  EXPECT_TRUE(b.bad) << "gabor_w4_mean / gabor_w8_mean " << FineContrast(blurred)
                     << " (sharp: " << FineContrast(Texture(227, 4)) << ")";
  EXPECT_EQ(b.Describe(), "blurred");

  cv::Mat saturated = Texture(227, 5);
  saturated(cv::Rect(0, 0, 227, 120)).setTo(255);
  const DataQuality s = Assess(saturated);
  EXPECT_TRUE(s.bad);
  EXPECT_NE(s.Describe().find("saturated"), std::string::npos) << s.Describe();

  const DataQuality flat = Assess(cv::Mat(227, 227, CV_8U, cv::Scalar(120)));
  EXPECT_TRUE(flat.bad);
  EXPECT_EQ(flat.Describe(), "featureless");
}

TEST(DataQuality, OptionsAreValidated) {
  DataQualityOptions o;
  EXPECT_TRUE(o.Validate());
  o.max_nodata_fraction = 1.5;
  EXPECT_FALSE(o.Validate());
}

// Vectors in a 3-dimensional subspace of 12 features, plus a little noise.
std::vector<double> InSubspace(Rng& rng, int dims) {
  std::vector<double> v(static_cast<std::size_t>(dims));
  const double a = rng.Normal(0, 1), b = rng.Normal(0, 1), c = rng.Normal(0, 1);
  for (int j = 0; j < dims; ++j) {
    v[static_cast<std::size_t>(j)] =
        a * std::cos(j) + b * std::sin(0.5 * j) + c * (j % 3 - 1) + rng.Normal(0, 0.05);
  }
  return v;
}

TEST(Novelty, NewDirectionScoresHighAndNamesTheFeature) {
  constexpr int kDims = 12;
  std::vector<std::string> names;
  std::vector<int> indices;
  for (int j = 0; j < kDims; ++j) {
    names.push_back("f" + std::to_string(j));
    indices.push_back(j);
  }
  NoveltyOptions options;
  options.components = 3;
  auto model = NoveltyModel::Create(names, indices, options).value();
  Rng rng(11);
  // Below min_observations everything is new.
  EXPECT_EQ(model.Score(InSubspace(rng, kDims)).score, 1.0);
  EXPECT_FALSE(model.Score(InSubspace(rng, kDims)).established);
  for (int i = 0; i < 300; ++i) model.Observe(InSubspace(rng, kDims));
  EXPECT_EQ(model.observations(), 300);

  std::vector<double> ordinary_scores;
  for (int i = 0; i < 50; ++i) ordinary_scores.push_back(model.Score(InSubspace(rng, kDims)).score);
  std::vector<double> odd = InSubspace(rng, kDims);
  odd[7] += 3.0;  // out of the subspace, in feature f7 (about 3.6 of its standard deviations)
  const NoveltyResult r = model.Score(odd);
  EXPECT_TRUE(r.established);
  for (const double s : ordinary_scores) EXPECT_LT(s, r.score);
  EXPECT_GT(r.score, 0.99);
  ASSERT_FALSE(r.top.empty());
  EXPECT_EQ(r.top[0].feature, "f7");
  EXPECT_GT(r.top[0].share, 0.5);
  EXPECT_GT(r.top[0].z, 0.0);

  // Once vectors like it have been seen, it is no longer new.
  for (int i = 0; i < 300; ++i) {
    std::vector<double> v = InSubspace(rng, kDims);
    v[7] += rng.Normal(0, 1.0);
    model.Observe(v);
  }
  EXPECT_LT(model.Score(odd).score, 0.9);
}

TEST(Novelty, RejectsBadConfiguration) {
  EXPECT_FALSE(NoveltyModel::Create({"a"}, {0, 1}).has_value());
  NoveltyOptions o;
  o.components = 0;
  EXPECT_FALSE(NoveltyModel::Create({"a"}, {0}, o).has_value());
  EXPECT_TRUE(NoveltyModel::ForCatalog(1).has_value());
  EXPECT_FALSE(NoveltyModel::ForCatalog(2).has_value());
}

}  // namespace
}  // namespace aeroasis
