// The SIFT-descriptor matching kernels (perception/src/l2_match.hpp): every kernel this CPU runs
// finds the same two nearest neighbours, with the same squared distances, as the portable loop --
// on integer-valued descriptors like OpenCV's SIFT (random, near-duplicates, exact duplicates in
// the train set) and on query and train counts that do not fill the vector kernel's blocks.
#include "l2_match.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace aeroasis::registration_internal {
namespace {

std::vector<float> RandomDescriptors(int n, std::mt19937& rng) {
  std::uniform_int_distribution<int> value(0, 180);
  std::vector<float> d(static_cast<std::size_t>(n) * kSiftDimensions);
  for (float& v : d) v = static_cast<float>(value(rng));
  return d;
}

// Each element moved by up to `step` (kept in 0-255): queries near train descriptors.
std::vector<float> Perturbed(const std::vector<float>& d, int step, std::mt19937& rng) {
  std::uniform_int_distribution<int> delta(-step, step);
  std::vector<float> out = d;
  for (float& v : out) v = std::clamp(v + static_cast<float>(delta(rng)), 0.0F, 255.0F);
  return out;
}

TEST(L2Match, EveryKernelAgreesWithThePortableOne) {
  const std::vector<L2Kernel> kernels = AvailableL2Kernels();
  ASSERT_FALSE(kernels.empty());
  EXPECT_EQ(kernels.back(), L2Kernel::kPortable);
  std::mt19937 rng(20261225);
  for (int nt : {1, 7, 16, 17, 300, 1003}) {
    const std::vector<float> train = RandomDescriptors(nt, rng);
    std::vector<float> query = Perturbed(train, 3, rng);
    const std::vector<float> extra = RandomDescriptors(nt / 2 + 1, rng);
    query.insert(query.end(), extra.begin(), extra.end());
    // An exact duplicate in the train set: the first one must win in every kernel.
    std::vector<float> train_with_ties = train;
    train_with_ties.insert(train_with_ties.end(), train.begin(), train.begin() + kSiftDimensions);
    const int n_train = nt + 1;
    const int nq = static_cast<int>(query.size() / kSiftDimensions);
    std::vector<TwoNearest> expected(static_cast<std::size_t>(nq));
    L2TwoNearest(query.data(), nq, train_with_ties.data(), n_train, expected.data(),
                 L2Kernel::kPortable);
    int matched = 0;
    for (int i = 0; i < nt; ++i) matched += expected[static_cast<std::size_t>(i)].best == i;
    EXPECT_GE(matched, nt * 9 / 10) << "the perturbed queries find their train descriptor";
    for (L2Kernel kernel : kernels) {
      std::vector<TwoNearest> got(static_cast<std::size_t>(nq));
      L2TwoNearest(query.data(), nq, train_with_ties.data(), n_train, got.data(), kernel);
      for (int i = 0; i < nq; ++i) {
        const auto k = static_cast<std::size_t>(i);
        ASSERT_EQ(got[k].best, expected[k].best)
            << "kernel " << static_cast<int>(kernel) << ", " << nt << " train, query " << i;
        ASSERT_EQ(got[k].best_distance, expected[k].best_distance);
        ASSERT_EQ(got[k].second_distance, expected[k].second_distance);
      }
    }
  }
}

TEST(L2Match, SquaredDistancesAreExact) {
  // Query (0, 0, 3, 0, ...); train 0 is (3, 4, 3, 0, ...), 9 + 16 away; train 1 has 2 at
  // element 5, 9 + 4 away.
  std::vector<float> query(kSiftDimensions, 0.0F);
  query[2] = 3;
  std::vector<float> train(2 * kSiftDimensions, 0.0F);
  train[0] = 3;
  train[1] = 4;
  train[2] = 3;
  train[kSiftDimensions + 5] = 2;
  for (L2Kernel kernel : AvailableL2Kernels()) {
    TwoNearest out;
    L2TwoNearest(query.data(), 1, train.data(), 2, &out, kernel);
    EXPECT_EQ(out.best, 1);
    EXPECT_EQ(out.best_distance, 4 + 9);
    EXPECT_EQ(out.second_distance, 9 + 16);
  }
}

}  // namespace
}  // namespace aeroasis::registration_internal
