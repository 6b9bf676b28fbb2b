// Counter-based random numbers for the renderer and the LiDAR: a value is a hash of
// its indices (seed, frame, pixel, sample...), so results do not depend on threads or
// on the order of work.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace mhslam::synth {

// splitmix64's finaliser: a well-mixed 64-bit hash of x.
inline uint64_t Mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A small generator seeded by a tuple of indices.
struct HashRng {
  uint64_t state;
  HashRng(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) : state(Mix(Mix(Mix(seed) ^ a) ^ b) ^ c) {}
  uint64_t Next() { return state = Mix(state); }
  float Uniform() { return static_cast<float>(Next() >> 40) * (1.0f / 16777216.0f); }      // [0, 1)
  double UniformDouble() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  double Gaussian() {  // Box-Muller
    const double u1 = std::max(UniformDouble(), 1e-300), u2 = UniformDouble();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
};

}  // namespace mhslam::synth
