#pragma once
// Drawing codes from next-token logits: temperature, top-k and nucleus (top-p), with a seeded
// generator so the same seed gives the same codes. Rows of a batch are independent samples.
//
//   SamplingOptions opt;  opt.top_k = 100;  opt.top_p = 0.95;  opt.check();
//   torch::Generator gen = make_generator(7);
//   torch::Tensor codes = sample_logits(logits, opt, gen);   // logits [B, K] -> codes [B] int64
#include <cstdint>

#include <torch/torch.h>

namespace mapprior {

struct SamplingOptions {
  float temperature = 1.0f;  // logits are divided by it; > 0
  int top_k = 0;             // keep the k most likely codes (ties at the k-th kept); 0 = all
  float top_p = 1.0f;        // keep the smallest most-likely set with mass >= p; 1 = all
  void check() const;        // throws InputError naming the option
};

// A CPU generator seeded with `seed` (the same seed gives the same stream).
torch::Generator make_generator(std::uint64_t seed);

// logits [B, K] with everything below the k-th largest value of its row set to -inf.
torch::Tensor top_k_filter(const torch::Tensor& logits, int k);
// logits [B, K] with codes outside each row's nucleus set to -inf: sorted by probability
// (stable, so ties keep index order), a code stays when the mass before it is < p; the most
// likely code always stays.
torch::Tensor top_p_filter(const torch::Tensor& logits, float p);
// Temperature, then top-k, then top-p (the same rules as the filters); one code per row by
// inverse-CDF sampling with one uniform number per row from `gen`, computed on the CPU in double
// so results do not depend on a device's reduction order. Returns [B] int64 on the logits' device.
torch::Tensor sample_logits(const torch::Tensor& logits, const SamplingOptions& opt,
                            torch::Generator& gen);

}  // namespace mapprior
