#pragma once
#include <cstdint>
#include <random>
#include <string_view>

namespace aeroasis {

// A seeded random source. Every component that needs randomness takes one of these; independent
// components get independent streams through Fork(name), so adding draws in one component never
// changes another's sequence.
class Rng {
 public:
  explicit Rng(std::uint64_t seed);
  std::uint64_t seed() const { return seed_; }
  Rng Fork(std::string_view stream_name) const;

  double Uniform(double lo, double hi);
  double Normal(double mean, double stddev);
  bool Bernoulli(double p);
  int UniformInt(int lo, int hi_inclusive);
  std::mt19937_64& engine() { return engine_; }

 private:
  std::uint64_t seed_;
  std::mt19937_64 engine_;
};

// Deterministic 64-bit mixing (splitmix64), for hashing coordinates into reproducible noise.
std::uint64_t Mix64(std::uint64_t x);

}  // namespace aeroasis
