#include "mapprior/model/vq_autoencoder.h"

namespace mapprior {

namespace nn = torch::nn;
namespace F = torch::nn::functional;

namespace {
nn::Conv2d conv(int in, int out, int k, int stride = 1) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(k / 2));
}
nn::GroupNorm norm(int groups, int ch) {
  return nn::GroupNorm(nn::GroupNormOptions(std::min(groups, ch), ch).eps(1e-6));
}
}  // namespace

ResBlockImpl::ResBlockImpl(int in_ch, int out_ch, int groups) {
  norm1_ = register_module("norm1", norm(groups, in_ch));
  conv1_ = register_module("conv1", conv(in_ch, out_ch, 3));
  norm2_ = register_module("norm2", norm(groups, out_ch));
  conv2_ = register_module("conv2", conv(out_ch, out_ch, 3));
  if (in_ch != out_ch) skip_ = register_module("skip", conv(in_ch, out_ch, 1));
}

void ResBlockImpl::zero_residual() {
  torch::NoGradGuard ng;
  conv2_->weight.zero_();
  if (conv2_->bias.defined()) conv2_->bias.zero_();
}

torch::Tensor ResBlockImpl::forward(const torch::Tensor& x) {
  auto h = conv1_(F::silu(norm1_(x)));
  h = conv2_(F::silu(norm2_(h)));
  return (skip_ ? skip_(x) : x) + h;
}

EncoderImpl::EncoderImpl(const PriorConfig& cfg) {
  cfg.check();
  const auto& ch = cfg.channels;
  const int levels = static_cast<int>(ch.size());
  nn::Sequential s;
  // Stage 1: 2 x 2 space-to-depth, then a 3 x 3 conv at half resolution.
  s->push_back(nn::Functional([](const torch::Tensor& x) { return torch::pixel_unshuffle(x, 2).contiguous(torch::MemoryFormat::ChannelsLast); }));
  s->push_back(conv(cfg.in_channels * 4, ch[0], 3));
  for (int i = 0; i < levels; ++i) {
    for (int r = 0; r < cfg.res_blocks[i]; ++r) s->push_back(ResBlock(ch[i], ch[i], cfg.groups));
    // Stride-2 stage: halve the resolution and move to the next level's width.
    if (i + 1 < levels) s->push_back(conv(ch[i], ch[i + 1], 3, 2));
  }
  s->push_back(norm(cfg.groups, ch.back()));
  s->push_back(nn::SiLU());
  s->push_back(conv(ch.back(), cfg.code_dim, 1));
  net_ = register_module("net", s);
}

torch::Tensor EncoderImpl::forward(const torch::Tensor& x) { return net_->forward(x); }

DecoderImpl::DecoderImpl(const PriorConfig& cfg) {
  cfg.check();
  const auto& ch = cfg.channels;
  const int levels = static_cast<int>(ch.size());
  nn::Sequential s;
  s->push_back(conv(cfg.code_dim, ch.back(), 3));
  for (int i = levels - 1; i >= 0; --i) {
    for (int r = 0; r < cfg.res_blocks[i]; ++r) s->push_back(ResBlock(ch[i], ch[i], cfg.groups));
    if (i > 0) {
      s->push_back(nn::Upsample(
          nn::UpsampleOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(torch::kNearest)));
      s->push_back(conv(ch[i], ch[i - 1], 3));
    }
  }
  s->push_back(norm(cfg.groups, ch[0]));
  s->push_back(nn::SiLU());
  net_ = register_module("net", s);
  if (cfg.decoder_head_blocks > 0) {
    nn::Sequential h;
    for (int r = 0; r < cfg.decoder_head_blocks; ++r) {
      ResBlock b(ch[0], ch[0], cfg.groups);
      b->zero_residual();
      h->push_back(b);
    }
    head_ = register_module("head", h);
  }
  // Last stage: logits for each pixel of a 2 x 2 block, then depth-to-space.
  conv_out_ = register_module("conv_out", conv(ch[0], cfg.in_channels * 4, 3));
}

torch::Tensor DecoderImpl::forward(const torch::Tensor& z) {
  auto h = net_->forward(z);
  if (head_) h = head_->forward(h);
  return torch::pixel_shuffle(conv_out_(h), 2).contiguous();
}

VectorQuantizerImpl::VectorQuantizerImpl(int codebook_size, int code_dim, float beta)
    : beta_(beta) {
  codebook = register_parameter(
      "codebook", torch::empty({codebook_size, code_dim})
                      .uniform_(-1.0 / codebook_size, 1.0 / codebook_size));
  usage = register_buffer("usage", torch::zeros({codebook_size}));
}

torch::Tensor VectorQuantizerImpl::nearest(const torch::Tensor& z) {
  auto zf = z.permute({0, 2, 3, 1}).reshape({-1, z.size(1)});
  // |z - e|^2 = |z|^2 - 2 z.e + |e|^2; |z|^2 does not change the argmin.
  auto d = codebook.pow(2).sum(1).unsqueeze(0) - 2 * torch::matmul(zf, codebook.t());
  return d.argmin(1).view({z.size(0), z.size(2), z.size(3)});
}

torch::Tensor VectorQuantizerImpl::lookup(const torch::Tensor& indices) {
  auto e = codebook.index_select(0, indices.reshape({-1}));
  return e.view({indices.size(0), indices.size(1), indices.size(2), -1}).permute({0, 3, 1, 2});
}

QuantizerOutput VectorQuantizerImpl::forward(const torch::Tensor& z) {
  QuantizerOutput out;
  torch::Tensor idx;
  {
    torch::NoGradGuard ng;
    idx = nearest(z);
    if (is_training())
      usage.add_(torch::bincount(idx.reshape({-1}), {}, codebook.size(0)).to(usage.dtype()));
  }
  auto zq = lookup(idx);
  out.loss = F::mse_loss(zq, z.detach()) + beta_ * F::mse_loss(z, zq.detach());
  out.z_q = z + (zq - z).detach();
  out.indices = idx;
  return out;
}

int VectorQuantizerImpl::restart_dead_codes(const torch::Tensor& z, torch::Generator& gen) {
  torch::NoGradGuard ng;
  auto dead = (usage == 0).nonzero().reshape({-1});
  const int n = static_cast<int>(dead.size(0));
  if (n > 0) {
    auto zf = z.detach().permute({0, 2, 3, 1}).reshape({-1, z.size(1)});
    auto pick = torch::randint(zf.size(0), {n}, gen, torch::kLong).to(zf.device());
    auto noise = torch::randn({n, zf.size(1)}, gen).to(zf.device()) * (zf.std() * 0.01 + 1e-6);
    codebook.index_copy_(0, dead, zf.index_select(0, pick) + noise);
  }
  usage.zero_();
  return n;
}

void VectorQuantizerImpl::init_from(const torch::Tensor& z, torch::Generator& gen) {
  torch::NoGradGuard ng;
  auto zf = z.detach().permute({0, 2, 3, 1}).reshape({-1, z.size(1)});
  const auto k = codebook.size(0);
  auto pick = torch::randint(zf.size(0), {k}, gen, torch::kLong).to(zf.device());
  auto noise = torch::randn({k, zf.size(1)}, gen).to(zf.device()) * (zf.std() * 0.01 + 1e-6);
  codebook.copy_(zf.index_select(0, pick) + noise);
  usage.zero_();
}

void use_channels_last(torch::nn::Module& m) {
  torch::NoGradGuard ng;
  for (auto& p : m.parameters(true))
    if (p.dim() == 4) p.set_data(p.data().contiguous(torch::MemoryFormat::ChannelsLast));
}

VQAutoencoderImpl::VQAutoencoderImpl(const PriorConfig& cfg) : cfg_(cfg) {
  cfg.check();
  encoder = register_module("encoder", Encoder(cfg));
  quantizer =
      register_module("quantizer", VectorQuantizer(cfg.codebook_size, cfg.code_dim, cfg.beta));
  decoder = register_module("decoder", Decoder(cfg));
}

PriorOutput VQAutoencoderImpl::forward(const torch::Tensor& x) {
  auto z = encoder(x);
  auto q = quantizer(z);
  PriorOutput out;
  out.z_e = z;
  out.logits = decoder(q.z_q);
  out.indices = q.indices;
  out.vq_loss = q.loss;
  return out;
}

torch::Tensor VQAutoencoderImpl::encode(const torch::Tensor& x) {
  return quantizer->nearest(encoder(x));
}

torch::Tensor VQAutoencoderImpl::decode_indices(const torch::Tensor& indices) {
  return decoder(quantizer->lookup(indices));
}

torch::Tensor reconstruction_loss(const torch::Tensor& logits, const torch::Tensor& target,
                                  const PriorConfig& cfg) {
  const int c = static_cast<int>(logits.size(1));
  auto opts = torch::TensorOptions().dtype(logits.dtype()).device(logits.device());
  auto cw = torch::tensor(std::vector<float>(cfg.class_weight.begin(), cfg.class_weight.begin() + c))
                .to(opts);
  auto pw = torch::tensor(std::vector<float>(cfg.pos_weight.begin(), cfg.pos_weight.begin() + c))
                .to(opts);
  cw = cw / cw.sum().clamp_min(1e-8);
  auto bce = F::binary_cross_entropy_with_logits(
      logits, target,
      F::BinaryCrossEntropyWithLogitsFuncOptions().pos_weight(pw.view({c, 1, 1})).reduction(
          torch::kNone));
  auto bce_c = bce.mean({0, 2, 3});
  auto p = torch::sigmoid(logits);
  auto inter = (p * target).sum({0, 2, 3});
  auto denom = p.sum({0, 2, 3}) + target.sum({0, 2, 3});
  auto dice_c = 1 - (2 * inter + 1) / (denom + 1);
  return cfg.bce_weight * (bce_c * cw).sum() + cfg.dice_weight * (dice_c * cw).sum();
}

void IouCounts::add(const torch::Tensor& logits, const torch::Tensor& target) {
  torch::NoGradGuard ng;
  auto pred = logits > 0;  // sigmoid > 0.5
  auto t = target > 0.5;
  auto inter = (pred & t).sum({0, 2, 3}).to(torch::kCPU, torch::kDouble);
  auto uni = (pred | t).sum({0, 2, 3}).to(torch::kCPU, torch::kDouble);
  auto truth = t.sum({0, 2, 3}).to(torch::kCPU, torch::kDouble);
  const int c = std::min<int>(kNumClasses, static_cast<int>(logits.size(1)));
  for (int i = 0; i < c; ++i) {
    this->inter[i] += inter[i].item<double>();
    this->uni[i] += uni[i].item<double>();
    this->truth[i] += truth[i].item<double>();
  }
}

double IouCounts::iou(int c) const { return truth[c] > 0 ? inter[c] / uni[c] : -1.0; }

double IouCounts::miou() const {
  double s = 0;
  int n = 0;
  for (int c = 0; c < kNumClasses; ++c)
    if (truth[c] > 0) {
      s += iou(c);
      ++n;
    }
  return n ? s / n : -1.0;
}

}  // namespace mapprior
