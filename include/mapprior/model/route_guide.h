#pragma once
// Route following by guided decoding: what each code of the prior means on the ground, measured
// on real windows, and a mask that keeps the codes that are drivable where the route passes.
//
// For every code k and every s x s sub-cell of the pixel patch a token covers, CodeStats holds
// the mean ground-truth drivable fraction over all dataset tokens encoded to k. When the frontier
// sampler samples a token the route's centre line crosses, it keeps only the codes whose
// sub-cells under the line are drivable on average (>= min_drivable), so the road stays on the
// route while the transformer still chooses among them (widths, kerbs, junctions, markings).
//
//   CodeStats cs = measure_code_stats(prior, WindowDataset("data/ds/train.mpw"), 4000, 1);
//   save_code_stats(cs, "assets/models/prior-codes.safetensors");
//   RouteGuide guide(load_code_stats("assets/models/prior-codes.safetensors"), 0.5);
//   torch::Tensor allowed = guide.allowed(cells);   // [K] bool for a 16-bit sub-cell mask
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

#include <torch/torch.h>

#include "mapprior/core/window_dataset.h"
#include "mapprior/model/vq_autoencoder.h"

namespace mapprior {

namespace fs = std::filesystem;

struct CodeStats {
  int sub = 4;                 // sub-cells per token side (sub * sub <= 16)
  torch::Tensor drivable;      // [K, sub, sub] float: mean drivable fraction per sub-cell
  torch::Tensor count;         // [K] int64: dataset tokens encoded to each code
  std::string prior_id;        // weights_id() of the prior it was measured with
  long windows = 0;            // dataset windows measured
};

// Encodes up to max_windows windows of `ds` (a seeded subsample; 0 = all) with the frozen prior
// and averages each token's ground-truth drivable pixels per sub-cell by code. Shows progress.
CodeStats measure_code_stats(VQAutoencoder& prior, const WindowDataset& ds, long max_windows,
                             std::uint64_t seed, int sub = 4);
// kind "code_stats" safetensors (`mapprior train route-guide` writes them) with prior_id, sub and windows in the metadata. save throws
// OutputError; load throws ModelError naming the file and the fix.
void save_code_stats(const CodeStats& stats, const fs::path& path);
CodeStats load_code_stats(const fs::path& path);

class RouteGuide {
 public:
  RouteGuide() = default;
  RouteGuide(CodeStats stats, double min_drivable);
  bool empty() const { return !stats_.drivable.defined(); }
  int sub() const { return stats_.sub; }
  const CodeStats& stats() const { return stats_; }
  // Codes whose mean drivable fraction over the sub-cells in `cells` (bit r * sub + c) is at
  // least min_drivable; never-seen codes are out. Cached per mask. All false when none passes.
  const torch::Tensor& allowed(std::uint16_t cells);
  // Soft guidance: log(mean drivable fraction over `cells` + 0.01) per code ([K] float; -inf for
  // never-seen codes), added to the logits times a strength. Cached per mask.
  const torch::Tensor& log_drivable(std::uint16_t cells);

 private:
  CodeStats stats_;
  double min_drivable_ = 0.5;
  std::map<std::uint16_t, torch::Tensor> cache_, log_cache_;
  torch::Tensor mean_drivable(std::uint16_t cells) const;
};

}  // namespace mapprior
