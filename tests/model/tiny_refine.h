#pragma once
// The tiny refine-model config shared by the model tests (refine, frontier sketch guidance).
#include "mapprior/model/config.h"
#include "mapprior/model/refine.h"
#include "mapprior/model/transformer.h"

namespace mapprior_test {

// A refine transformer of TransformerConfig::tiny() size for `pc`: its codes as vocabulary and
// condition, every feature channel, autoregressive or one-step.
inline mapprior::TransformerConfig refine_config(const mapprior::PriorConfig& pc, bool one_step) {
  mapprior::TransformerConfig c = mapprior::TransformerConfig::tiny();
  c.vocab_size = c.cond_vocab_size = pc.codebook_size;
  c.window = pc.latent_size();
  c.cond_length = c.z_length();
  c.feature_channels = mapprior::kRefineFeatureChannels;
  c.feature_embd = 8;
  c.one_step = one_step;
  return c;
}

}  // namespace mapprior_test
