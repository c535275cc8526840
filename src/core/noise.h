#pragma once
// Seeded randomness shared by the simulations of the core module (perception.cpp, sketch.cpp).
// Internal: not installed under include/.
#include <cmath>
#include <cstdint>
#include <vector>

namespace mapprior::detail {

// splitmix64: a small generator whose output is the same on every platform and standard
// library (std:: distributions are not), so a seed gives the same y' everywhere.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int poisson(double mean) {  // Knuth; the means here are small
    const double l = std::exp(-mean);
    int k = 0;
    for (double p = uniform(); p > l; p *= uniform()) ++k;
    return k;
  }

 private:
  std::uint64_t s_;
};

// Value noise in [-1, 1]: random values on a lattice of `cell` pixels, smoothstep-interpolated.
inline std::vector<float> smooth_noise(Rng& rng, int height, int width, double cell) {
  const int gh = static_cast<int>(std::ceil(height / cell)) + 2;
  const int gw = static_cast<int>(std::ceil(width / cell)) + 2;
  std::vector<float> lattice(static_cast<std::size_t>(gh) * gw);
  for (auto& v : lattice) v = static_cast<float>(rng.uniform(-1, 1));
  std::vector<float> out(static_cast<std::size_t>(height) * width);
  for (int r = 0; r < height; ++r) {
    const double fy = r / cell;
    const int y0 = static_cast<int>(fy);
    double ty = fy - y0;
    ty = ty * ty * (3 - 2 * ty);
    for (int c = 0; c < width; ++c) {
      const double fx = c / cell;
      const int x0 = static_cast<int>(fx);
      double tx = fx - x0;
      tx = tx * tx * (3 - 2 * tx);
      const float* row0 = &lattice[static_cast<std::size_t>(y0) * gw];
      const float* row1 = row0 + gw;
      const double top = row0[x0] + (row0[x0 + 1] - row0[x0]) * tx;
      const double bot = row1[x0] + (row1[x0 + 1] - row1[x0]) * tx;
      out[static_cast<std::size_t>(r) * width + c] = static_cast<float>(top + (bot - top) * ty);
    }
  }
  return out;
}

}  // namespace mapprior::detail
