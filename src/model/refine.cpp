#include "mapprior/model/refine.h"

#include <cmath>

#include "mapprior/core/error.h"

namespace mapprior {

torch::Tensor refine_features(const torch::Tensor& prob, const torch::Tensor& range, int grid) {
  const long B = prob.size(0), C = prob.size(1);
  const long sub = grid * kRefineSubcells;
  // [B, C, grid * 4, grid * 4] -> [B, C, grid, 4, grid, 4] -> [B, C, 4, 4, grid, grid]
  auto p = torch::adaptive_avg_pool2d(prob.to(torch::kFloat), {sub, sub})
               .view({B, C, grid, kRefineSubcells, grid, kRefineSubcells})
               .permute({0, 1, 3, 5, 2, 4})
               .reshape({B, C * kRefineSubcells * kRefineSubcells, grid, grid});
  auto r = torch::adaptive_avg_pool2d(range.to(torch::kFloat), {grid, grid});
  return torch::cat({p, r}, 1);
}

torch::Tensor refine_range(int size, double col0, double row0, double ego_col, double ego_row,
                           double resolution) {
  auto idx = torch::arange(size, torch::kDouble) + 0.5;
  auto dx = (idx + col0 - ego_col).view({1, size});
  auto dy = (idx + row0 - ego_row).view({size, 1});
  auto d = (dx * dx + dy * dy).sqrt() * (resolution / kRefineRangeMeters);
  return d.clamp_max(1.5).to(torch::kFloat).view({1, 1, size, size});
}

void RefineOptions::check() const {
  if (samples < 1 || samples > 256) throw InputError("--samples must be in 1..256");
  if (!std::isfinite(guide_weight) || guide_weight < 0 || guide_weight > 100)
    throw InputError("--guide-weight must be in 0..100");
  sampling.check();
}

void check_refine_model(const TransformerConfig& c, const PriorConfig& pc, const std::string& what,
                        bool one_step) {
  const int n = pc.latent_size();
  if (c.vocab_size != pc.codebook_size || c.window != n)
    throw ModelError(what + " was trained for " + std::to_string(c.vocab_size) + " codes on a " +
                     std::to_string(c.window) + " grid, the prior has " +
                     std::to_string(pc.codebook_size) + " on " + std::to_string(n) +
                     "; use the prior it was trained with");
  if (c.cond_length != n * n || c.cond_vocab_size != pc.codebook_size)
    throw ModelError(what + " takes no condition tokens of the prior (an unconditional model?); "
                     "pass a model of `mapprior train sampler --mode refine`");
  if (c.feature_channels != 0 && c.feature_channels != kRefineFeatureChannels)
    throw ModelError(what + " expects " + std::to_string(c.feature_channels) +
                     " feature channels, refine makes " + std::to_string(kRefineFeatureChannels));
  if (one_step && !c.one_step)
    throw ModelError(what + " must be a one-step model (train sampler --mode refine --one-step)");
}

torch::Tensor one_step_log_probs(TokenTransformer& model, VQAutoencoder& prior,
                                 const torch::Tensor& prob, const torch::Tensor& range) {
  c10::InferenceMode inference;
  const int n = prior->config().latent_size();
  auto cond = prior->encode((prob >= 0.5).to(torch::kFloat)).flatten(1);  // [B, N]
  torch::Tensor feats;
  if (model->config().feature_channels > 0) feats = refine_features(prob, range, n);
  return torch::log_softmax(model->forward_one_step(cond, feats), -1);
}

Refiner::Refiner(VQAutoencoder prior, TokenTransformer sampler)
    : prior_(std::move(prior)), sampler_(std::move(sampler)) {
  check_refine_model(sampler_->config(), prior_->config(), "refine: the sampler", false);
  prior_->eval();
  sampler_->eval();
}

void Refiner::set_guide(TokenTransformer guide) {
  check_refine_model(guide->config(), prior_->config(), "refine: the guide", true);
  guide_ = std::move(guide);
  guide_->eval();
}

RefineOutput Refiner::refine(const torch::Tensor& prob, const torch::Tensor& range,
                             const RefineOptions& opt) {
  opt.check();
  torch::NoGradGuard ng;
  const auto& pc = prior_->config();
  const long B = prob.size(0), S = pc.image_size, n = pc.latent_size(), N = n * n;
  if (prob.dim() != 4 || prob.size(1) != pc.in_channels || prob.size(2) != S || prob.size(3) != S)
    throw InputError("refine: windows must be [B, " + std::to_string(pc.in_channels) + ", " +
                     std::to_string(S) + ", " + std::to_string(S) + "]");
  auto cond = prior_->encode((prob >= 0.5).to(torch::kFloat)).flatten(1);  // [B, N]
  torch::Tensor all_feats, feats;
  if (uses_features() || (guided() && guide_->config().feature_channels > 0))
    all_feats = refine_features(prob, range, static_cast<int>(n));
  if (uses_features()) feats = all_feats;
  const long K = one_step() ? 1 : opt.samples;
  torch::Tensor codes;
  if (one_step()) {
    codes = sampler_->forward_one_step(cond, feats).argmax(-1);  // [B, N]
  } else {
    // K samples of each window in one batch: rows b * K + k. The condition prefix is the same
    // for a window's K samples, so it runs once per window and its keys and values are copied.
    auto gen = make_generator(opt.seed);
    KVCache cache;
    auto logits = sampler_->start(cache, torch::zeros({B}, torch::kLong), cond, feats)
                      .repeat_interleave(K, 0);
    for (auto* kv : {&cache.k, &cache.v})
      for (auto& t : *kv) t = t.repeat_interleave(K, 0);
    if (cache.features.defined()) cache.features = cache.features.repeat_interleave(K, 0);
    torch::Tensor guide_logp;  // [B, N, V]; each step copies its cell to the K samples
    if (guided() && opt.guide_weight > 0) {
      auto gf = guide_->config().feature_channels > 0 ? all_feats : torch::Tensor();
      guide_logp = torch::log_softmax(guide_->forward_one_step(cond, gf), -1) * opt.guide_weight;
    }
    codes = torch::empty({B * K, N}, torch::kLong);
    for (long t = 0; t < N; ++t) {
      if (guide_logp.defined()) logits = logits + guide_logp.select(1, t).repeat_interleave(K, 0);
      auto z = sample_logits(logits, opt.sampling, gen);
      codes.select(1, t).copy_(z);
      if (t + 1 < N) logits = sampler_->step(cache, z, t);
    }
  }
  RefineOutput out;
  out.codes = codes.view({B, K, N});
  std::vector<torch::Tensor> decoded;
  for (long i = 0; i < B * K; i += 16) {
    const long e = std::min(B * K, i + 16);
    decoded.push_back(prior_->decode_indices(codes.slice(0, i, e).view({e - i, n, n})).sigmoid());
  }
  out.samples = torch::cat(decoded, 0).view({B, K, pc.in_channels, S, S});
  return out;
}

}  // namespace mapprior

namespace mapprior {

void RefineMapOptions::check(int window) const {
  refine.check();
  if (overlap < 0 || overlap >= window)
    throw InputError("--overlap must be in 0.." + std::to_string(window - 1) + " px");
  if (batch < 1) throw InputError("--batch must be >= 1");
}

namespace {
// Tile origins along one axis: windows of `w` px covering [0, len), stride w - overlap, the
// last one aligned to the end.
std::vector<int> tile_starts(int len, int w, int overlap) {
  if (len <= w) return {0};
  std::vector<int> s;
  const int stride = w - overlap;
  for (int x = 0; x + w < len; x += stride) s.push_back(x);
  s.push_back(len - w);
  return s;
}
}  // namespace

RefineMapResult refine_map(Refiner& refiner, const float* prob, int height, int width,
                           const RefineMapOptions& opt,
                           const std::function<void(int, int)>& progress) {
  const auto& pc = refiner.prior()->config();
  const int S = pc.image_size, C = pc.in_channels;
  opt.check(S);
  if (height < 1 || width < 1) throw InputError("refine: the input frame is empty");
  // Pad a small frame up to one window.
  const int H = std::max(height, S), W = std::max(width, S);
  const std::size_t plane = static_cast<std::size_t>(H) * W;
  std::vector<float> padded;
  const float* src = prob;
  if (H != height || W != width) {
    padded.assign(C * plane, 0.f);
    for (int c = 0; c < C; ++c)
      for (int r = 0; r < height; ++r)
        std::copy(prob + (static_cast<std::size_t>(c) * height + r) * width,
                  prob + (static_cast<std::size_t>(c) * height + r) * width + width,
                  padded.begin() + static_cast<long>(c * plane + static_cast<std::size_t>(r) * W));
    src = padded.data();
  }
  const double ego_col = opt.ego_col >= 0 ? opt.ego_col : width / 2.0;
  const double ego_row = opt.ego_row >= 0 ? opt.ego_row : height / 2.0;
  const int K = refiner.one_step() ? 1 : opt.refine.samples;

  struct Tile { int r0, c0; };
  std::vector<Tile> tiles;
  for (int r0 : tile_starts(H, S, opt.overlap))
    for (int c0 : tile_starts(W, S, opt.overlap)) tiles.push_back({r0, c0});

  // Blend weight inside a tile: 1 + distance to the nearest tile edge, capped at the overlap,
  // so a pixel shared by two tiles leans towards the one it is deeper in.
  std::vector<float> wt(static_cast<std::size_t>(S) * S);
  for (int r = 0; r < S; ++r)
    for (int c = 0; c < S; ++c) {
      const int d = std::min({r, c, S - 1 - r, S - 1 - c});
      wt[static_cast<std::size_t>(r) * S + c] = static_cast<float>(1 + std::min(d, std::max(1, opt.overlap)));
    }

  std::vector<double> acc(static_cast<std::size_t>(K) * C * plane, 0.0);
  std::vector<double> wsum(plane, 0.0);
  for (std::size_t t0 = 0; t0 < tiles.size(); t0 += static_cast<std::size_t>(opt.batch)) {
    const std::size_t t1 = std::min(tiles.size(), t0 + static_cast<std::size_t>(opt.batch));
    const long B = static_cast<long>(t1 - t0);
    auto x = torch::empty({B, C, S, S});
    std::vector<torch::Tensor> ranges;
    for (std::size_t t = t0; t < t1; ++t) {
      auto a = x[static_cast<long>(t - t0)];
      float* dst = a.data_ptr<float>();
      for (int c = 0; c < C; ++c)
        for (int r = 0; r < S; ++r)
          std::copy_n(src + c * plane + static_cast<std::size_t>(tiles[t].r0 + r) * W + tiles[t].c0, S,
                      dst + (static_cast<std::size_t>(c) * S + r) * S);
      ranges.push_back(refine_range(S, tiles[t].c0, tiles[t].r0, ego_col, ego_row));
    }
    RefineOptions ro = opt.refine;
    ro.seed = opt.refine.seed * 1000003ull + t0;  // each batch of tiles its own stream
    auto out = refiner.refine(x, torch::cat(ranges, 0), ro).samples.contiguous();  // [B, K, C, S, S]
    for (std::size_t t = t0; t < t1; ++t) {
      const float* s = out[static_cast<long>(t - t0)].data_ptr<float>();
      for (int r = 0; r < S; ++r)
        for (int c = 0; c < S; ++c) {
          const std::size_t gi = static_cast<std::size_t>(tiles[t].r0 + r) * W + tiles[t].c0 + c;
          const float w = wt[static_cast<std::size_t>(r) * S + c];
          wsum[gi] += w;
          for (int k = 0; k < K; ++k)
            for (int ch = 0; ch < C; ++ch)
              acc[(static_cast<std::size_t>(k) * C + ch) * plane + gi] +=
                  w * s[((static_cast<std::size_t>(k) * C + ch) * S + r) * S + c];
        }
    }
    if (progress) progress(static_cast<int>(t1), static_cast<int>(tiles.size()));
  }

  RefineMapResult res;
  res.width = width, res.height = height, res.samples = K, res.tiles = static_cast<int>(tiles.size());
  const std::size_t out_plane = static_cast<std::size_t>(height) * width;
  res.sample.assign(static_cast<std::size_t>(K) * C * out_plane, 0.f);
  res.mean.assign(C * out_plane, 0.f);
  res.variance.assign(C * out_plane, 0.f);
  for (int k = 0; k < K; ++k)
    for (int ch = 0; ch < C; ++ch)
      for (int r = 0; r < height; ++r)
        for (int c = 0; c < width; ++c) {
          const std::size_t gi = static_cast<std::size_t>(r) * W + c;
          const float v = static_cast<float>(acc[(static_cast<std::size_t>(k) * C + ch) * plane + gi] / wsum[gi]);
          const std::size_t oi = static_cast<std::size_t>(ch) * out_plane + static_cast<std::size_t>(r) * width + c;
          res.sample[static_cast<std::size_t>(k) * C * out_plane + oi] = v;
          res.mean[oi] += v / K;
          res.variance[oi] += v * v / K;  // E[y^2] for now
        }
  for (std::size_t i = 0; i < res.mean.size(); ++i)
    res.variance[i] = std::max(0.f, res.variance[i] - res.mean[i] * res.mean[i]);
  return res;
}

}  // namespace mapprior
