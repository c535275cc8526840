#include "mapprior/core/perception.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "mapprior/core/error.h"
#include "noise.h"

namespace mapprior {

namespace {

using detail::Rng;
using detail::smooth_noise;

constexpr double kPi = 3.14159265358979323846;

// One box-filter pass of radius r along rows (stride 1) or columns, clamped borders, by a
// running sum: O(1) per pixel whatever the radius.
void box_pass(const std::vector<float>& in, std::vector<float>& out, int height, int width, int r,
              bool rows) {
  const int lines = rows ? height : width, len = rows ? width : height;
  const std::size_t step = rows ? 1 : static_cast<std::size_t>(width);
  const float inv = 1.0f / (2 * r + 1);
  for (int l = 0; l < lines; ++l) {
    const std::size_t base = rows ? static_cast<std::size_t>(l) * width : static_cast<std::size_t>(l);
    auto at = [&](int i) { return in[base + static_cast<std::size_t>(std::clamp(i, 0, len - 1)) * step]; };
    double acc = 0;
    for (int i = -r; i <= r; ++i) acc += at(i);
    for (int i = 0; i < len; ++i) {
      out[base + static_cast<std::size_t>(i) * step] = static_cast<float>(acc * inv);
      acc += at(i + r + 1) - at(i - r);
    }
  }
}

// Separable Gaussian blur with clamped borders; sigma < 0.3 px is the identity. Wide kernels
// (sigma > 2.5) are three box passes of the same variance, as fast for any width.
std::vector<float> gaussian_blur(const std::vector<float>& in, int height, int width,
                                 double sigma) {
  if (sigma < 0.3) return in;
  if (sigma > 2.5) {
    // Three boxes of radius r have variance 3 * ((2r + 1)^2 - 1) / 12 = r (r + 1).
    const int r = std::max(1, static_cast<int>(std::lround((-1 + std::sqrt(1 + 4 * sigma * sigma)) / 2)));
    std::vector<float> a = in, b(in.size());
    for (int k = 0; k < 3; ++k) {
      box_pass(a, b, height, width, r, true);
      box_pass(b, a, height, width, r, false);
    }
    return a;
  }
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  std::vector<float> k(2 * radius + 1);
  double sum = 0;
  for (int i = -radius; i <= radius; ++i) sum += k[i + radius] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (auto& v : k) v = static_cast<float>(v / sum);
  std::vector<float> tmp(in.size()), out(in.size());
  for (int r = 0; r < height; ++r) {
    const float* src = &in[static_cast<std::size_t>(r) * width];
    float* dst = &tmp[static_cast<std::size_t>(r) * width];
    for (int c = 0; c < width; ++c) {
      float acc = 0;
      for (int i = -radius; i <= radius; ++i)
        acc += k[i + radius] * src[std::clamp(c + i, 0, width - 1)];
      dst[c] = acc;
    }
  }
  for (int r = 0; r < height; ++r) {
    float* dst = &out[static_cast<std::size_t>(r) * width];
    for (int c = 0; c < width; ++c) {
      float acc = 0;
      for (int i = -radius; i <= radius; ++i)
        acc += k[i + radius] * tmp[static_cast<std::size_t>(std::clamp(r + i, 0, height - 1)) * width + c];
      dst[c] = acc;
    }
  }
  return out;
}

bool is_paint(int c) {
  return c == static_cast<int>(LayoutClass::kPedCrossing) ||
         c == static_cast<int>(LayoutClass::kStopLine) ||
         c == static_cast<int>(LayoutClass::kDivider);
}

bool is_area(int c) {
  return c == static_cast<int>(LayoutClass::kDrivable) ||
         c == static_cast<int>(LayoutClass::kWalkway) ||
         c == static_cast<int>(LayoutClass::kCarpark);
}

double lerp(double a, double b, double t) { return a + (b - a) * t; }

}  // namespace

const std::vector<std::string>& PerceptionParams::preset_names() {
  static const std::vector<std::string> names{"camera", "lidar", "fused"};
  return names;
}

PerceptionParams PerceptionParams::preset(const std::string& name) {
  PerceptionParams p;
  p.name = name;
  if (name == "lidar") {
    // Sharp geometry near the ego, paint barely visible (lidar intensity), sparse far away,
    // strong occlusion shadows.
    p.max_range_m = 55;
    p.jitter_near_px = 0.8, p.jitter_far_px = 2.5;
    p.blur_near_px = 0.5, p.blur_far_px = 2.0;
    p.sharpness_near = 6, p.sharpness_far = 2.0;
    p.temperature = 0.8;  // over-confident, as BEV networks trained with BCE tend to be
    p.logit_noise = 0.8;
    p.paint_keep = {1, 0.35, 1, 0.35, 1, 0.35};
    p.class_bias = {0, -1.2, -0.3, -1.2, -0.3, -1.2};
    p.obstacles = 8;
    p.sparse_from_m = 25, p.sparse_drop_far = 0.6;
    p.false_positive_blobs = 2;
  } else if (name == "camera") {
    // Range smear: sharp near, blurred and unsure far; fair paint; fewer holes.
    p.max_range_m = 50;
    p.jitter_near_px = 1.0, p.jitter_far_px = 4.0;
    p.blur_near_px = 0.7, p.blur_far_px = 5.0;
    p.sharpness_near = 5, p.sharpness_far = 1.2;
    p.temperature = 1.0;
    p.logit_noise = 0.7;
    p.paint_keep = {1, 0.75, 1, 0.75, 1, 0.75};
    p.class_bias = {0, -0.4, 0, -0.4, 0, -0.4};
    p.obstacles = 5;
    p.sparse_from_m = 55, p.sparse_drop_far = 0;
    p.false_positive_blobs = 2;
  } else if (name == "fused") {
    p.max_range_m = 55;
    p.jitter_near_px = 0.7, p.jitter_far_px = 2.0;
    p.blur_near_px = 0.5, p.blur_far_px = 2.0;
    p.sharpness_near = 6, p.sharpness_far = 2.5;
    p.temperature = 0.9;
    p.logit_noise = 0.6;
    p.paint_keep = {1, 0.8, 1, 0.8, 1, 0.8};
    p.class_bias = {0, -0.3, 0, -0.3, 0, -0.3};
    p.obstacles = 5;
    p.sparse_from_m = 35, p.sparse_drop_far = 0.25;
    p.false_positive_blobs = 1;
  } else {
    throw InputError("unknown perception preset '" + name + "': use camera, lidar or fused");
  }
  return p;
}

void PerceptionParams::check() const {
  auto fail = [&](const std::string& m) { throw InputError("perception preset " + name + ": " + m); };
  if (!(max_range_m > 0)) fail("max_range_m must be > 0");
  if (jitter_near_px < 0 || jitter_far_px < 0) fail("jitter must be >= 0 px");
  if (blur_near_px < 0 || blur_far_px < 0) fail("blur must be >= 0 px");
  if (!(temperature > 0)) fail("temperature must be > 0");
  for (double k : paint_keep)
    if (k < 0 || k > 1) fail("paint_keep must be in [0, 1]");
  if (obstacles < 0 || false_positive_blobs < 0) fail("obstacles and blobs must be >= 0");
  if (sparse_drop_far < 0 || sparse_drop_far > 1) fail("sparse_drop_far must be in [0, 1]");
}

Perception simulate_perception(const std::uint8_t* gt, int height, int width,
                               const PerceptionParams& params, std::uint64_t seed,
                               double ego_col, double ego_row, double resolution) {
  params.check();
  if (height <= 0 || width <= 0) throw InputError("perception: the ground truth is empty");
  const std::size_t n = static_cast<std::size_t>(height) * width;
  if (ego_col < 0) ego_col = width / 2.0;
  if (ego_row < 0) ego_row = height / 2.0;
  const double range_px = params.max_range_m / resolution;
  const double px_per_96m = 96.0 / resolution;
  const double area_windows = static_cast<double>(n) / (px_per_96m * px_per_96m);
  Rng rng(seed);

  Perception out;
  out.width = width, out.height = height;
  out.prob.assign(kNumClasses * n, 0.f);
  out.visibility.assign(n, 1.f);
  out.range.assign(n, 0.f);
  std::vector<float> t(n);  // range fraction in [0, 1]
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const double d = std::hypot(c + 0.5 - ego_col, r + 0.5 - ego_row) / range_px;
      const std::size_t i = static_cast<std::size_t>(r) * width + c;
      out.range[i] = static_cast<float>(std::min(d, 1.5));
      t[i] = static_cast<float>(std::min(d, 1.0));
    }

  // Visibility: range limit, occlusion shadows behind obstacles, lidar's sparse far returns.
  struct Obstacle { double angle, half_width, dist; };
  std::vector<Obstacle> obstacles;
  for (int k = 0; k < params.obstacles; ++k) {
    const double dist_m = rng.uniform(4, 0.55 * params.max_range_m);
    const double radius_m = rng.uniform(1.0, 3.0);
    obstacles.push_back({rng.uniform(-kPi, kPi), std::atan2(radius_m, dist_m),
                         (dist_m + radius_m) / resolution});
  }
  const int block = 8;
  const int bw = (width + block - 1) / block, bh = (height + block - 1) / block;
  std::vector<double> block_u(static_cast<std::size_t>(bw) * bh);
  for (auto& u : block_u) u = rng.uniform();
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * width + c;
      const double dx = c + 0.5 - ego_col, dy = r + 0.5 - ego_row;
      const double d = std::hypot(dx, dy);
      bool seen = d <= range_px;
      const double a = std::atan2(dy, dx);
      for (const auto& o : obstacles) {
        double da = std::fabs(a - o.angle);
        if (da > kPi) da = 2 * kPi - da;
        if (d > o.dist && da < o.half_width) seen = false;
      }
      const double d_m = d * resolution;
      if (seen && params.sparse_drop_far > 0 && d_m > params.sparse_from_m) {
        const double f = std::min(1.0, (d_m - params.sparse_from_m) /
                                           std::max(1e-6, params.max_range_m - params.sparse_from_m));
        if (block_u[static_cast<std::size_t>(r / block) * bw + c / block] < f * params.sparse_drop_far)
          seen = false;
      }
      out.visibility[i] = seen ? 1.f : 0.f;
    }
  const std::vector<float> vis_soft = gaussian_blur(out.visibility, height, width, 1.5);

  // One displacement field for every class (a misregistered frame moves all layers together).
  const auto jx = smooth_noise(rng, height, width, 14);
  const auto jy = smooth_noise(rng, height, width, 14);

  std::vector<float> s(n), logit(n);
  for (int cls = 0; cls < kNumClasses; ++cls) {
    const std::uint8_t* g = gt + cls * n;
    // 1. jitter
    for (int r = 0; r < height; ++r)
      for (int c = 0; c < width; ++c) {
        const std::size_t i = static_cast<std::size_t>(r) * width + c;
        const double amp = lerp(params.jitter_near_px, params.jitter_far_px, t[i]);
        const int sc = std::clamp(static_cast<int>(std::lround(c + amp * jx[i])), 0, width - 1);
        const int sr = std::clamp(static_cast<int>(std::lround(r + amp * jy[i])), 0, height - 1);
        s[i] = g[static_cast<std::size_t>(sr) * width + sc] ? 1.f : 0.f;
      }
    // 2. paint fragments
    const double keep = params.paint_keep[cls];
    if (is_paint(cls) && keep < 1) {
      const auto frag = smooth_noise(rng, height, width, 5);
      const float cut = static_cast<float>(1 - 2 * keep);  // noise is roughly uniform in [-1, 1]
      for (std::size_t i = 0; i < n; ++i)
        if (frag[i] < cut) s[i] = 0;
    }
    // 3. range-dependent blur, and the heavy smear that stands in for unseen evidence
    const auto near = gaussian_blur(s, height, width, params.blur_near_px);
    const auto far = gaussian_blur(s, height, width, params.blur_far_px);
    const auto smear = gaussian_blur(s, height, width, 8.0);
    // 4. logits
    const auto noise = smooth_noise(rng, height, width, 10);
    for (std::size_t i = 0; i < n; ++i) {
      const double blurred = lerp(near[i], far[i], t[i]);
      const double sharp = lerp(params.sharpness_near, params.sharpness_far, t[i]);
      logit[i] = static_cast<float>(sharp * (2 * blurred - 1) + params.class_bias[cls] +
                                    params.logit_noise * noise[i]);
    }
    if (is_area(cls)) {
      const int blobs = rng.poisson(params.false_positive_blobs * area_windows / 3.0);
      for (int b = 0; b < blobs; ++b) {
        const double bx = rng.uniform(0, width), by = rng.uniform(0, height);
        const double rad = rng.uniform(3, 10);  // px
        const double amp = rng.uniform(4, 9);
        const int r0 = std::max(0, static_cast<int>(by - 3 * rad)), r1 = std::min(height, static_cast<int>(by + 3 * rad) + 1);
        const int c0 = std::max(0, static_cast<int>(bx - 3 * rad)), c1 = std::min(width, static_cast<int>(bx + 3 * rad) + 1);
        for (int r = r0; r < r1; ++r)
          for (int c = c0; c < c1; ++c) {
            const double d2 = ((c - bx) * (c - bx) + (r - by) * (r - by)) / (rad * rad);
            logit[static_cast<std::size_t>(r) * width + c] += static_cast<float>(amp * std::exp(-0.5 * d2));
          }
      }
    }
    // 5. unseen pixels: a low, smeared guess; calibration temperature; probability
    float* p = out.prob.data() + cls * n;
    for (std::size_t i = 0; i < n; ++i) {
      const double unseen = params.unseen_logit + params.class_bias[cls] + 2.0 * smear[i];
      const double l = lerp(unseen, logit[i], vis_soft[i]) / params.temperature;
      p[i] = static_cast<float>(1.0 / (1.0 + std::exp(-l)));
    }
  }
  return out;
}

}  // namespace mapprior
