#include "mapprior/core/sketch.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "mapprior/core/classes.h"
#include "mapprior/core/error.h"
#include "noise.h"

namespace mapprior {

void SketchParams::check() const {
  auto fail = [](const std::string& what) { throw InputError("sketch: " + what); };
  if (!(corridor_m > 0 && corridor_m <= 50)) fail("corridor_m must be in (0, 50] m");
  if (!(spur_m >= 0 && spur_m <= 100)) fail("spur_m must be in [0, 100] m");
  if (!(drop_max >= 0 && drop_max <= 1)) fail("drop_max must be in [0, 1]");
  if (!(drop_scale_m > 0)) fail("drop_scale_m must be > 0");
}

int road_width_class(double half_width_m) {
  int k = 0;
  while (k + 1 < kRoadWidthClasses && half_width_m >= kRoadWidthFrom_m[k + 1]) ++k;
  return k;
}

namespace {
// Squared distance transform of one line (Felzenszwalb and Huttenlocher's lower envelope of
// parabolas): d[i] = min_j f[j] + (i - j)^2.
void edt_1d(const std::vector<double>& f, std::vector<double>& d, std::vector<int>& v,
            std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  constexpr double kInf = 1e20;
  int k = 0;
  v[0] = 0;
  z[0] = -kInf;
  z[1] = kInf;
  for (int q = 1; q < n; ++q) {
    auto cross = [&](int p) { return ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p)); };
    double s = cross(v[k]);
    while (s <= z[k]) s = cross(v[--k]);  // z[0] = -inf ends it
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const double dq = q - v[k];
    d[q] = dq * dq + f[v[k]];
  }
}
}  // namespace

std::vector<float> distance_to_off(const BinaryMask& mask) {
  const int W = mask.width, H = mask.height;
  constexpr double kFar = 1e12;
  std::vector<double> g(static_cast<std::size_t>(W) * H);
  const int n = std::max(W, H);
  std::vector<double> f(n), d(n), z(n + 1);
  std::vector<int> v(n);
  // Columns first, then rows, each a 1-D squared transform of the previous pass.
  for (int c = 0; c < W; ++c) {
    f.resize(H), d.resize(H);
    for (int r = 0; r < H; ++r) f[r] = mask.at(r, c) ? kFar : 0.0;
    edt_1d(f, d, v, z);
    for (int r = 0; r < H; ++r) g[static_cast<std::size_t>(r) * W + c] = d[r];
  }
  std::vector<float> out(g.size());
  f.resize(W), d.resize(W);
  for (int r = 0; r < H; ++r) {
    for (int c = 0; c < W; ++c) f[c] = g[static_cast<std::size_t>(r) * W + c];
    edt_1d(f, d, v, z);
    for (int c = 0; c < W; ++c)
      out[static_cast<std::size_t>(r) * W + c] = static_cast<float>(std::sqrt(std::min(d[c], kFar)));
  }
  return out;
}

BinaryMask road_centre_lines(const BinaryMask& road, double spur_px) {
  return thin_padded(road, 8, spur_px);
}

BinaryMask corridors(const BinaryMask& lines, double radius_px) {
  BinaryMask out(lines.width, lines.height);
  const int R = static_cast<int>(std::floor(radius_px));
  const double r2 = radius_px * radius_px;
  // The disc's half width per row offset, once.
  std::vector<int> half(static_cast<std::size_t>(2 * R + 1));
  for (int dy = -R; dy <= R; ++dy)
    half[dy + R] = static_cast<int>(std::floor(std::sqrt(std::max(0.0, r2 - dy * dy))));
  for (int r = 0; r < lines.height; ++r)
    for (int c = 0; c < lines.width; ++c) {
      if (!lines.at(r, c)) continue;
      for (int dy = -R; dy <= R; ++dy) {
        const int rr = r + dy;
        if (rr < 0 || rr >= out.height) continue;
        const int c0 = std::max(0, c - half[dy + R]), c1 = std::min(out.width - 1, c + half[dy + R]);
        std::fill(out.data.begin() + static_cast<std::ptrdiff_t>(rr) * out.width + c0,
                  out.data.begin() + static_cast<std::ptrdiff_t>(rr) * out.width + c1 + 1, 1);
      }
    }
  return out;
}

void draw_corridor(BinaryMask& mask, const Vec2& a, const Vec2& b, double radius_px) {
  const double x0 = std::min(a.x(), b.x()) - radius_px, x1 = std::max(a.x(), b.x()) + radius_px;
  const double y0 = std::min(a.y(), b.y()) - radius_px, y1 = std::max(a.y(), b.y()) + radius_px;
  const int c0 = std::max(0, static_cast<int>(std::floor(x0))), c1 = std::min(mask.width - 1, static_cast<int>(std::floor(x1)));
  const int r0 = std::max(0, static_cast<int>(std::floor(y0))), r1 = std::min(mask.height - 1, static_cast<int>(std::floor(y1)));
  const Vec2 d = b - a;
  const double len2 = d.squaredNorm(), r2 = radius_px * radius_px;
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      const Vec2 p(c + 0.5, r + 0.5);
      const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
      if ((p - (a + t * d)).squaredNorm() <= r2) mask.at(r, c) = 1;
    }
}

std::vector<float> simulate_sketch(const std::uint8_t* gt, int height, int width,
                                   const SketchParams& params, std::uint64_t seed,
                                   double resolution) {
  params.check();
  const std::size_t plane = static_cast<std::size_t>(height) * width;
  const std::uint8_t* drivable = gt + static_cast<std::size_t>(LayoutClass::kDrivable) * plane;
  BinaryMask road(width, height);
  for (std::size_t i = 0; i < plane; ++i) road.data[i] = drivable[i] ? 1 : 0;
  BinaryMask lines = road_centre_lines(road, params.spur_m / resolution);
  detail::Rng rng(seed);
  const double threshold = rng.uniform(0, params.drop_max);
  if (threshold > 0) {
    // Noise in [-1, 1] mapped to [0, 1]: the dropped share of the lines is about `threshold`.
    const auto field = detail::smooth_noise(rng, height, width, params.drop_scale_m / resolution);
    for (std::size_t i = 0; i < plane; ++i)
      if (lines.data[i] && 0.5 * (field[i] + 1) < threshold) lines.data[i] = 0;
  }
  BinaryMask corr(width, height);
  if (!params.widths) {
    corr = corridors(lines, params.corridor_m / resolution);
  } else {
    // Each centre-line pixel's class from the road's half width there; a corridor per class.
    const auto dist = distance_to_off(road);
    std::vector<BinaryMask> by_class(kRoadWidthClasses, BinaryMask(width, height));
    for (std::size_t i = 0; i < plane; ++i)
      if (lines.data[i]) by_class[road_width_class(dist[i] * resolution)].data[i] = 1;
    for (int k = 0; k < kRoadWidthClasses; ++k) {
      if (by_class[k].count() == 0) continue;
      const BinaryMask ck = corridors(by_class[k], kRoadWidthCorridor_m[k] / resolution);
      for (std::size_t i = 0; i < plane; ++i) corr.data[i] |= ck.data[i];
    }
  }
  std::vector<float> out(plane * kNumClasses, 0.0f);
  float* d = out.data() + static_cast<std::size_t>(LayoutClass::kDrivable) * plane;
  for (std::size_t i = 0; i < plane; ++i) d[i] = corr.data[i] ? 1.0f : 0.0f;
  return out;
}

}  // namespace mapprior
