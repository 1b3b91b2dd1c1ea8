// Merging task summaries into campaign.json / campaign.html, and the bootstrap intervals.
#include "aeroasis/campaign/results.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "aeroasis/core/statistics.hpp"
#include "campaign/campaign_fixture.hpp"

namespace aeroasis::campaign {
namespace {

namespace fs = std::filesystem;
using ResultsTest = testing::CampaignFolderTest;

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Continuous beats static and oracle on most seeds, not all.
std::vector<TaskSummary> Summaries(const CampaignSpec& spec) {
  std::vector<TaskSummary> out;
  for (const CampaignTask& t : Tasks(spec)) {
    const double base = static_cast<double>(t.seed % 4);
    const double value = t.policy == "continuous" ? 16 + base
                         : t.policy == "static"   ? 10 + 2 * base
                                                  : 12;
    out.push_back({t.seed, t.policy, value, static_cast<int>(value / 5)});
  }
  return out;
}

TEST(Quantile, InterpolatesBetweenOrderStatistics) {
  std::vector<double> v;
  for (int i = 11; i >= 1; --i) v.push_back(i);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.1), 2);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), 6);
  EXPECT_DOUBLE_EQ(Quantile({1, 2}, 0.25), 1.25);
  EXPECT_DOUBLE_EQ(Quantile({7}, 0.9), 7);
}

TEST_F(ResultsTest, TheSameSummariesInAnyOrderGiveTheSameCampaignJson) {
  spec_.runs = 8;
  std::vector<TaskSummary> summaries = Summaries(spec_);
  for (TaskSummary& s : summaries) {  // two static runs crossed the reserve
    if (s.policy == "static" && (s.seed == 6 || s.seed == 9)) s.reserve_violations = 1;
  }
  auto merged = MergeSummaries(spec_, summaries, {});
  ASSERT_TRUE(merged) << merged.error().message;
  const std::string text = CampaignJsonText(*merged);
  std::mt19937 shuffle(3);
  for (int i = 0; i < 5; ++i) {
    std::shuffle(summaries.begin(), summaries.end(), shuffle);
    auto again = MergeSummaries(spec_, summaries, {});
    ASSERT_TRUE(again);
    EXPECT_EQ(CampaignJsonText(*again), text);
    EXPECT_EQ(CampaignHtml(*again), CampaignHtml(*merged));
  }
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["scenario"], "field-demo");
  EXPECT_EQ(j["runs"], 8);
  EXPECT_DOUBLE_EQ(j["policies"]["oracle"]["mean"].get<double>(), 12);
  // Seeds 5..12: continuous 16 + seed % 4 = 17 18 19 16 17 18 19 16.
  EXPECT_DOUBLE_EQ(j["policies"]["continuous"]["mean"].get<double>(), 17.5);
  EXPECT_DOUBLE_EQ(j["policies"]["continuous"]["p10"].get<double>(), 16);
  EXPECT_DOUBLE_EQ(j["policies"]["continuous"]["p90"].get<double>(), 19);
  EXPECT_DOUBLE_EQ(j["ratios"]["continuous/oracle"]["ratio"].get<double>(), 17.5 / 12);
  EXPECT_EQ(j["bootstrap"]["resamples"], 2000);
  EXPECT_EQ(j["policies"]["static"]["reserve_violations"], 2);
  EXPECT_EQ(j["policies"]["continuous"]["reserve_violations"], 0);
  EXPECT_EQ(text.find("wall"), std::string::npos) << "no clock figure in campaign.json";
}

TEST_F(ResultsTest, MergeRefusesAMissingADuplicatedOrAForeignSummary) {
  std::vector<TaskSummary> summaries = Summaries(spec_);
  std::vector<TaskSummary> missing(summaries.begin() + 1, summaries.end());
  auto a = MergeSummaries(spec_, missing, {});
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().message.find("no summary of seed 5 continuous"), std::string::npos);
  std::vector<TaskSummary> twice = summaries;
  twice.push_back(summaries[2]);
  EXPECT_FALSE(MergeSummaries(spec_, twice, {}));
  std::vector<TaskSummary> foreign = summaries;
  foreign.push_back({999, "static", 1, 1});
  auto c = MergeSummaries(spec_, foreign, {});
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("seed 999 static"), std::string::npos) << c.error().message;
}

TEST(Bootstrap, IsDeterministicForItsSeedAndBracketsTheRatio) {
  const std::vector<double> num = {16, 18, 14, 20, 16, 17, 19, 15, 16, 18};
  const std::vector<double> den = {10, 14, 10, 12, 16, 10, 12, 10, 14, 10};
  const BootstrapOptions options;
  const RatioEstimate a = BootstrapRatioOfMeans(num, den, options);
  const RatioEstimate b = BootstrapRatioOfMeans(num, den, options);
  ASSERT_TRUE(a.ratio && a.ci_low && a.ci_high);
  EXPECT_EQ(*a.ci_low, *b.ci_low);
  EXPECT_EQ(*a.ci_high, *b.ci_high);
  EXPECT_DOUBLE_EQ(*a.ratio, 169.0 / 118.0);
  EXPECT_LT(*a.ci_low, *a.ratio);
  EXPECT_GT(*a.ci_high, *a.ratio);
  BootstrapOptions other = options;
  other.seed = 2;
  const RatioEstimate c = BootstrapRatioOfMeans(num, den, other);
  EXPECT_NE(*c.ci_low, *a.ci_low) << "the seed drives the resampling";
}

// The requirement: a 95% interval covers the true ratio of means in most campaigns. 300
// synthetic 20-seed campaigns with a known ratio of 1.5 (seeded): coverage within [0.85, 0.99]
// (the percentile bootstrap under-covers a little at 20 seeds).
TEST(Bootstrap, A95PercentIntervalCoversTheTrueRatioAboutThatOften) {
  std::mt19937_64 rng(11);
  std::gamma_distribution<double> den_dist(4.0, 2.5);  // mean 10
  std::normal_distribution<double> noise(0.0, 1.0);
  BootstrapOptions options;
  options.resamples = 500;
  int covered = 0;
  constexpr int kCampaigns = 300;
  for (int c = 0; c < kCampaigns; ++c) {
    std::vector<double> num, den;
    for (int i = 0; i < 20; ++i) {
      const double d = den_dist(rng);
      den.push_back(d);
      num.push_back(std::max(0.0, 1.5 * d + 2 * noise(rng)));  // mean 15: ratio 1.5
    }
    options.seed = static_cast<std::uint64_t>(c + 1);
    const RatioEstimate r = BootstrapRatioOfMeans(num, den, options);
    ASSERT_TRUE(r.ci_low && r.ci_high);
    if (*r.ci_low <= 1.5 && 1.5 <= *r.ci_high) ++covered;
  }
  EXPECT_GE(covered, static_cast<int>(0.85 * kCampaigns));
  EXPECT_LE(covered, static_cast<int>(0.99 * kCampaigns));
}

TEST(Bootstrap, AZeroDenominatorGivesNoRatioNeverAnInfinity) {
  const RatioEstimate r = BootstrapRatioOfMeans({3, 4, 5}, {0, 0, 0}, {});
  EXPECT_FALSE(r.ratio);
  EXPECT_FALSE(r.ci_low);
  EXPECT_EQ(r.undefined_resamples, 2000);
  const RatioEstimate some = BootstrapRatioOfMeans({3, 4, 5}, {0, 0, 2}, {});
  ASSERT_TRUE(some.ratio);
  EXPECT_GT(some.undefined_resamples, 0);
  EXPECT_LT(some.undefined_resamples, 2000);
}

TEST(Bootstrap, OptionsOutOfRangeAreRefused) {
  BootstrapOptions o;
  EXPECT_TRUE(o.Validate());
  o.resamples = 10;
  EXPECT_FALSE(o.Validate());
  o = {};
  o.confidence = 1;
  EXPECT_FALSE(o.Validate());
}

TEST_F(ResultsTest, CollectWritesNothingWhileATaskIsNotDoneAndNamesIt) {
  auto folder = CampaignFolder::Open(dir_ / "c", spec_);
  ASSERT_TRUE(folder) << folder.error().message;
  const std::vector<CampaignTask> tasks = Tasks(spec_);
  for (const CampaignTask& t : tasks) {
    if (t.index == 7) continue;
    WriteSummaryIn(dir_ / "c", t, 10, 2);
  }
  ASSERT_TRUE(WriteTaskFailure(dir_ / "c", tasks[4], "out of memory"));
  fs::remove(SummaryPath(dir_ / "c", tasks[4]));
  auto outcome = CollectCampaign(*folder, {});
  ASSERT_TRUE(outcome) << outcome.error().message;
  ASSERT_EQ(outcome->not_done.size(), 2u);
  EXPECT_EQ(DescribeNotDone(outcome->not_done[0]), "seed 6 static: failed: out of memory");
  EXPECT_EQ(DescribeNotDone(outcome->not_done[1]), "seed 7 static: not run");
  EXPECT_FALSE(outcome->results);
  EXPECT_FALSE(fs::exists(dir_ / "c" / "campaign.json"));
}

TEST_F(ResultsTest, CollectWritesTheJsonTheHtmlAndMissionsPerCoreHour) {
  const fs::path c = dir_ / "c";
  auto folder = CampaignFolder::Open(c, spec_);
  ASSERT_TRUE(folder) << folder.error().message;
  for (const CampaignTask& t : Tasks(spec_)) {
    WriteSummaryIn(c, t, t.policy == "continuous" ? 16 : 10, 2);
    ASSERT_TRUE(WriteTaskTiming(c, t, {100.0, 2, 150.0}));  // 9 tasks x 200 core-s
  }
  auto outcome = CollectCampaign(*folder, {});
  ASSERT_TRUE(outcome) << outcome.error().message;
  EXPECT_TRUE(outcome->not_done.empty());
  const auto j = nlohmann::json::parse(ReadText(c / "campaign.json"));
  EXPECT_DOUBLE_EQ(j["ratios"]["continuous/static"]["ratio"].get<double>(), 1.6);
  EXPECT_DOUBLE_EQ(j["ratios"]["continuous/static"]["ci_low"].get<double>(), 1.6);
  const std::string html = ReadText(c / "campaign.html");
  for (const char* needle : {"<svg", "continuous", "static", "oracle", "Distribution"}) {
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  }
  const auto timing = nlohmann::json::parse(ReadText(c / "campaign_timing.json"));
  EXPECT_EQ(timing["tasks"], 9);
  EXPECT_DOUBLE_EQ(timing["core_s"].get<double>(), 1800);
  EXPECT_DOUBLE_EQ(timing["missions_per_core_hour"].get<double>(), 18);
  EXPECT_DOUBLE_EQ(timing["missions_per_cpu_hour"].get<double>(), 9 / (1350.0 / 3600));
}

}  // namespace
}  // namespace aeroasis::campaign
