#pragma once
// Conditional refinement (DESIGN §3-4, the paper's T(z', x)): a noisy probability map y' of one
// window becomes K realistic samples, a mean and an uncertainty map.
//
//   Refiner r(load_prior("prior.safetensors"), load_sampler("sampler-refine-lidar.safetensors"));
//   RefineOutput out = r.refine(prob, range, opt);  // prob [B, 6, 192, 192], range [B, 1, 192, 192]
//   out.samples   // [B, K, 6, 192, 192] probabilities of each sample's decoded layout
//
// Inputs of the transformer:
// - condition tokens c = E(y' >= 0.5): the frozen prior's codes of the binarised noisy map,
//   144 tokens before the z sequence (raster order);
// - features x per token cell (feature_channels = 97): y' average-pooled to 4 x 4 sub-cells of
//   each 16 px token (6 x 16 = 96 values, keeping what binarisation throws away), and the cell's
//   distance from the ego (the BEV frame's centre) over the perception range. Both come from y'
//   and the geometry alone, so any BEV model's output has them.
// The autoregressive model reads z in raster order (start token 0) with a KV cache, K samples in
// one batch; a one-step model (TransformerConfig::one_step) takes the most likely code of every
// cell from one pass and gives one sample.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "mapprior/model/sampling.h"
#include "mapprior/model/transformer.h"
#include "mapprior/model/vq_autoencoder.h"

namespace mapprior {

inline constexpr int kRefineSubcells = 4;  // sub-cells per token side in the features
inline constexpr int kRefineFeatureChannels = 6 * kRefineSubcells * kRefineSubcells + 1;
inline constexpr double kRefineRangeMeters = 55.0;  // range feature: distance / this

// Features x [B, 97, n, n] of probabilities y' [B, 6, S, S] (S = n * 16) and range [B, 1, S, S]
// (distance from the ego over kRefineRangeMeters). Channel order: class-major, then sub-cell row,
// sub-cell column; the range channel last.
torch::Tensor refine_features(const torch::Tensor& prob, const torch::Tensor& range, int grid);

// The range plane [1, 1, S, S] of a window whose top-left pixel is (col0, row0) in a frame whose
// ego is at pixel (ego_col, ego_row) (pixel units, 0.5 m/px).
torch::Tensor refine_range(int size, double col0, double row0, double ego_col, double ego_row,
                           double resolution = 0.5);

// Throws ModelError, starting with `what`, unless the config is a refine model of this prior: its
// vocabulary and grid, the prior's codes as condition tokens, 0 or kRefineFeatureChannels
// feature channels, and (when `one_step`) the one-step variant.
void check_refine_model(const TransformerConfig& model, const PriorConfig& prior,
                        const std::string& what, bool one_step);

// log p(z_i | c, x) of a one-step refine model for windows prob [B, 6, S, S] (range [B, 1, S, S],
// read only when the model uses features): [B, N, V]. c = the prior's codes of prob >= 0.5.
torch::Tensor one_step_log_probs(TokenTransformer& model, VQAutoencoder& prior,
                                 const torch::Tensor& prob, const torch::Tensor& range);

struct RefineOptions {
  int samples = 15;            // K, per window (the one-step model always gives 1)
  SamplingOptions sampling{1.0f, 0, 0.9f};  // temperature, top-k, top-p
  std::uint64_t seed = 1;
  // Guidance by a one-step model (Refiner::set_guide): at every autoregressive step the logits
  // are log p_AR(z_t | z_<t, c, x) + guide_weight * log p_1step(z_t | c, x), a product of the two
  // experts. 0 = off. The one-step model knows each cell from y' alone; the autoregressive model
  // keeps the samples coherent and diverse.
  float guide_weight = 1.0f;
  void check() const;          // InputError naming the option
};

struct RefineOutput {
  torch::Tensor samples;   // [B, K, 6, S, S] float probabilities (sigmoid of decoded logits)
  torch::Tensor codes;     // [B, K, n * n] int64
};

class Refiner {
 public:
  // Throws ModelError when the sampler is not a refine model for this prior (vocab, window,
  // condition length, feature channels).
  Refiner(VQAutoencoder prior, TokenTransformer sampler);
  RefineOutput refine(const torch::Tensor& prob, const torch::Tensor& range,
                      const RefineOptions& opt);
  // A one-step refine model for the same prior that guides the autoregressive sampling (see
  // RefineOptions::guide_weight). ModelError when it is not one.
  void set_guide(TokenTransformer guide);
  bool guided() const { return !guide_.is_empty(); }
  bool one_step() const { return sampler_->config().one_step; }
  bool uses_features() const { return sampler_->config().feature_channels > 0; }
  VQAutoencoder& prior() { return prior_; }

 private:
  VQAutoencoder prior_;
  TokenTransformer sampler_;
  TokenTransformer guide_{nullptr};
};

// A whole BEV frame of any size: tiled into windows of the prior's size that overlap by
// `overlap` px (edges aligned to the frame; a frame smaller than a window is padded with
// probability 0 and cropped back), each refined, and the k-th samples of the tiles blended with
// weights that ramp up from each tile's border, so no tile edge shows.
struct RefineMapOptions {
  RefineOptions refine;
  int overlap = 48;         // px shared by neighbouring tiles
  double ego_col = -1;      // the ego (range feature origin) in pixels; negative = frame centre
  double ego_row = -1;
  int batch = 4;            // tiles per model call
  void check(int window) const;
};

struct RefineMapResult {
  int width = 0, height = 0, samples = 0;
  std::vector<float> sample;    // [K][6][H][W] blended sample probabilities
  std::vector<float> mean;      // [6][H][W] mean of the K samples (a probability map)
  std::vector<float> variance;  // [6][H][W] per-pixel variance of the K samples (uncertainty)
  int tiles = 0;
};

// prob: plane-major [6][H][W] probabilities in [0, 1]. `progress` is called after each batch
// with (tiles done, tiles).
RefineMapResult refine_map(Refiner& refiner, const float* prob, int height, int width,
                           const RefineMapOptions& opt,
                           const std::function<void(int, int)>& progress = {});

}  // namespace mapprior
