#pragma once
// The map prior: a VQ autoencoder (VQGAN-style) over 6-class layout windows.
// Encoder 6 x 192 x 192 -> 12 x 12 x d, nearest-code quantization with straight-through
// gradients, decoder back to 6 logits.
//
//   VQAutoencoder prior(PriorConfig{});
//   auto out = prior->forward(x);           // x: [B, 6, 192, 192] in {0, 1}
//   out.logits;                             // [B, 6, 192, 192]
//   torch::Tensor idx = prior->encode(x);   // [B, 12, 12] int64 code indices
//   torch::Tensor y = prior->decode_indices(idx).sigmoid();
#include <torch/torch.h>

#include "mapprior/model/config.h"

namespace mapprior {

// GroupNorm -> SiLU -> conv3x3, twice, plus a (1x1 when channels change) skip.
class ResBlockImpl : public torch::nn::Module {
 public:
  ResBlockImpl(int in_ch, int out_ch, int groups);
  torch::Tensor forward(const torch::Tensor& x);
  // Zeroes the last conv, so that the block starts as the identity (same channels only).
  void zero_residual();

 private:
  torch::nn::GroupNorm norm1_{nullptr}, norm2_{nullptr};
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr}, skip_{nullptr};
};
TORCH_MODULE(ResBlock);

class EncoderImpl : public torch::nn::Module {
 public:
  explicit EncoderImpl(const PriorConfig& cfg);
  torch::Tensor forward(const torch::Tensor& x);  // [B, C, H, W] -> [B, d, h, w]

 private:
  torch::nn::Sequential net_{nullptr};
};
TORCH_MODULE(Encoder);

class DecoderImpl : public torch::nn::Module {
 public:
  explicit DecoderImpl(const PriorConfig& cfg);
  torch::Tensor forward(const torch::Tensor& z);  // [B, d, h, w] -> logits [B, C, H, W]
  // The last convolution's weight: the adaptive GAN weight compares gradients here.
  torch::Tensor last_layer_weight() const { return conv_out_->weight; }

 private:
  torch::nn::Sequential net_{nullptr};
  torch::nn::Sequential head_{nullptr};  // PriorConfig::decoder_head_blocks (none: null)
  torch::nn::Conv2d conv_out_{nullptr};
};
TORCH_MODULE(Decoder);

struct QuantizerOutput {
  torch::Tensor z_q;      // [B, d, h, w], straight-through: forward = codes, backward = identity
  torch::Tensor indices;  // [B, h, w] int64
  torch::Tensor loss;     // codebook + beta * commitment, scalar
};

class VectorQuantizerImpl : public torch::nn::Module {
 public:
  VectorQuantizerImpl(int codebook_size, int code_dim, float beta);
  QuantizerOutput forward(const torch::Tensor& z);
  torch::Tensor lookup(const torch::Tensor& indices);  // [B, h, w] -> [B, d, h, w]
  torch::Tensor nearest(const torch::Tensor& z);       // [B, d, h, w] -> [B, h, w]

  // Replaces codes not used since the last restart with random encoder outputs of `z` (plus a
  // little noise, so two restarted codes differ). Returns how many were replaced. `gen` is the
  // caller's seeded generator, so restarts are reproducible.
  int restart_dead_codes(const torch::Tensor& z, torch::Generator& gen);
  // Fills the whole codebook from random encoder outputs (first training step).
  void init_from(const torch::Tensor& z, torch::Generator& gen);

  torch::Tensor codebook;  // [K, d]
  torch::Tensor usage;     // [K] float: uses since the last restart (a buffer, saved)

 private:
  float beta_;
};
TORCH_MODULE(VectorQuantizer);

struct PriorOutput {
  torch::Tensor logits;   // [B, C, H, W]
  torch::Tensor z_e;      // encoder output before quantization [B, d, h, w]
  torch::Tensor indices;  // [B, h, w]
  torch::Tensor vq_loss;  // scalar
};

class VQAutoencoderImpl : public torch::nn::Module {
 public:
  explicit VQAutoencoderImpl(const PriorConfig& cfg);
  PriorOutput forward(const torch::Tensor& x);
  torch::Tensor encode(const torch::Tensor& x);                // code indices [B, h, w]
  torch::Tensor decode_indices(const torch::Tensor& indices);  // logits [B, C, H, W]

  const PriorConfig& config() const { return cfg_; }
  Encoder encoder{nullptr};
  Decoder decoder{nullptr};
  VectorQuantizer quantizer{nullptr};

 private:
  PriorConfig cfg_;
};
TORCH_MODULE(VQAutoencoder);

// Stores 4-d weights channels-last (NHWC). oneDNN convolutions on CPU run several times faster
// that way (measured 8x for 32 channels at 96 x 96 on two cores). Call after .to(device) and
// before creating an optimizer; values and saved files are unchanged.
void use_channels_last(torch::nn::Module& m);

// Reconstruction loss: per-class weighted BCE (with pos_weight) + weighted soft Dice.
torch::Tensor reconstruction_loss(const torch::Tensor& logits, const torch::Tensor& target,
                                  const PriorConfig& cfg);

// Per-class intersection and union counts at threshold 0.5, as doubles (accumulate over batches).
struct IouCounts {
  std::array<double, kNumClasses> inter{}, uni{}, truth{};  // truth: ground-truth pixels
  void add(const torch::Tensor& logits, const torch::Tensor& target);
  // IoU of class c, or -1 when the class is absent from the ground truth (DESIGN §7: n/a).
  double iou(int c) const;
  // Mean over classes present in the ground truth.
  double miou() const;
};

}  // namespace mapprior
