#include "mapprior/model/frontier_sampler.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/progress.h"

namespace mapprior {

std::pair<int, int> dihedral_source(int d, int n, int r, int c) {
  const int m = n - 1;
  switch (d) {
    case 0: return {r, c};
    case 1: return {c, m - r};
    case 2: return {m - r, m - c};
    case 3: return {m - c, r};
    case 4: return {c, r};
    case 5: return {r, m - c};
    case 6: return {m - c, m - r};
    case 7: return {m - r, c};
    default: throw InputError("dihedral transform index must be 0..7, not " + std::to_string(d));
  }
}

std::vector<std::int64_t> dihedral_permutation(int d, int n) {
  std::vector<std::int64_t> perm(static_cast<std::size_t>(n) * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      auto [sr, sc] = dihedral_source(d, n, r, c);
      perm[static_cast<std::size_t>(r) * n + c] = static_cast<std::int64_t>(sr) * n + sc;
    }
  return perm;
}

long unknown_before_known(const std::vector<std::uint8_t>& known) {
  long unknown = 0, pairs = 0;
  for (std::uint8_t k : known) {
    if (k) pairs += unknown;
    else ++unknown;
  }
  return pairs;
}

int best_dihedral(const std::vector<std::uint8_t>& known, int n, long* cost) {
  int best = 0;
  long best_cost = -1;
  std::vector<std::uint8_t> scan(known.size());
  for (int d = 0; d < 8; ++d) {
    auto perm = dihedral_permutation(d, n);
    for (std::size_t i = 0; i < perm.size(); ++i) scan[i] = known[perm[i]];
    long c = unknown_before_known(scan);
    if (best_cost < 0 || c < best_cost) {
      best_cost = c;
      best = d;
    }
  }
  if (cost) *cost = best_cost;
  return best;
}

void FrontierOptions::check() const {
  if (!(step > 0)) throw InputError("--step must be > 0 metres");
  if (!(width > 0)) throw InputError("--width must be > 0 metres");
  if (width > 2000) throw InputError("--width must be <= 2000 metres");
  sampling.check();
  if (tile < 1 || margin < 0 || tile - 2 * margin < 1)
    throw InputError("decoding tile (" + std::to_string(tile) + ") must exceed twice the margin (" +
                     std::to_string(margin) + ")");
}

namespace {
std::int64_t token_col(double x, double t) { return static_cast<std::int64_t>(std::floor(x / t)); }
std::int64_t token_row(double y, double t) { return static_cast<std::int64_t>(std::floor(-y / t)); }
Vec2 token_centre(std::int64_t col, std::int64_t row, double t) {
  return {(static_cast<double>(col) + 0.5) * t, -(static_cast<double>(row) + 0.5) * t};
}
}  // namespace

TokenStrip strip_tokens(const Route& route, double width, double t) {
  if (!(width > 0) || !(t > 0)) throw InputError("strip: width and token size must be > 0");
  TokenStrip strip;
  auto add = [&](std::int64_t col, std::int64_t row) {
    if (strip.mask.known(col, row)) return;
    strip.mask.set(col, row, 1);
    strip.order.push_back({col, row});
  };
  const double h = width / 2;
  const auto& p = route.points();
  struct Cand {
    double along;
    std::int64_t col, row;
  };
  std::vector<Cand> cands;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    const Vec2 a = p[i], b = p[i + 1], ab = b - a;
    const double len2 = ab.squaredNorm();
    const double x0 = std::min(a.x(), b.x()) - h, x1 = std::max(a.x(), b.x()) + h;
    const double y0 = std::min(a.y(), b.y()) - h, y1 = std::max(a.y(), b.y()) + h;
    cands.clear();
    for (std::int64_t row = token_row(y1, t); row <= token_row(y0, t); ++row)
      for (std::int64_t col = token_col(x0, t); col <= token_col(x1, t); ++col) {
        Vec2 q = token_centre(col, row, t);
        double u = len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        if ((q - (a + ab * u)).norm() <= h) cands.push_back({u, col, row});
      }
    std::sort(cands.begin(), cands.end(), [](const Cand& x, const Cand& y) {
      if (x.along != y.along) return x.along < y.along;
      return x.row != y.row ? x.row < y.row : x.col < y.col;
    });
    // The tokens the route itself crosses come first, so a narrow width never leaves a gap.
    for (double s = 0; s <= std::sqrt(len2); s += t / 2) {
      Vec2 q = len2 > 0 ? Vec2(a + ab * (s / std::sqrt(len2))) : a;
      add(token_col(q.x(), t), token_row(q.y(), t));
    }
    for (const Cand& c : cands) add(c.col, c.row);
  }
  add(token_col(p.back().x(), t), token_row(p.back().y(), t));
  return strip;
}

double sampled_strip_width(double width, double token_size) {
  return width + token_size * std::sqrt(2.0);
}

FrontierSampler::FrontierSampler(VQAutoencoder prior, TokenTransformer sampler)
    : prior_(std::move(prior)), sampler_(std::move(sampler)) {
  const PriorConfig& pc = prior_->config();
  const TransformerConfig& tc = sampler_->config();
  if (tc.vocab_size != pc.codebook_size)
    throw ModelError("the sampler's codebook size (" + std::to_string(tc.vocab_size) +
                     ") does not match the prior's (" + std::to_string(pc.codebook_size) +
                     "); use the sampler trained on this prior (mapprior train sampler --prior ...)");
  if (tc.window != pc.latent_size())
    throw ModelError("the sampler's window (" + std::to_string(tc.window) +
                     " tokens) does not match the prior's latent grid (" +
                     std::to_string(pc.latent_size()) + "); use the sampler trained on this prior");
  if (tc.orders < 8)
    throw ModelError("the sampler knows " + std::to_string(tc.orders) +
                     " scan orders; the frontier sampler needs all 8 dihedral orders");
  if (tc.cond_length > 0 || tc.feature_channels > 0)
    throw ModelError("this sampler needs condition tokens or features; the frontier sampler "
                     "runs unconditional samplers only");
  window_ = tc.window;
  ppt_ = pc.image_size / pc.latent_size();
  prior_->eval();
  sampler_->eval();
  // The code of empty ground: what the prior encodes an all-absent window to (most common code).
  torch::NoGradGuard ng;
  auto idx = prior_->encode(torch::zeros({1, pc.in_channels, pc.image_size, pc.image_size}));
  empty_code_ = static_cast<std::int32_t>(std::get<0>(torch::mode(idx.flatten())).item<long>());
}

long FrontierSampler::sample_window(TokenCanvas& canvas, std::int64_t col0, std::int64_t row0,
                                    const std::vector<std::uint8_t>& need,
                                    const SamplingOptions& sampling, torch::Generator& gen,
                                    long* fed) {
  c10::InferenceMode inference;
  const int n = window_;
  std::vector<std::int32_t> w = canvas.window(col0, row0, n);
  std::vector<std::uint8_t> known(w.size());
  for (std::size_t i = 0; i < w.size(); ++i) known[i] = w[i] != TokenCanvas::kUnknown;
  const int d = best_dihedral(known, n);
  const auto perm = dihedral_permutation(d, n);
  std::vector<std::int32_t> scan(w.size());
  long last = -1;
  for (std::size_t i = 0; i < perm.size(); ++i) {
    scan[i] = w[perm[i]];
    if (need[perm[i]] && scan[i] == TokenCanvas::kUnknown) last = static_cast<long>(i);
  }
  if (last < 0) return 0;

  KVCache cache;
  auto order = torch::full({1}, d, torch::kLong);
  torch::Tensor logits = sampler_->start(cache, order);  // predicts scan[0]
  long sampled = 0, t = 0;
  while (t <= last) {
    if (scan[t] != TokenCanvas::kUnknown) {
      // Feed the run of known tokens at once; the last row predicts the next position.
      long u = t;
      while (u < last && scan[u] != TokenCanvas::kUnknown) ++u;
      std::vector<std::int64_t> run(scan.begin() + t, scan.begin() + u);
      auto out = sampler_->extend(cache, torch::tensor(run).view({1, -1}), t);
      logits = out.select(1, out.size(1) - 1);
      if (fed) *fed += u - t;
      t = u;
      continue;
    }
    auto tok = sample_logits(logits, sampling, gen);
    scan[t] = static_cast<std::int32_t>(tok.item<long>());
    ++sampled;
    if (t < last) logits = sampler_->step(cache, tok, t);
    ++t;
  }
  // Back to the canvas's orientation; only the sampled tokens are new.
  std::vector<std::int32_t> out(w.size(), TokenCanvas::kUnknown);
  for (std::size_t i = 0; i < perm.size(); ++i)
    if (w[perm[i]] == TokenCanvas::kUnknown) out[perm[i]] = scan[i];
  canvas.set_window(col0, row0, n, out);
  return sampled;
}

FrontierStats FrontierSampler::sample(const Route& route, TokenCanvas& canvas,
                                      const FrontierOptions& opt) {
  opt.check();
  const auto t0 = std::chrono::steady_clock::now();
  const double t = token_size();
  TokenStrip strip = strip_tokens(route, sampled_strip_width(opt.width, t), t);
  torch::Generator gen = make_generator(opt.seed);
  FrontierStats st;
  const int n = window_;
  auto run_window = [&](std::int64_t col0, std::int64_t row0) {
    std::vector<std::uint8_t> need(static_cast<std::size_t>(n) * n);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c)
        need[static_cast<std::size_t>(r) * n + c] = strip.mask.known(col0 + c, row0 + r);
    long s = sample_window(canvas, col0, row0, need, opt.sampling, gen, &st.fed);
    st.sampled += s;
    if (s > 0) ++st.windows;
    return s > 0;
  };
  std::vector<double> centres;
  for (long k = 0;; ++k) {
    double s = static_cast<double>(k) * opt.step;
    if (s > route.length() + 1e-9) break;
    centres.push_back(s);
  }
  if (route.length() - centres.back() > 1e-6) centres.push_back(route.length());
  Progress bar("sampling", centres.size(), "windows");
  for (double s : centres) {
    Vec2 p = route.point_at(s);
    run_window(token_col(p.x(), t) - n / 2, token_row(p.y(), t) - n / 2);
    bar.tick();
  }
  bar.finish();
  // Strip tokens the route's windows did not reach (a width wider than a window, sharp bends):
  // windows centred on them, in route order, grow the frontier outwards.
  for (const TokenCoord& c : strip.order)
    if (!canvas.known(c.col, c.row) && run_window(c.col - n / 2, c.row - n / 2)) ++st.cleanup_windows;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

void FrontierSampler::decode_tiles(const TokenCanvas& canvas, const TokenStrip& strip,
                                   const FrontierOptions& opt,
                                   const std::function<void(const DecodedTile&)>& sink) {
  opt.check();
  if (strip.order.empty()) return;
  c10::InferenceMode inference;
  TokenCoord lo = strip.order[0], hi = strip.order[0];
  for (const auto& c : strip.order) {
    lo = {std::min(lo.col, c.col), std::min(lo.row, c.row)};
    hi = {std::max(hi.col, c.col), std::max(hi.row, c.row)};
  }
  const int core = opt.tile - 2 * opt.margin, m = opt.margin, T = opt.tile;
  const int C = prior_->config().in_channels;
  std::vector<std::pair<std::int64_t, std::int64_t>> tiles;
  for (std::int64_t r0 = lo.row; r0 <= hi.row; r0 += core)
    for (std::int64_t c0 = lo.col; c0 <= hi.col; c0 += core) {
      bool any = false;
      for (int r = 0; r < core && !any; ++r)
        for (int c = 0; c < core && !any; ++c) any = strip.mask.known(c0 + c, r0 + r);
      if (any) tiles.emplace_back(c0, r0);
    }
  Progress bar("decoding", tiles.size(), "tiles");
  auto idx = torch::empty({1, T, T}, torch::kLong);
  for (auto [c0, r0] : tiles) {
    auto a = idx.accessor<long, 3>();
    for (int r = 0; r < T; ++r)
      for (int c = 0; c < T; ++c) {
        std::int32_t v = canvas.get(c0 - m + c, r0 - m + r);
        a[0][r][c] = v == TokenCanvas::kUnknown ? empty_code_ : v;
      }
    auto logits = prior_->decode_indices(idx);  // [1, C, T * ppt, T * ppt]
    DecodedTile tile;
    tile.col0 = c0;
    tile.row0 = r0;
    tile.cols = static_cast<int>(std::min<std::int64_t>(core, hi.col + 1 - c0));
    tile.rows = static_cast<int>(std::min<std::int64_t>(core, hi.row + 1 - r0));
    tile.pixels_per_token = ppt_;
    auto crop = logits[0]
                    .slice(1, m * ppt_, (m + tile.rows) * ppt_)
                    .slice(2, m * ppt_, (m + tile.cols) * ppt_);
    auto bytes = (crop > 0).to(torch::kUInt8).mul_(255).contiguous();
    tile.layers.assign(bytes.data_ptr<std::uint8_t>(), bytes.data_ptr<std::uint8_t>() + bytes.numel());
    (void)C;
    sink(tile);
    bar.tick();
  }
  bar.finish();
}

LayoutRaster FrontierSampler::decode(const TokenCanvas& canvas, const Route& route,
                                     const FrontierOptions& opt) {
  const double t = token_size();
  TokenStrip strip = strip_tokens(route, sampled_strip_width(opt.width, t), t);
  TokenCoord lo = strip.order[0], hi = strip.order[0];
  for (const auto& c : strip.order) {
    lo = {std::min(lo.col, c.col), std::min(lo.row, c.row)};
    hi = {std::max(hi.col, c.col), std::max(hi.row, c.row)};
  }
  const long W = (hi.col - lo.col + 1) * ppt_, H = (hi.row - lo.row + 1) * ppt_;
  if (W * H > 2'000'000'000L / kNumClasses)
    throw InputError("the route's bounding box (" + std::to_string(W) + " x " + std::to_string(H) +
                     " px) is too large for one raster; use a shorter or straighter route");
  LayoutRaster out(static_cast<int>(W), static_cast<int>(H),
                   GeoReference::local(static_cast<double>(lo.col) * t, -static_cast<double>(lo.row) * t));
  // Mapped pixels: centre within width / 2 of the route. Segments are cut into pieces of at most
  // 16 m so each piece scans only the pixels near it.
  auto& valid = out.valid();
  valid.assign(out.plane_size(), 0);
  const double h = opt.width / 2, res = out.geo.resolution;
  const auto& pts = route.points();
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const Vec2 p0 = pts[i], p1 = pts[i + 1];
    const int pieces = std::max(1, static_cast<int>(std::ceil((p1 - p0).norm() / 16.0)));
    for (int k = 0; k < pieces; ++k) {
      const Vec2 a = p0 + (p1 - p0) * (static_cast<double>(k) / pieces);
      const Vec2 b = p0 + (p1 - p0) * (static_cast<double>(k + 1) / pieces);
      const Vec2 ab = b - a;
      const double len2 = ab.squaredNorm();
      auto pa = out.geo.world_to_pixel(std::min(a.x(), b.x()) - h, std::max(a.y(), b.y()) + h);
      auto pb = out.geo.world_to_pixel(std::max(a.x(), b.x()) + h, std::min(a.y(), b.y()) - h);
      const long c0 = std::max(0L, static_cast<long>(std::floor(pa.x())));
      const long r0 = std::max(0L, static_cast<long>(std::floor(pa.y())));
      const long c1 = std::min(W - 1, static_cast<long>(std::floor(pb.x())));
      const long r1 = std::min(H - 1, static_cast<long>(std::floor(pb.y())));
      for (long r = r0; r <= r1; ++r)
        for (long c = c0; c <= c1; ++c) {
          const Vec2 q(out.geo.origin_x + (c + 0.5) * res, out.geo.origin_y - (r + 0.5) * res);
          const double u = len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
          if ((q - (a + ab * u)).squaredNorm() <= h * h) valid[static_cast<std::size_t>(r) * W + c] = 1;
        }
    }
  }
  decode_tiles(canvas, strip, opt, [&](const DecodedTile& tile) {
    const int tw = tile.cols * ppt_, th = tile.rows * ppt_;
    const long x0 = (tile.col0 - lo.col) * ppt_, y0 = (tile.row0 - lo.row) * ppt_;
    for (int c = 0; c < kNumClasses; ++c)
      for (int r = 0; r < th; ++r) {
        const std::uint8_t* src = tile.layers.data() + (static_cast<std::size_t>(c) * th + r) * tw;
        for (int x = 0; x < tw; ++x) {
          std::size_t i = static_cast<std::size_t>(y0 + r) * W + (x0 + x);
          if (valid[i]) out.plane(c)[i] = src[x];
        }
      }
  });
  return out;
}

}  // namespace mapprior
