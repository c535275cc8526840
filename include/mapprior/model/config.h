#pragma once
// Configuration of the map prior (VQ autoencoder) and its PatchGAN discriminator, as JSON.
//
//   PriorConfig cfg = PriorConfig::from_json(nlohmann::json::parse(text));  // or PriorConfig{}
//   cfg.check();                                   // throws ModelError naming the bad field
//   std::string text = cfg.to_json().dump(2);
//   PriorConfig tiny = PriorConfig::tiny();        // for tests
#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapprior/core/classes.h"

namespace mapprior {

struct PriorConfig {
  int in_channels = kNumClasses;  // layout classes in and logits out
  int image_size = kWindowPixels; // pixels a side; must be latent_size * 2^stages
  // Width after each stride-2 stage: level i works at image_size / 2^(i+1), so four stages give
  // 96, 48, 24, 12 for 192 windows. The first stage is a 2 x 2 space-to-depth (pixel unshuffle)
  // and a 3 x 3 conv, and the decoder ends with the mirror (conv to 4 * classes, pixel shuffle):
  // no convolution runs at full resolution, where small channel counts are slow on CPUs, yet
  // every output pixel has its own logits, so 2 px dividers stay representable.
  std::vector<int> channels = {32, 64, 96, 128};
  // Residual blocks at each level (encoder; the decoder mirrors it).
  std::vector<int> res_blocks = {1, 1, 1, 2};
  // Extra residual blocks at the decoder's last level (channels[0], half resolution), before
  // its output conv. Each starts as the identity (its last conv zeroed), so a prior can be
  // grown from one without them and fine-tuned decoder-only: same codes, more decoder.
  int decoder_head_blocks = 0;
  int groups = 8;           // GroupNorm groups; every channel count must be divisible by it
  int codebook_size = 512;  // K codes
  int code_dim = 64;        // d
  float beta = 0.25f;       // commitment weight
  int restart_every = 200;  // steps between dead-code restarts (0 = never)

  // Loss. Per-class weights multiply both BCE and Dice terms; pos_weight boosts positives in BCE.
  std::array<float, kNumClasses> class_weight = {1.0f, 1.5f, 1.0f, 2.0f, 0.25f, 2.0f};
  std::array<float, kNumClasses> pos_weight = {1.0f, 2.0f, 1.0f, 4.0f, 1.0f, 4.0f};
  float bce_weight = 1.0f;
  float dice_weight = 1.0f;

  // Discriminator (PatchGAN, hinge). Off until disc_start steps; disc_start < 0 disables it.
  int disc_start = -1;
  float disc_weight = 0.8f;  // multiplies the adaptive weight
  int disc_channels = 32;
  int disc_layers = 3;       // stride-2 4x4 conv layers

  // The latent grid side: image_size / 2^stages.
  int latent_size() const;
  int stages() const { return static_cast<int>(channels.size()); }

  // Throws ModelError naming the field and the fix.
  void check() const;
  nlohmann::json to_json() const;
  // Unknown keys are an error (a typo should not silently give the default).
  static PriorConfig from_json(const nlohmann::json& j);
  static PriorConfig tiny();  // small and fast, 32 x 32 windows, for tests
};

}  // namespace mapprior
