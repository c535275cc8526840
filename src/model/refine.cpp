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
  sampling.check();
}

Refiner::Refiner(VQAutoencoder prior, TokenTransformer sampler)
    : prior_(std::move(prior)), sampler_(std::move(sampler)) {
  const auto& pc = prior_->config();
  const auto& c = sampler_->config();
  const int n = pc.latent_size();
  if (c.vocab_size != pc.codebook_size || c.window != n)
    throw ModelError("refine: the sampler was trained for " + std::to_string(c.vocab_size) +
                     " codes on a " + std::to_string(c.window) + " grid, the prior has " +
                     std::to_string(pc.codebook_size) + " on " + std::to_string(n) +
                     "; use the prior it was trained with");
  if (c.cond_length != n * n || c.cond_vocab_size != pc.codebook_size)
    throw ModelError("refine: this sampler takes no condition tokens of the prior (an "
                     "unconditional or sketch model?); pass a refine model "
                     "(mapprior train sampler --mode refine)");
  if (c.feature_channels != 0 && c.feature_channels != kRefineFeatureChannels)
    throw ModelError("refine: the sampler expects " + std::to_string(c.feature_channels) +
                     " feature channels, refine makes " + std::to_string(kRefineFeatureChannels));
  prior_->eval();
  sampler_->eval();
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
  torch::Tensor feats;
  if (uses_features()) feats = refine_features(prob, range, static_cast<int>(n));
  const long K = one_step() ? 1 : opt.samples;
  torch::Tensor codes;
  if (one_step()) {
    codes = sampler_->forward_one_step(cond, feats).argmax(-1);  // [B, N]
  } else {
    // K samples of each window in one batch: rows b * K + k.
    auto cond_k = cond.repeat_interleave(K, 0);
    auto feats_k = feats.defined() ? feats.repeat_interleave(K, 0) : feats;
    auto gen = make_generator(opt.seed);
    KVCache cache;
    auto order = torch::zeros({B * K}, torch::kLong);
    auto logits = sampler_->start(cache, order, cond_k, feats_k);
    codes = torch::empty({B * K, N}, torch::kLong);
    for (long t = 0; t < N; ++t) {
      auto z = sample_logits(logits, opt.sampling, gen);
      codes.select(1, t).copy_(z);
      if (t + 1 < N) logits = sampler_->step(cache, z, t);
    }
  }
  RefineOutput out;
  out.codes = codes.view({B, K, N});
  std::vector<torch::Tensor> decoded;
  for (long i = 0; i < B * K; i += 8) {
    const long e = std::min(B * K, i + 8);
    decoded.push_back(prior_->decode_indices(codes.slice(0, i, e).view({e - i, n, n})).sigmoid());
  }
  out.samples = torch::cat(decoded, 0).view({B, K, pc.in_channels, S, S});
  return out;
}

}  // namespace mapprior
