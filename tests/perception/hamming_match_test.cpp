// The binary-descriptor matching kernels (perception/src/hamming_match.hpp): every kernel this CPU
// runs finds the same two nearest neighbours, with the same distances, as the portable loop --
// on random descriptors, on near-duplicates (ties), and on train counts that do not fill the
// vector kernels' blocks (of four and of eight).
#include "hamming_match.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace aeroasis::registration_internal {
namespace {

std::vector<std::uint64_t> RandomDescriptors(int n, std::mt19937_64& rng) {
  std::vector<std::uint64_t> words(4 * static_cast<std::size_t>(n));
  for (auto& w : words) w = rng();
  return words;
}

// Flips `bits` random bits of each descriptor: queries near some train descriptors, with ties.
std::vector<std::uint64_t> Perturbed(const std::vector<std::uint64_t>& d, int bits,
                                     std::mt19937_64& rng) {
  std::vector<std::uint64_t> out = d;
  for (std::size_t i = 0; i < out.size() / 4; ++i) {
    for (int b = 0; b < bits; ++b) {
      const auto bit = rng() % 256;
      out[4 * i + bit / 64] ^= std::uint64_t{1} << (bit % 64);
    }
  }
  return out;
}

TEST(HammingMatch, EveryKernelAgreesWithThePortableOne) {
  const std::vector<HammingKernel> kernels = AvailableHammingKernels();
  ASSERT_FALSE(kernels.empty());
  EXPECT_EQ(kernels.back(), HammingKernel::kPortable);
  std::mt19937_64 rng(20261214);
  for (int nt : {1, 7, 8, 9, 300, 1003}) {
    const std::vector<std::uint64_t> train = RandomDescriptors(nt, rng);
    // Half the queries are train descriptors a few bits off (true matches, and duplicate
    // distances), half random.
    std::vector<std::uint64_t> query = Perturbed(train, 6, rng);
    const std::vector<std::uint64_t> extra = RandomDescriptors(nt, rng);
    query.insert(query.end(), extra.begin(), extra.end());
    // Exact duplicates in the train set: the first one must win in every kernel.
    std::vector<std::uint64_t> train_with_ties = train;
    train_with_ties.insert(train_with_ties.end(), train.begin(), train.begin() + 4);
    const int n_train = nt + 1;
    const int nq = static_cast<int>(query.size() / 4);
    std::vector<TwoNearest> expected(static_cast<std::size_t>(nq));
    HammingTwoNearest(query.data(), nq, train_with_ties.data(), n_train, expected.data(),
                      HammingKernel::kPortable);
    int matched = 0;
    for (int i = 0; i < nt; ++i) matched += expected[static_cast<std::size_t>(i)].best == i;
    EXPECT_GE(matched, nt * 9 / 10) << "the perturbed queries find their train descriptor";
    for (HammingKernel kernel : kernels) {
      std::vector<TwoNearest> got(static_cast<std::size_t>(nq));
      HammingTwoNearest(query.data(), nq, train_with_ties.data(), n_train, got.data(), kernel);
      for (int i = 0; i < nq; ++i) {
        const auto& e = expected[static_cast<std::size_t>(i)];
        const auto& g = got[static_cast<std::size_t>(i)];
        ASSERT_EQ(g.best, e.best) << "kernel " << static_cast<int>(kernel) << " query " << i;
        ASSERT_EQ(g.best_distance, e.best_distance) << "kernel " << static_cast<int>(kernel);
        ASSERT_EQ(g.second_distance, e.second_distance) << "kernel " << static_cast<int>(kernel);
      }
    }
  }
}

}  // namespace
}  // namespace aeroasis::registration_internal
