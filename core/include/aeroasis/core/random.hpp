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
// Inline: the terrain generator and the cameras' pixel noise call it millions of times a frame.
inline std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace aeroasis
