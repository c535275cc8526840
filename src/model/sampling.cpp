#include "mapprior/model/sampling.h"

#include <limits>

#include <ATen/CPUGeneratorImpl.h>

#include "mapprior/core/error.h"

namespace mapprior {

void SamplingOptions::check() const {
  if (!(temperature > 0)) throw InputError("--temperature must be > 0");
  if (top_k < 0) throw InputError("--top-k must be >= 0 (0 keeps every code)");
  if (!(top_p > 0 && top_p <= 1)) throw InputError("--top-p must be in (0, 1]");
}

torch::Generator make_generator(std::uint64_t seed) {
  return at::detail::createCPUGenerator(seed);
}

torch::Tensor top_k_filter(const torch::Tensor& logits, int k) {
  if (k <= 0 || k >= logits.size(-1)) return logits;
  auto kth = std::get<0>(logits.topk(k, -1)).select(-1, k - 1).unsqueeze(-1);
  return logits.masked_fill(logits < kth, -std::numeric_limits<float>::infinity());
}

torch::Tensor top_p_filter(const torch::Tensor& logits, float p) {
  if (p >= 1) return logits;
  auto sorted = logits.sort(/*stable=*/true, -1, /*descending=*/true);
  auto values = std::get<0>(sorted), index = std::get<1>(sorted);
  auto probs = torch::softmax(values.to(torch::kDouble), -1);
  auto before = probs.cumsum(-1) - probs;  // mass of the more likely codes
  auto drop_sorted = before >= static_cast<double>(p);
  auto drop = torch::zeros_like(drop_sorted).scatter(-1, index, drop_sorted);
  return logits.masked_fill(drop, -std::numeric_limits<float>::infinity());
}

torch::Tensor sample_logits(const torch::Tensor& logits, const SamplingOptions& opt,
                            torch::Generator& gen) {
  opt.check();
  auto l = logits.detach().to(torch::kCPU, torch::kDouble) / static_cast<double>(opt.temperature);
  l = top_p_filter(top_k_filter(l, opt.top_k), opt.top_p);
  auto probs = torch::softmax(l, -1);
  auto cdf = probs.cumsum(-1);
  const long B = probs.size(0), K = probs.size(1);
  auto u = torch::rand({B, 1}, gen, torch::TensorOptions().dtype(torch::kDouble)) *
           cdf.select(1, K - 1).unsqueeze(1);
  // The first code whose cumulative mass exceeds u; codes with zero mass are never chosen
  // because their cdf equals the previous one.
  auto idx = (cdf <= u).sum(-1).clamp_max(K - 1);
  // Guard rounding at the top end: step back over trailing zero-probability codes.
  auto pa = probs.accessor<double, 2>();
  auto ia = idx.accessor<long, 1>();
  for (long b = 0; b < B; ++b)
    while (ia[b] > 0 && pa[b][ia[b]] == 0) --ia[b];
  return idx.to(logits.device());
}

}  // namespace mapprior
