#include "mapprior/model/frontier_sampler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/islands.h"
#include "mapprior/core/log.h"
#include "mapprior/core/map_source.h"
#include "mapprior/core/procedural_route.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/sketch.h"
#include "mapprior/model/refine.h"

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
  if (!(guide_strength >= 0)) throw InputError("--guide-strength must be >= 0");
  if (!(sketch_weight >= 0 && sketch_weight <= 100)) throw InputError("--sketch-weight must be in 0..100");
  if (!(side_streets == 0 || (side_streets >= 10 && side_streets <= 100000)))
    throw InputError("--side-streets must be 0 (none) or 10..100000 metres");
  if (sampling_threads < 0) throw InputError("--sampling-threads must be >= 0");
  if (!(min_island_m2 >= 0 && min_island_m2 <= 10000))
    throw InputError("--min-island must be in 0..10000 m² (0 keeps every island)");
  if (road_width < -1 || road_width >= kRoadWidthClasses)
    throw InputError("road width class must be -1 (drawn per stretch) or 0.." +
                     std::to_string(kRoadWidthClasses - 1));
  if (tile < 1 || margin < 0 || tile - 2 * margin < 1)
    throw InputError("decoding tile (" + std::to_string(tile) + ") must exceed twice the margin (" +
                     std::to_string(margin) + ")");
}

namespace {
// Puts LibTorch's thread count back when it goes out of scope.
struct ThreadsRestorer {
  int before = torch::get_num_threads();
  ~ThreadsRestorer() { torch::set_num_threads(before); }
};
std::int64_t token_col(double x, double t) { return static_cast<std::int64_t>(std::floor(x / t)); }
std::int64_t token_row(double y, double t) { return static_cast<std::int64_t>(std::floor(-y / t)); }
Vec2 token_centre(std::int64_t col, std::int64_t row, double t) {
  return {(static_cast<double>(col) + 0.5) * t, -(static_cast<double>(row) + 0.5) * t};
}
}  // namespace

TokenStrip strip_tokens(const Route& route, double width, double t) {
  if (!(width > 0) || !(t > 0)) throw InputError("strip: width and token size must be > 0");
  TokenStrip strip;
  auto add = [&](std::int64_t col, std::int64_t row, double arc) {
    if (strip.mask.known(col, row)) return;
    strip.mask.set(col, row, 1);
    strip.order.push_back({col, row});
    strip.arc.push_back(arc);
  };
  const double h = width / 2;
  const auto& p = route.points();
  struct Cand {
    double along;
    std::int64_t col, row;
  };
  std::vector<Cand> cands;
  const auto& arcs = route.arc_lengths();
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    const Vec2 a = p[i], b = p[i + 1], ab = b - a;
    const double len = ab.norm();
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
    for (double s = 0; s <= len; s += t / 2) {
      Vec2 q = len2 > 0 ? Vec2(a + ab * (s / len)) : a;
      add(token_col(q.x(), t), token_row(q.y(), t), arcs[i] + s);
    }
    for (const Cand& c : cands) add(c.col, c.row, arcs[i] + c.along * len);
  }
  add(token_col(p.back().x(), t), token_row(p.back().y(), t), route.length());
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
  return sample_windows(canvas, {WindowJob{col0, row0, need}}, sampling, gen, fed)[0];
}

std::vector<long> FrontierSampler::sample_windows(TokenCanvas& canvas,
                                                  const std::vector<WindowJob>& jobs,
                                                  const SamplingOptions& sampling,
                                                  torch::Generator& gen, long* fed) {
  return sample_windows(canvas, jobs, sampling, gen, fed, nullptr);
}

std::vector<long> FrontierSampler::sample_windows(TokenCanvas& canvas,
                                                  const std::vector<WindowJob>& jobs,
                                                  const SamplingOptions& sampling,
                                                  torch::Generator& gen, long* fed,
                                                  Guidance* guidance) {
  c10::InferenceMode inference;
  const int n = window_;
  const std::size_t cells = static_cast<std::size_t>(n) * n;
  // Per window: its codes in scan order (kUnknown where unknown), the scan order, and the last
  // scan position it has to sample; windows with nothing to sample drop out.
  struct Row {
    const WindowJob* job;
    long* sampled;  // this job's count in the result
    std::vector<std::int32_t> w, scan;
    std::vector<std::int64_t> perm;
    int order = 0;
    long last = -1;
  };
  std::vector<long> sampled(jobs.size(), 0);
  std::vector<Row> rows;
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    const WindowJob& job = jobs[j];
    Row r;
    r.job = &job;
    r.sampled = &sampled[j];
    r.w = canvas.window(job.col0, job.row0, n);
    std::vector<std::uint8_t> known(cells);
    for (std::size_t i = 0; i < cells; ++i) known[i] = r.w[i] != TokenCanvas::kUnknown;
    r.order = best_dihedral(known, n);
    r.perm = dihedral_permutation(r.order, n);
    r.scan.resize(cells);
    for (std::size_t i = 0; i < cells; ++i) {
      r.scan[i] = r.w[r.perm[i]];
      if (job.need[r.perm[i]] && r.scan[i] == TokenCanvas::kUnknown) r.last = static_cast<long>(i);
    }
    if (r.last >= 0) rows.push_back(std::move(r));
  }
  if (rows.empty()) return sampled;
  const long B = static_cast<long>(rows.size());
  long end = 0;  // one past the last position any row samples
  for (const Row& r : rows) end = std::max(end, r.last + 1);
  // Position t needs sampling in row b (rows past their last position are padding).
  auto unknown_at = [&](const Row& r, long t) {
    return t <= r.last && r.scan[t] == TokenCanvas::kUnknown;
  };

  // The sketch model's log-probabilities of every window cell, weighted: [B, N, V].
  torch::Tensor sketch_logp;
  if (guidance && guidance->pieces && guidance->sketch_weight > 0) {
    std::vector<SketchCache::Key> origins;
    for (const Row& r : rows) origins.emplace_back(r.job->col0, r.job->row0);
    sketch_logp = sketch_log_probs(*guidance, origins);
  }
  KVCache cache;
  std::vector<std::int64_t> orders(B);
  for (long b = 0; b < B; ++b) orders[b] = rows[b].order;
  torch::Tensor logits = sampler_->start(cache, torch::tensor(orders));  // [B, K], predicts t = 0
  long t = 0;
  while (t < end) {
    // The run [t, u) of positions no row has to sample is fed in one pass.
    long u = t;
    while (u < end && std::none_of(rows.begin(), rows.end(),
                                   [&](const Row& r) { return unknown_at(r, u); }))
      ++u;
    if (u > t) {
      if (u == end) break;  // nothing left to sample
      std::vector<std::int64_t> run(static_cast<std::size_t>(B * (u - t)));
      for (long b = 0; b < B; ++b)
        for (long p = t; p < u; ++p) {
          const bool pad = p > rows[b].last;
          run[b * (u - t) + (p - t)] = pad ? 0 : rows[b].scan[p];
          if (!pad && fed) ++*fed;
        }
      auto out = sampler_->extend(cache, torch::tensor(run).view({B, u - t}), t);
      logits = out.select(1, out.size(1) - 1);
      t = u;
      continue;
    }
    // Some row samples position t: every row draws (one uniform each), the rows that know t
    // keep their code. Route following adds the sketch model's log-probabilities and masks or
    // reweights the codes under the centre line by their drivable share.
    torch::Tensor guided_logits = logits;
    if (guidance) {
      for (long b = 0; guidance->cells && b < B; ++b) {
        if (!unknown_at(rows[b], t)) continue;
        const std::int64_t cell = rows[b].perm[t];
        auto it = guidance->cells->find({rows[b].job->col0 + cell % n, rows[b].job->row0 + cell / n});
        if (it == guidance->cells->end()) continue;
        if (guidance->strength > 0) {
          if (guided_logits.is_same(logits)) guided_logits = logits.clone();
          guided_logits[b].add_(guide_.log_drivable(it->second), guidance->strength);
        } else {
          const torch::Tensor& ok = guide_.allowed(it->second);
          if (!ok.any().item<bool>()) continue;
          if (guided_logits.is_same(logits)) guided_logits = logits.clone();
          guided_logits[b].masked_fill_(ok.logical_not(), -std::numeric_limits<float>::infinity());
        }
        ++guidance->guided;
      }
      if (sketch_logp.defined()) {
        std::vector<std::int64_t> cell(B);
        for (long b = 0; b < B; ++b) {
          cell[b] = rows[b].perm[t];
          if (unknown_at(rows[b], t)) ++guidance->sketched;
        }
        // Rows that know t keep their code whatever is added to their logits.
        guided_logits = guided_logits + sketch_logp.index({torch::arange(B), torch::tensor(cell)});
      }
    }
    auto drawn = sample_logits(guided_logits, sampling, gen).contiguous();
    const auto* d = drawn.data_ptr<std::int64_t>();
    std::vector<std::int64_t> tok(B);
    for (long b = 0; b < B; ++b) {
      Row& r = rows[b];
      if (unknown_at(r, t)) {
        r.scan[t] = static_cast<std::int32_t>(d[b]);
        ++*r.sampled;
      } else if (t <= r.last && fed) {
        ++*fed;
      }
      tok[b] = t <= r.last ? r.scan[t] : 0;
    }
    if (t + 1 < end) logits = sampler_->step(cache, torch::tensor(tok), t);
    ++t;
  }
  // Back to the canvas's orientation; only the sampled tokens are new.
  for (const Row& r : rows) {
    std::vector<std::int32_t> out(cells, TokenCanvas::kUnknown);
    for (std::size_t i = 0; i < cells; ++i)
      if (r.w[r.perm[i]] == TokenCanvas::kUnknown) out[r.perm[i]] = r.scan[i];
    canvas.set_window(r.job->col0, r.job->row0, n, out);
  }
  return sampled;
}

void FrontierSampler::set_sketch_model(TokenTransformer model) {
  check_refine_model(model->config(), prior_->config(), "the sketch model", true);
  sketch_ = std::move(model);
  sketch_->eval();
}

torch::Tensor FrontierSampler::sketch_log_probs(Guidance& g, const std::vector<SketchCache::Key>& origins) {
  constexpr std::size_t kBatch = 16, kKeep = 64;
  SketchCache& c = g.sketch;
  std::vector<SketchCache::Key> todo;
  auto want = [&](const SketchCache::Key& k) {
    if (!c.logp.count(k) && std::find(todo.begin(), todo.end(), k) == todo.end()) todo.push_back(k);
  };
  for (const auto& k : origins) want(k);
  if (!todo.empty()) {
    // Fill the batch with the route windows planned after the first missing one.
    const std::size_t missing = todo.size();
    for (std::size_t m = 0; m < missing && todo.size() < kBatch; ++m) {
      auto it = c.plan_index.find(todo[m]);
      if (it == c.plan_index.end()) continue;
      for (std::size_t i = it->second + 1; i < c.planned.size() && todo.size() < kBatch; ++i)
        want(c.planned[i]);
    }
    ThreadsRestorer threads;
    if (c.threads > 0) torch::set_num_threads(c.threads);
    std::vector<torch::Tensor> sk;
    for (const auto& [col0, row0] : todo) sk.push_back(route_sketch(*g.pieces, col0, row0));
    auto prob = torch::cat(sk, 0);
    auto range = torch::zeros({prob.size(0), 1, prob.size(2), prob.size(3)});
    auto lp = one_step_log_probs(sketch_, prior_, prob, range) * g.sketch_weight;
    for (std::size_t i = 0; i < todo.size(); ++i) {
      c.logp[todo[i]] = lp[static_cast<long>(i)];
      c.order.push_back(todo[i]);
    }
    // Evict the oldest, but never one asked for now.
    for (std::size_t i = 0; c.order.size() > kKeep && i < c.order.size();) {
      const auto k = c.order[i];
      if (std::find(origins.begin(), origins.end(), k) != origins.end()) {
        ++i;
        continue;
      }
      c.logp.erase(k);
      c.order.erase(c.order.begin() + static_cast<std::ptrdiff_t>(i));
    }
  }
  std::vector<torch::Tensor> out;
  for (const auto& k : origins) out.push_back(c.logp.at(k));
  return torch::stack(out, 0);
}

std::vector<FrontierSampler::SketchLine> FrontierSampler::sketch_lines(const Route& route,
                                                                       const FrontierOptions& opt,
                                                                       FrontierStats* st) const {
  std::vector<SketchLine> lines;
  const std::vector<double> shares(std::begin(kRoadWidthShare), std::end(kRoadWidthShare));
  st->route_width_m.assign(kRoadWidthClasses, 0.0);
  if (!opt.sketch_widths) {
    lines.push_back({route.points(), SketchParams{}.corridor_m});
  } else {
    // The route in stretches, each drawn from points 2 m apart (the route's own vertices may be
    // farther apart; corridors of consecutive stretches meet at the shared end point).
    for (const WidthStretch& w : width_stretches(route, shares, opt.seed, opt.road_width)) {
      Polyline p;
      for (double s = w.s0; s < w.s1; s += 2.0) p.push_back(route.point_at(s));
      p.push_back(route.point_at(w.s1));
      if (p.size() >= 2) lines.push_back({std::move(p), kRoadWidthCorridor_m[w.width_class]});
      st->route_width_m[w.width_class] += w.s1 - w.s0;
    }
  }
  if (opt.side_streets > 0) {
    auto side = side_streets(route, opt.side_streets, opt.width / 2 + 16, opt.seed);
    st->side_streets = static_cast<long>(side.size());
    // Each street's class from its own stream, so the route's stretches do not shift them.
    std::mt19937_64 rng(opt.seed * 0xA24BAED4963EE407ull + 31);
    for (auto& p : side) {
      const double u = uniform01(rng);
      const double r = opt.sketch_widths ? kRoadWidthCorridor_m[draw_width_class(shares, u)]
                                         : SketchParams{}.corridor_m;
      lines.push_back({std::move(p), r});
    }
  }
  return lines;
}

FrontierSampler::RoutePieces FrontierSampler::route_pieces(const std::vector<SketchLine>& lines) const {
  const double t = token_size(), piece = t / 2;
  RoutePieces out;
  for (const SketchLine& line : lines) {
    const Polyline& p = line.points;
    for (std::size_t i = 0; i + 1 < p.size(); ++i) {
      const Vec2 a = p[i], d = p[i + 1] - p[i];
      const int k = std::max(1, static_cast<int>(std::ceil(d.norm() / piece)));
      for (int j = 0; j < k; ++j) {
        const Vec2 u = a + d * (static_cast<double>(j) / k), v = a + d * (static_cast<double>(j + 1) / k);
        const Vec2 m = 0.5 * (u + v);
        out[{token_col(m.x(), t), token_row(m.y(), t)}].push_back({u, v, line.radius_m});
      }
    }
  }
  return out;
}

torch::Tensor FrontierSampler::route_sketch(const RoutePieces& pieces, std::int64_t col0,
                                            std::int64_t row0) const {
  const int S = window_ * ppt_;
  const double res = kMetersPerPixel;
  BinaryMask m(S, S);
  // Pieces are at most half a token long: those whose midpoint lies within the widest
  // corridor's radius plus a quarter token of the window are all that can reach it.
  const double t = token_size();
  const double widest = std::max(SketchParams{}.corridor_m, kRoadWidthCorridor_m[kRoadWidthClasses - 1]);
  const std::int64_t pad = static_cast<std::int64_t>(std::ceil((widest + t / 4) / t));
  for (std::int64_t row = row0 - pad; row < row0 + window_ + pad; ++row)
    for (std::int64_t col = col0 - pad; col < col0 + window_ + pad; ++col) {
      auto it = pieces.find({col, row});
      if (it == pieces.end()) continue;
      for (const SketchPiece& q : it->second) {
        auto px = [&](const Vec2& w) {
          return Vec2(w.x() / res - static_cast<double>(col0 * ppt_), -w.y() / res - static_cast<double>(row0 * ppt_));
        };
        draw_corridor(m, px(q.a), px(q.b), q.radius_m / res);
      }
    }
  auto out = torch::zeros({1, kNumClasses, S, S});
  auto d = out[0][static_cast<int>(LayoutClass::kDrivable)];
  std::vector<float> f(m.data.begin(), m.data.end());
  d.copy_(torch::from_blob(f.data(), {S, S}, torch::kFloat));
  return out;
}

FrontierSampler::RouteCells FrontierSampler::route_cells(const Route& route) const {
  const double t = token_size();
  const int sub = guide_.empty() ? 4 : guide_.sub();
  RouteCells cells;
  const double L = route.length(), ds = t / sub / 4;
  for (double s = 0;; s += ds) {
    const Vec2 p = route.point_at(std::min(s, L));
    const std::int64_t col = token_col(p.x(), t), row = token_row(p.y(), t);
    const double fx = p.x() / t - std::floor(p.x() / t), fy = -p.y() / t - std::floor(-p.y() / t);
    const int sc = std::min(sub - 1, static_cast<int>(fx * sub));
    const int sr = std::min(sub - 1, static_cast<int>(fy * sub));
    cells[{col, row}] |= static_cast<std::uint16_t>(1u << (sr * sub + sc));
    if (s >= L) break;
  }
  return cells;
}

FrontierStats FrontierSampler::sample(const Route& route, TokenCanvas& canvas,
                                      const FrontierOptions& opt) {
  opt.check();
  const auto t0 = std::chrono::steady_clock::now();
  ThreadsRestorer threads;
  if (opt.sampling_threads > 0) torch::set_num_threads(opt.sampling_threads);
  const double t = token_size();
  TokenStrip strip = strip_tokens(route, sampled_strip_width(opt.width, t), t);
  torch::Generator gen = make_generator(opt.seed);
  FrontierStats st;
  const int n = window_;
  const double L = route.length();

  auto job_at = [&](std::int64_t col0, std::int64_t row0) {
    WindowJob j{col0, row0, std::vector<std::uint8_t>(static_cast<std::size_t>(n) * n)};
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c)
        j.need[static_cast<std::size_t>(r) * n + c] = strip.mask.known(col0 + c, row0 + r);
    return j;
  };
  auto centred = [&](Vec2 p) { return job_at(token_col(p.x(), t) - n / 2, token_row(p.y(), t) - n / 2); };
  auto needs_sampling = [&](const WindowJob& j) {
    auto w = canvas.window(j.col0, j.row0, n);
    for (std::size_t c = 0; c < w.size(); ++c)
      if (j.need[c] && w[c] == TokenCanvas::kUnknown) return true;
    return false;
  };

  // Window centres every step along the route, and the route's end.
  std::vector<double> centres;
  for (long k = 0;; ++k) {
    double s = static_cast<double>(k) * opt.step;
    if (s > L + 1e-9) break;
    centres.push_back(s);
  }
  if (L - centres.back() > 1e-6) centres.push_back(L);

  // Lanes. Piece j covers arc [b_j, b_{j+1}); its frontier starts fresh at b_j and runs (route
  // windows, then windows on the strip tokens they missed) up to b_{j+1} - gap, where gap is one
  // window plus one step: piece j+1's first window reaches back half a window, so a strip of
  // about half a window is left between them. Then the joins fill those strips with their known
  // sides on both ends (the scan order puts the two known sides first, row by row).
  const double extent = n * t;
  const double gap = extent + opt.step;
  long pieces = 1;
  if (opt.segment > 0) pieces = std::max(1L, static_cast<long>(L / std::max(opt.segment, 2 * gap)));
  std::vector<double> bound(pieces + 1);
  for (long j = 0; j <= pieces; ++j)
    bound[j] = j == pieces ? L + 1 : std::round(L * j / pieces / opt.step) * opt.step;
  st.lanes = pieces;

  // A lane yields its windows one at a time (the next one is chosen after the previous one ran,
  // since what is still unknown depends on it): route windows with centres in [s0, s1), then one
  // window on each strip token with arc in [s0, s1) still unknown.
  struct Lane {
    double s0, s1;
    std::size_t next_centre = 0, next_token = 0;
    bool route_done = false;
  };
  auto build_lanes = [&](bool joins) {
    std::vector<Lane> lanes;
    for (long j = 0; j < pieces; ++j) {
      if (joins && j + 1 == pieces) break;
      const double a = bound[j], b = bound[j + 1];
      Lane l;
      if (!joins) l = {a, j + 1 == pieces ? b : b - gap};
      else l = {b - gap, b};
      lanes.push_back(l);
    }
    return lanes;
  };
  Progress bar("sampling", centres.size(), "route windows");
  auto next_job = [&](Lane& l, WindowJob& out, bool& cleanup) -> bool {
    while (!l.route_done) {
      if (l.next_centre >= centres.size()) {
        l.route_done = true;
        break;
      }
      const double s = centres[l.next_centre++];
      if (s < l.s0) continue;
      if (s >= l.s1) {
        l.route_done = true;
        break;
      }
      out = centred(route.point_at(s));
      cleanup = false;
      bar.tick();
      if (interrupted()) throw Interrupted("interrupted while sampling; nothing was written");
      if (needs_sampling(out)) return true;
    }
    while (l.next_token < strip.order.size()) {
      const std::size_t i = l.next_token++;
      if (strip.arc[i] < l.s0 || strip.arc[i] >= l.s1) continue;
      const TokenCoord& c = strip.order[i];
      if (canvas.known(c.col, c.row)) continue;
      out = job_at(c.col - n / 2, c.row - n / 2);
      cleanup = true;
      return true;
    }
    return false;
  };
  auto overlaps = [&](const WindowJob& a, const WindowJob& b) {
    return std::abs(a.col0 - b.col0) < n && std::abs(a.row0 - b.row0) < n;
  };
  Guidance guidance;  // set below when following the route
  auto run_lanes = [&](std::vector<Lane> lanes) {
    // Each round takes the pending window of every lane (up to opt.batch) whose rectangle does
    // not overlap one already taken this round (routes that come back on themselves); the others
    // wait for the next round.
    std::vector<WindowJob> pending(lanes.size());
    std::vector<char> has(lanes.size(), 0), is_cleanup(lanes.size(), 0), live(lanes.size(), 1);
    for (;;) {
      std::vector<WindowJob> batch;
      std::vector<std::size_t> from;
      for (std::size_t i = 0; i < lanes.size() && static_cast<int>(batch.size()) < opt.batch; ++i) {
        if (!live[i]) continue;
        if (!has[i]) {
          bool cl = false;
          if (!next_job(lanes[i], pending[i], cl)) {
            live[i] = 0;
            continue;
          }
          has[i] = 1;
          is_cleanup[i] = cl;
        }
        if (std::any_of(batch.begin(), batch.end(),
                        [&](const WindowJob& b) { return overlaps(b, pending[i]); }))
          continue;
        batch.push_back(pending[i]);
        from.push_back(i);
      }
      if (batch.empty()) break;
      const std::vector<long> counts =
          sample_windows(canvas, batch, opt.sampling, gen, &st.fed,
                         guidance.cells || guidance.pieces ? &guidance : nullptr);
      ++st.passes;
      for (std::size_t k = 0; k < batch.size(); ++k) {
        has[from[k]] = 0;
        // A deferred window may have been filled meanwhile by the lane it waited for.
        if (counts[k] == 0) continue;
        st.sampled += counts[k];
        ++st.windows;
        if (is_cleanup[from[k]]) ++st.cleanup_windows;
      }
    }
  };
  RouteCells cells;
  RoutePieces route_segments;
  if (opt.follow_route) {
    if (guide_.empty() && sketch_.is_empty())
      throw ModelError("route following needs the sketch model (set_sketch_model) or the prior's "
                       "code statistics (set_route_guide; `mapprior train route-guide` makes them)");
    if (!guide_.empty()) {
      cells = route_cells(route);
      guidance.cells = &cells;
      guidance.strength = opt.guide_strength;
    }
    if (!sketch_.is_empty() && opt.sketch_weight > 0) {
      route_segments = route_pieces(sketch_lines(route, opt, &st));
      guidance.pieces = &route_segments;
      guidance.sketch_weight = opt.sketch_weight;
      // The sketch passes are large batched calls: they use the caller's threads, not the
      // sampling threads.
      guidance.sketch.threads = threads.before;
      for (double s : centres) {
        const WindowJob j = centred(route.point_at(s));
        const SketchCache::Key k{j.col0, j.row0};
        if (guidance.sketch.plan_index.emplace(k, guidance.sketch.planned.size()).second)
          guidance.sketch.planned.push_back(k);
      }
    }
  }
  run_lanes(build_lanes(false));
  if (pieces > 1) run_lanes(build_lanes(true));
  // Anything still unknown (a route that crowded its lanes out of each other): one frontier.
  run_lanes({Lane{-1.0, L + 2, centres.size(), 0, true}});
  bar.finish();
  st.guided = guidance.guided;
  st.sketched = guidance.sketched;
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
  // The tiles holding a strip token, from the strip itself (not a scan of its bounding box,
  // which grows with the square of a long route), in row-major order.
  std::set<std::pair<std::int64_t, std::int64_t>> tile_set;  // (row0, col0)
  for (const auto& c : strip.order)
    tile_set.emplace(lo.row + (c.row - lo.row) / core * core, lo.col + (c.col - lo.col) / core * core);
  Progress bar("decoding", tile_set.size(), "tiles");
  auto idx = torch::empty({1, T, T}, torch::kLong);
  const double px_m2 = kMetersPerPixel * kMetersPerPixel;
  const std::size_t island_px = static_cast<std::size_t>(std::ceil(opt.min_island_m2 / px_m2));
  for (auto [r0, c0] : tile_set) {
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
    auto on = (logits[0] > 0).to(torch::kUInt8).contiguous();  // [C, T * ppt, T * ppt]
    if (island_px > 0) {
      // Islands are judged on the whole decoded tile, margin included, so that one that leaves
      // the core is seen whole (and one reaching the tile's border is kept).
      const int P = T * ppt_;
      std::uint8_t* planes = on.data_ptr<std::uint8_t>();
      BinaryMask road(P, P);
      const std::size_t plane = static_cast<std::size_t>(P) * P;
      std::uint8_t* drivable = planes + static_cast<std::size_t>(LayoutClass::kDrivable) * plane;
      std::copy(drivable, drivable + plane, road.data.begin());
      std::vector<int> firsts;
      const BinaryMask gone = remove_islands(road, island_px, &firsts);
      for (LayoutClass c : {LayoutClass::kDrivable, LayoutClass::kPedCrossing, LayoutClass::kStopLine,
                            LayoutClass::kDivider}) {
        if (firsts.empty()) break;
        std::uint8_t* p = planes + static_cast<std::size_t>(c) * plane;
        for (std::size_t i = 0; i < plane; ++i)
          if (gone.data[i]) p[i] = 0;
      }
      // Counted by the tile whose core holds an island's first pixel, so each is counted once.
      for (int i : firsts) {
        const int r = i / P - m * ppt_, c = i % P - m * ppt_;
        tile.islands += r >= 0 && c >= 0 && r < tile.rows * ppt_ && c < tile.cols * ppt_;
      }
    }
    auto crop = on.slice(1, m * ppt_, (m + tile.rows) * ppt_).slice(2, m * ppt_, (m + tile.cols) * ppt_);
    auto bytes = crop.mul(255).contiguous();
    tile.layers.assign(bytes.data_ptr<std::uint8_t>(), bytes.data_ptr<std::uint8_t>() + bytes.numel());
    sink(tile);
    bar.tick();
    if (interrupted()) throw Interrupted("interrupted while decoding; nothing was written");
  }
  bar.finish();
}

FrontierSampler::MapExtent FrontierSampler::map_extent(const Route& route,
                                                       const FrontierOptions& opt) const {
  const double t = token_size();
  TokenStrip strip = strip_tokens(route, sampled_strip_width(opt.width, t), t);
  MapExtent e;
  e.lo = e.hi = strip.order.at(0);
  for (const auto& c : strip.order) {
    e.lo = {std::min(e.lo.col, c.col), std::min(e.lo.row, c.row)};
    e.hi = {std::max(e.hi.col, c.col), std::max(e.hi.row, c.row)};
  }
  const std::int64_t W = (e.hi.col - e.lo.col + 1) * ppt_, H = (e.hi.row - e.lo.row + 1) * ppt_;
  if (W > std::numeric_limits<int>::max() || H > std::numeric_limits<int>::max())
    throw InputError("the route's bounding box (" + std::to_string(W) + " x " + std::to_string(H) +
                     " px) is over 2^31 px a side; use a shorter or straighter route");
  e.width = static_cast<int>(W);
  e.height = static_cast<int>(H);
  e.geo = GeoReference::local(static_cast<double>(e.lo.col) * t, -static_cast<double>(e.lo.row) * t);
  return e;
}

void FrontierSampler::decode_to(const TokenCanvas& canvas, const Route& route,
                                const FrontierOptions& opt,
                                const std::function<void(int x0, int y0, LayoutRaster& tile)>& sink,
                                long* islands) {
  const double t = token_size();
  if (islands) *islands = 0;
  const MapExtent e = map_extent(route, opt);
  TokenStrip strip = strip_tokens(route, sampled_strip_width(opt.width, t), t);
  const StripMask band(route, opt.width);
  decode_tiles(canvas, strip, opt, [&](const DecodedTile& d) {
    if (islands) *islands += d.islands;
    const int tw = d.cols * ppt_, th = d.rows * ppt_;
    const int x0 = static_cast<int>((d.col0 - e.lo.col) * ppt_);
    const int y0 = static_cast<int>((d.row0 - e.lo.row) * ppt_);
    LayoutRaster tile(tw, th, GeoReference::local(static_cast<double>(d.col0) * t,
                                                  -static_cast<double>(d.row0) * t));
    std::copy(d.layers.begin(), d.layers.end(), tile.data().begin());
    band.apply(tile);
    for (int c = 0; c < kNumClasses; ++c)
      for (std::size_t i = 0; i < tile.plane_size(); ++i)
        if (!tile.valid()[i]) tile.plane(c)[i] = 0;
    sink(x0, y0, tile);
  });
}

LayoutRaster FrontierSampler::decode(const TokenCanvas& canvas, const Route& route,
                                     const FrontierOptions& opt) {
  const MapExtent e = map_extent(route, opt);
  if (static_cast<double>(e.width) * e.height > 2e9 / kNumClasses)
    throw InputError("the route's bounding box (" + std::to_string(e.width) + " x " +
                     std::to_string(e.height) +
                     " px) is too large for one raster; use a shorter or straighter route");
  LayoutRaster out(e.width, e.height, e.geo);
  out.valid().assign(out.plane_size(), 0);
  decode_to(canvas, route, opt, [&](int x0, int y0, LayoutRaster& tile) {
    const int tw = tile.width(), th = tile.height();
    for (int r = 0; r < th; ++r) {
      const std::size_t dst = static_cast<std::size_t>(y0 + r) * e.width + x0;
      const std::size_t src = static_cast<std::size_t>(r) * tw;
      for (int c = 0; c < kNumClasses; ++c)
        std::copy_n(tile.plane(c) + src, tw, out.plane(c) + dst);
      std::copy_n(tile.valid().data() + src, tw, out.valid().data() + dst);
    }
  });
  return out;
}

}  // namespace mapprior
