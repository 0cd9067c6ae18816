// Deterministic random numbers for the simulator. One master seed is split into
// independent sub-streams by name (IMU noise, wheel noise, occupancy, ...), so that
// changing one sensor's settings never changes what another sensor draws, and the same
// seed gives byte-identical output on every platform: the uniform and normal transforms
// are written out here instead of using std::*_distribution, whose algorithms are
// implementation-defined.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

namespace vipsodom::datasets {

class SimRandom {
 public:
  explicit SimRandom(std::uint64_t seed) : engine_(seed) {}

  // An independent stream derived from (seed, name): FNV-1a of the name mixed with the seed
  // by splitmix64.
  static SimRandom stream(std::uint64_t seed, const std::string& name) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
    return SimRandom(splitmix64(seed ^ splitmix64(h)));
  }

  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Integer in [0, n).
  int index(int n) { return static_cast<int>(uniform() * n); }
  bool bernoulli(double p) { return uniform() < p; }
  // Standard normal (Box–Muller, both halves used).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }
  double normal(double sigma) { return sigma * normal(); }
  // Exponential with the given mean.
  double exponential(double mean) {
    double u = uniform();
    while (u <= 0.0) u = uniform();
    return -mean * std::log(u);
  }

 private:
  static std::uint64_t splitmix64(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
  }

  std::mt19937_64 engine_;  // the Mersenne twister's output sequence is fixed by the standard
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// Value noise anchored in the world, the concrete texture of the simulated floor (shared by
// the direct BEV renderer and the ray-cast surround views so that both see the same floor):
// a hash per lattice cell of size `cell` (metres), bilinear between cells, in [0, 1].
inline double latticeHash(long long ix, long long iy, unsigned salt) {
  unsigned long long h = static_cast<unsigned long long>(ix) * 0x9E3779B97F4A7C15ull ^
                         static_cast<unsigned long long>(iy) * 0xC2B2AE3D27D4EB4Full ^ salt;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return static_cast<double>(h & 0xFFFFFF) / static_cast<double>(0xFFFFFF);
}

inline double valueNoise(double x, double y, double cell, unsigned salt) {
  const double fx = x / cell, fy = y / cell;
  const long long ix = static_cast<long long>(std::floor(fx));
  const long long iy = static_cast<long long>(std::floor(fy));
  const double tx = fx - ix, ty = fy - iy;
  const double a = latticeHash(ix, iy, salt), b = latticeHash(ix + 1, iy, salt);
  const double c = latticeHash(ix, iy + 1, salt), d = latticeHash(ix + 1, iy + 1, salt);
  return (a * (1 - tx) + b * tx) * (1 - ty) + (c * (1 - tx) + d * tx) * ty;
}

}  // namespace vipsodom::datasets
