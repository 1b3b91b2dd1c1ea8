#include "aeroasis/core/random.hpp"

namespace aeroasis {

Rng::Rng(std::uint64_t seed) : seed_(seed), engine_(Mix64(seed)) {}

Rng Rng::Fork(std::string_view stream_name) const {
  // FNV-1a of the name, mixed with the parent seed: a stable, order-independent child seed.
  std::uint64_t h = 1469598103934665603ULL;
  for (char c : stream_name) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return Rng(Mix64(seed_ ^ Mix64(h)));
}

double Rng::Uniform(double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(engine_);
}

double Rng::Normal(double mean, double stddev) {
  if (stddev <= 0.0) return mean;
  return std::normal_distribution<double>(mean, stddev)(engine_);
}

bool Rng::Bernoulli(double p) {
  if (p <= 0.0) return false;
  if (p >= 1.0) return true;
  return std::bernoulli_distribution(p)(engine_);
}

int Rng::UniformInt(int lo, int hi_inclusive) {
  return std::uniform_int_distribution<int>(lo, hi_inclusive)(engine_);
}

}  // namespace aeroasis
