// Known answers for the evaluation figures every HiRISE result is read from, and the property the
// grouped folds exist for: no observation on both sides of any fold.
#include "aeroasis/analysis/evaluation.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>
#include <vector>

#include "common/shared_data.hpp"

namespace aeroasis {
namespace {

TEST(BalancedAccuracy, IsTheMeanOfThePerClassRecalls) {
  // a: 3 of 4 right (0.75), b: 1 of 2 (0.5), c: 0 of 1 -> (0.75 + 0.5 + 0) / 3.
  const std::vector<std::string> truth = {"a", "a", "a", "a", "b", "b", "c"};
  const std::vector<std::string> pred = {"a", "a", "a", "b", "b", "a", "a"};
  EXPECT_NEAR(BalancedAccuracy(truth, pred), 1.25 / 3.0, 1e-12);
  // Plain accuracy would be 4/7; balancing weighs the rare class as much as the common one.
  EXPECT_NEAR(BalancedAccuracy({"a", "a", "a", "b"}, {"a", "a", "a", "a"}), 0.5, 1e-12);
}

TEST(BalancedAccuracy, CountsAPredictionOfAnUnknownLabelAsAnError) {
  EXPECT_NEAR(BalancedAccuracy({"a", "b"}, {"a", "zzz"}), 0.5, 1e-12);
  EXPECT_EQ(BalancedAccuracy({}, {}), 0.0);
}

TEST(Auroc, PerfectReversedAndTiedRankings) {
  EXPECT_DOUBLE_EQ(Auroc({0.1, 0.2, 0.8, 0.9}, {false, false, true, true}), 1.0);
  EXPECT_DOUBLE_EQ(Auroc({0.9, 0.8, 0.2, 0.1}, {false, false, true, true}), 0.0);
  EXPECT_DOUBLE_EQ(Auroc({0.5, 0.5, 0.5}, {true, false, false}), 0.5);  // ties count half
}

TEST(Auroc, IsTheShareOfPositiveNegativePairsRankedRight) {
  // Positives 0.4, 0.8; negatives 0.1, 0.5, 0.6: pairs right: 0.4>0.1; 0.8>all three = 4 of 6.
  EXPECT_NEAR(Auroc({0.4, 0.8, 0.1, 0.5, 0.6}, {true, true, false, false, false}), 4.0 / 6.0,
              1e-12);
  // A tie between a positive and a negative counts half: (1 + 0.5) / 2.
  EXPECT_NEAR(Auroc({0.3, 0.7, 0.3}, {true, true, false}), 0.75, 1e-12);
}

TEST(Auroc, IsOneHalfWhenEitherSideIsEmpty) {
  EXPECT_DOUBLE_EQ(Auroc({0.1, 0.2}, {true, true}), 0.5);
  EXPECT_DOUBLE_EQ(Auroc({0.1, 0.2}, {false, false}), 0.5);
}

// Every group's items share one fold; every fold is used.
void ExpectNoGroupOnBothSides(const std::vector<std::string>& groups, const std::vector<int>& fold,
                              int k) {
  std::map<std::string, std::set<int>> folds_of;
  std::set<int> used;
  for (std::size_t i = 0; i < groups.size(); ++i) {
    ASSERT_GE(fold[i], 0);
    ASSERT_LT(fold[i], k);
    used.insert(fold[i]);
    if (!groups[i].empty()) folds_of[groups[i]].insert(fold[i]);
  }
  for (const auto& [g, fs] : folds_of) EXPECT_EQ(fs.size(), 1u) << g << " sits in several folds";
  EXPECT_EQ(static_cast<int>(used.size()), k);
}

TEST(GroupedFolds, KnownAnswerOnASmallSet) {
  // Groups by size: g1 (3 items, label a), g2 (2, b), g3 (2, a), g4 (1, b). Placed largest first
  // into the fold with the fewest items of the group's main label (ties: fewest items):
  // g1 -> fold 0; g2 (b) -> fold 0 has no b but 3 items, fold 1 none -> 1; g3 (a) -> fold 1
  // (no a there); g4 (b) -> fold 0 (no b there).
  const std::vector<std::string> labels = {"a", "a", "a", "b", "b", "a", "a", "b"};
  const std::vector<std::string> groups = {"g1", "g1", "g1", "g2", "g2", "g3", "g3", "g4"};
  const std::vector<int> fold = GroupedFolds(labels, groups, 2, 7);
  EXPECT_EQ(fold, (std::vector<int>{0, 0, 0, 1, 1, 1, 1, 0}));
}

TEST(GroupedFolds, SpreadsEachLabelsGroupsOverTheFolds) {
  // Six single-label groups of two items per label: each fold gets two groups of each label.
  std::vector<std::string> labels, groups;
  for (const char* label : {"x", "y"}) {
    for (int g = 0; g < 6; ++g) {
      for (int i = 0; i < 2; ++i) {
        labels.push_back(label);
        groups.push_back(std::string(label) + std::to_string(g));
      }
    }
  }
  const std::vector<int> fold = GroupedFolds(labels, groups, 3, 1);
  std::map<std::pair<int, std::string>, int> count;
  for (std::size_t i = 0; i < labels.size(); ++i) ++count[{fold[i], labels[i]}];
  for (int f = 0; f < 3; ++f) {
    EXPECT_EQ((count[{f, "x"}]), 4);
    EXPECT_EQ((count[{f, "y"}]), 4);
  }
  ExpectNoGroupOnBothSides(groups, fold, 3);
}

TEST(GroupedFolds, AnItemWithoutAGroupIsAGroupOfItsOwn) {
  const std::vector<int> fold = GroupedFolds({"a", "a", "a", "a"}, {"", "", "", ""}, 4, 3);
  EXPECT_EQ(std::set<int>(fold.begin(), fold.end()).size(), 4u);
}

TEST(GroupedFolds, NoHiriseObservationSitsOnBothSidesOfAnyFold) {
  AEROASIS_REQUIRE_SHARED_DATA("hirise");
  const std::string dir = testing::SharedDataPath("hirise");
  auto rows = ReadLabelsCsv(dir + "/labels.csv");
  ASSERT_TRUE(rows) << rows.error().message;
  std::vector<std::string> labels, groups;
  for (const LabelRow& r : *rows) {
    labels.push_back(r.label);
    groups.push_back(r.group);
  }
  for (const int k : {3, 4, 5}) {
    for (const std::uint64_t seed : {1u, 2u, 3u}) {
      const std::vector<int> fold = GroupedFolds(labels, groups, k, seed);
      ExpectNoGroupOnBothSides(groups, fold, k);
      // Train and test sides of every fold share no observation.
      for (int f = 0; f < k; ++f) {
        std::set<std::string> train, test;
        for (std::size_t i = 0; i < groups.size(); ++i)
          (fold[i] == f ? test : train).insert(groups[i]);
        for (const std::string& g : test) EXPECT_EQ(train.count(g), 0u) << g << " fold " << f;
      }
    }
  }
}

}  // namespace
}  // namespace aeroasis
