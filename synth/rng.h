// A small, portable random source: std::mt19937_64 is specified bit for bit by the standard, the
// distributions below are our own, so a seed gives the same numbers with every standard library.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace pnpbench {

// SplitMix64 finaliser, used to derive independent stream seeds from (seed, level, index).
inline uint64_t mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline uint64_t derive_seed(uint64_t seed, uint64_t a, uint64_t b = 0) {
  return mix64(mix64(mix64(seed) ^ a) ^ (b * 0x632be59bd9b4e019ULL));
}

// The disjoint streams of synthetic problems. A problem's generator seed is the pair (stream, 64-bit
// seed): the stream seeds the engine beside the 64-bit value (Rng below), so two problems of different
// streams never share a generator seed, whatever seeds their configs name. kEvaluation is the one stream a
// sweep, `generate`, `solve` or the Python module draws from; a training run draws its samples from
// kTraining and its validation sets from kValidation.
enum class Stream : uint32_t { kEvaluation = 0, kTraining = 1, kValidation = 2 };

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  // The engine of `stream`: kEvaluation's is Rng(seed); the others are seeded through std::seed_seq (its
  // algorithm is the standard's) from the stream and the two halves of `seed`.
  Rng(uint64_t seed, Stream stream) : engine_(seed) {
    if (stream != Stream::kEvaluation) {
      std::seed_seq seq{static_cast<uint32_t>(stream), static_cast<uint32_t>(seed),
                        static_cast<uint32_t>(seed >> 32), 0x73747265u /* "stre" */};
      engine_.seed(seq);
    }
  }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n).
  uint64_t index(uint64_t n) {
    // Rejection sampling avoids modulo bias.
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    uint64_t r;
    do r = engine_();
    while (r >= limit);
    return r % n;
  }
  // Standard normal (Marsaglia's polar method, no cached second value: every call is one draw pair).
  double normal() {
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    return u * std::sqrt(-2.0 * std::log(s) / s);
  }
  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace pnpbench
