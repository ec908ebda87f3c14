// A small, portable pseudo-random generator. The standard library's distributions are
// implementation-defined, so results seeded the same would differ between libraries; this
// one gives the same sequence everywhere, which the tests and stored samples rely on.
#pragma once

#include <cmath>
#include <cstdint>

namespace shapedb::engine {

// SplitMix64 (Steele, Lea, Flood 2014): 64-bit state, passes BigCrush, trivially seedable.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}

  std::uint64_t NextU64() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi].
  std::int64_t UniformInt(std::int64_t lo, std::int64_t hi) {
    const auto span = static_cast<std::uint64_t>(hi - lo) + 1;
    return lo + static_cast<std::int64_t>(span == 0 ? NextU64() : NextU64() % span);
  }
  // Standard normal by Box-Muller (one value per call; simplicity over speed).
  double Normal() {
    double u = Uniform();
    while (u <= 0) u = Uniform();
    const double v = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
  }

 private:
  std::uint64_t state_;
};

// Derives an independent seed for stream `index` of a parent seed (e.g. one per mesh).
inline std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t index) {
  Rng r(seed ^ (index * 0xD1B54A32D192ED03ull + 0x8CB92BA72F3D8DD7ull));
  return r.NextU64();
}

}  // namespace shapedb::engine
