// Small, portable, seedable randomness: the same numbers from every compiler and standard library,
// so that seeded renders and oracle answers repeat exactly everywhere.
#pragma once

#include <cmath>
#include <cstdint>
#include <string_view>

namespace p2a::sim {

// SplitMix64's finaliser: a well-mixed 64-bit hash of a 64-bit value.
inline uint64_t Mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline uint64_t HashCombine(uint64_t seed, uint64_t value) { return Mix64(seed ^ Mix64(value)); }

// FNV-1a, then mixed: for strings that take part in seeds.
inline uint64_t HashString(std::string_view s) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return Mix64(h);
}

// A uniform double in [0, 1) from 64 random bits.
inline double ToUnit(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() { return Mix64(state_++); }
  double Uniform() { return ToUnit(Next()); }
  // Standard normal by Box-Muller.
  double Normal() {
    const double u1 = 1.0 - Uniform();  // (0, 1], so the log is finite
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  // Uniform integer in [0, n), n > 0.
  size_t Index(size_t n) { return static_cast<size_t>(Uniform() * n) % n; }

 private:
  uint64_t state_;
};

}  // namespace p2a::sim
