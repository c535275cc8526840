#pragma once
// PatchGAN discriminator (pix2pix / VQGAN) with the hinge loss and the adaptive weight
// lambda = |grad L_rec| / (|grad L_gan| + 1e-4) at the decoder's last layer.
//
//   PatchDiscriminator disc(cfg);
//   torch::Tensor d_loss = hinge_d_loss(disc->forward(real), disc->forward(fake.detach()));
//   torch::Tensor g_loss = -disc->forward(fake).mean();
//   torch::Tensor lambda = adaptive_gan_weight(rec_loss, g_loss, prior->decoder->last_layer_weight());
#include <torch/torch.h>

#include "mapprior/model/config.h"

namespace mapprior {

class PatchDiscriminatorImpl : public torch::nn::Module {
 public:
  explicit PatchDiscriminatorImpl(const PriorConfig& cfg);
  // x: [B, C, H, W] in [0, 1] -> patch scores [B, 1, h, w].
  torch::Tensor forward(const torch::Tensor& x);

 private:
  torch::nn::Sequential net_{nullptr};
};
TORCH_MODULE(PatchDiscriminator);

torch::Tensor hinge_d_loss(const torch::Tensor& real_scores, const torch::Tensor& fake_scores);
// Detached scalar, clamped to [0, 1e4]. Both losses must still have their graphs.
torch::Tensor adaptive_gan_weight(const torch::Tensor& rec_loss, const torch::Tensor& g_loss,
                                  const torch::Tensor& last_layer);

}  // namespace mapprior
