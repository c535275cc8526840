#include "mapprior/model/discriminator.h"

namespace mapprior {

namespace nn = torch::nn;

PatchDiscriminatorImpl::PatchDiscriminatorImpl(const PriorConfig& cfg) {
  nn::Sequential s;
  int ch = cfg.disc_channels;
  s->push_back(nn::Conv2d(nn::Conv2dOptions(cfg.in_channels, ch, 4).stride(2).padding(1)));
  s->push_back(nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(0.2)));
  for (int n = 1; n < cfg.disc_layers; ++n) {
    int next = cfg.disc_channels * std::min(1 << n, 8);
    s->push_back(nn::Conv2d(nn::Conv2dOptions(ch, next, 4).stride(2).padding(1).bias(false)));
    // GroupNorm rather than BatchNorm: real and fake batches are scored separately.
    s->push_back(nn::GroupNorm(nn::GroupNormOptions(std::min(8, next), next)));
    s->push_back(nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(0.2)));
    ch = next;
  }
  s->push_back(nn::Conv2d(nn::Conv2dOptions(ch, 1, 3).stride(1).padding(1)));
  net_ = register_module("net", s);
}

torch::Tensor PatchDiscriminatorImpl::forward(const torch::Tensor& x) { return net_->forward(x); }

torch::Tensor hinge_d_loss(const torch::Tensor& real_scores, const torch::Tensor& fake_scores) {
  return 0.5 * (torch::relu(1.0 - real_scores).mean() + torch::relu(1.0 + fake_scores).mean());
}

torch::Tensor adaptive_gan_weight(const torch::Tensor& rec_loss, const torch::Tensor& g_loss,
                                  const torch::Tensor& last_layer) {
  auto g_rec = torch::autograd::grad({rec_loss}, {last_layer}, {}, /*retain_graph=*/true)[0];
  auto g_gan = torch::autograd::grad({g_loss}, {last_layer}, {}, /*retain_graph=*/true)[0];
  return (g_rec.norm() / (g_gan.norm() + 1e-4)).clamp(0.0, 1e4).detach();
}

}  // namespace mapprior
