#include "mapprior/model/sampling.h"

#include <limits>

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/core/DistributionsHelper.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <mutex>
#include <vector>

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

namespace {

// One row's kept codes after top-k: values >= the k-th largest (ties at the k-th stay).
void keep_top_k(const double* l, long K, int k, std::vector<char>& keep) {
  if (k <= 0 || k >= K) return;
  std::vector<double> v(l, l + K);
  std::nth_element(v.begin(), v.begin() + (k - 1), v.end(), std::greater<double>());
  const double kth = v[k - 1];
  for (long i = 0; i < K; ++i)
    if (l[i] < kth) keep[i] = 0;
}

// One row's nucleus among the kept codes: in order of decreasing logit (ties by index), a code
// stays while the probability mass before it is < p.
void keep_top_p(const double* l, long K, double p, std::vector<char>& keep) {
  if (p >= 1) return;
  std::vector<long> idx;
  double mx = -std::numeric_limits<double>::infinity();
  for (long i = 0; i < K; ++i)
    if (keep[i] && l[i] > -std::numeric_limits<double>::infinity()) {
      idx.push_back(i);
      mx = std::max(mx, l[i]);
    }
  std::stable_sort(idx.begin(), idx.end(), [&](long a, long b) { return l[a] > l[b]; });
  double total = 0;
  for (long i : idx) total += std::exp(l[i] - mx);
  double before = 0;
  for (long i : idx) {
    if (before >= p) keep[i] = 0;
    before += std::exp(l[i] - mx) / total;
  }
}

template <typename F>
torch::Tensor filter_rows(const torch::Tensor& logits, F keep_fn) {
  auto l = logits.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const long K = l.size(-1), rows = l.numel() / std::max<long>(1, K);
  auto drop = torch::zeros({rows, K}, torch::kBool);
  const double* p = l.data_ptr<double>();
  bool* d = drop.data_ptr<bool>();
  std::vector<char> keep(K);
  for (long r = 0; r < rows; ++r) {
    std::fill(keep.begin(), keep.end(), 1);
    keep_fn(p + r * K, K, keep);
    for (long i = 0; i < K; ++i) d[r * K + i] = !keep[i];
  }
  return logits.masked_fill(drop.view(logits.sizes()).to(logits.device()),
                            -std::numeric_limits<float>::infinity());
}

}  // namespace

torch::Tensor top_k_filter(const torch::Tensor& logits, int k) {
  if (k <= 0 || k >= logits.size(-1)) return logits;
  return filter_rows(logits, [k](const double* l, long K, std::vector<char>& keep) {
    keep_top_k(l, K, k, keep);
  });
}

torch::Tensor top_p_filter(const torch::Tensor& logits, float p) {
  if (p >= 1) return logits;
  return filter_rows(logits, [p](const double* l, long K, std::vector<char>& keep) {
    keep_top_p(l, K, p, keep);
  });
}

torch::Tensor sample_logits(const torch::Tensor& logits, const SamplingOptions& opt,
                            torch::Generator& gen) {
  opt.check();
  // Plain loops over one row of K codes: for the sampler's batch of 1 this is much cheaper than
  // a dozen tensor operations per token.
  auto l = logits.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const long B = l.size(0), K = l.size(1);
  auto out = torch::empty({B}, torch::kLong);
  auto* g = at::check_generator<at::CPUGeneratorImpl>(gen);
  std::lock_guard<std::mutex> lock(g->mutex_);
  at::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<double> row(K), w(K);
  std::vector<char> keep(K);
  for (long b = 0; b < B; ++b) {
    const double* src = l.data_ptr<double>() + b * K;
    for (long i = 0; i < K; ++i) row[i] = src[i] / static_cast<double>(opt.temperature);
    std::fill(keep.begin(), keep.end(), 1);
    keep_top_k(row.data(), K, opt.top_k, keep);
    keep_top_p(row.data(), K, opt.top_p, keep);
    double mx = -std::numeric_limits<double>::infinity();
    for (long i = 0; i < K; ++i)
      if (keep[i]) mx = std::max(mx, row[i]);
    double total = 0;
    long last = 0;
    for (long i = 0; i < K; ++i) {
      w[i] = keep[i] && row[i] > -std::numeric_limits<double>::infinity() ? std::exp(row[i] - mx) : 0.0;
      total += w[i];
      if (w[i] > 0) last = i;
    }
    // Inverse CDF: the first code whose cumulative weight exceeds u; zero weights are never hit.
    const double u = uniform(g) * total;
    double cum = 0;
    long pick = last;
    for (long i = 0; i < K; ++i) {
      cum += w[i];
      if (w[i] > 0 && cum > u) {
        pick = i;
        break;
      }
    }
    out.data_ptr<long>()[b] = pick;
  }
  return out.to(logits.device());
}

}  // namespace mapprior
