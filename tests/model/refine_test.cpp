// Refine pieces on tiny models: the feature layout (pooled sub-cells, range), the one-step
// transformer's bidirectional attention, and Refiner's shapes and determinism.
#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior/model/refine.h"
#include "tiny_refine.h"

using namespace mapprior;
using mapprior_test::refine_config;

TEST(RefineFeatures, PoolsSubcellsClassMajorThenRange) {
  // 32 px window, 2 x 2 tokens of 16 px: sub-cells of 4 px.
  auto prob = torch::zeros({1, 6, 32, 32});
  prob[0][2].slice(0, 0, 4).slice(1, 4, 8).fill_(1.0);  // class 2, token (0,0), sub-cell (0,1)
  auto range = torch::full({1, 1, 32, 32}, 0.25);
  auto f = refine_features(prob, range, 2);
  ASSERT_EQ(f.sizes(), (std::vector<int64_t>{1, kRefineFeatureChannels, 2, 2}));
  const int ch = 2 * 16 + 0 * 4 + 1;
  EXPECT_FLOAT_EQ(f[0][ch][0][0].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(f[0][ch][0][1].item<float>(), 0.0f);
  EXPECT_FLOAT_EQ(f.slice(1, 0, 96).sum().item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(f[0][96][1][1].item<float>(), 0.25f);
}

TEST(RefineFeatures, RangeGrowsFromTheEgo) {
  auto r = refine_range(192, 0, 0, 96, 96);
  EXPECT_LT(r[0][0][96][96].item<float>(), 0.01f);
  // A corner pixel centre is (95.5, 95.5) px = 67.5 m away, over 55 m.
  EXPECT_NEAR(r[0][0][0][0].item<float>(), 95.5 * std::sqrt(2.0) * 0.5 / 55.0, 1e-4);
}

TEST(OneStep, AttendsBothWaysAndNeedsFullCondition) {
  TransformerConfig c = TransformerConfig::tiny();
  c.cond_vocab_size = c.vocab_size;
  c.cond_length = c.z_length();
  c.one_step = true;
  c.feature_channels = 5;
  c.feature_embd = 8;
  torch::manual_seed(1);
  TokenTransformer m(c);
  m->eval();
  torch::NoGradGuard ng;
  auto cond = torch::randint(c.vocab_size, {2, c.z_length()}, torch::kLong);
  auto feat = torch::randn({2, 5, c.window, c.window});
  auto a = m->forward_one_step(cond, feat);
  ASSERT_EQ(a.sizes(), (std::vector<int64_t>{2, c.z_length(), c.vocab_size}));
  auto cond2 = cond.clone();
  cond2[0][c.z_length() - 1] = (cond[0][c.z_length() - 1].item<long>() + 1) % c.vocab_size;
  auto b = m->forward_one_step(cond2, feat);
  // The first cell sees the last condition token (no causal mask).
  EXPECT_GT((a[0][0] - b[0][0]).abs().max().item<float>(), 1e-6f);
  EXPECT_THROW(m->forward(cond, torch::zeros({2}, torch::kLong), cond, feat), ModelError);
  TransformerConfig bad = c;
  bad.cond_length = 3;
  EXPECT_THROW(bad.check(), ModelError);
}

namespace {
VQAutoencoder tiny_prior() {
  torch::manual_seed(2);
  return VQAutoencoder(PriorConfig::tiny());
}
}  // namespace

TEST(Refiner, GivesKSamplesPerWindowDeterministically) {
  auto prior = tiny_prior();
  const auto& pc = prior->config();
  torch::manual_seed(3);
  Refiner r(prior, TokenTransformer(refine_config(pc, false)));
  auto prob = torch::rand({2, 6, pc.image_size, pc.image_size});
  auto range = refine_range(pc.image_size, 0, 0, pc.image_size / 2.0, pc.image_size / 2.0).expand({2, 1, -1, -1});
  RefineOptions opt;
  opt.samples = 3;
  opt.seed = 5;
  auto a = r.refine(prob, range, opt);
  ASSERT_EQ(a.samples.sizes(), (std::vector<int64_t>{2, 3, 6, pc.image_size, pc.image_size}));
  EXPECT_GE(a.samples.min().item<float>(), 0.f);
  EXPECT_LE(a.samples.max().item<float>(), 1.f);
  auto b = r.refine(prob, range, opt);
  EXPECT_TRUE(torch::equal(a.codes, b.codes));
  opt.seed = 6;
  EXPECT_FALSE(torch::equal(a.codes, r.refine(prob, range, opt).codes));
}

TEST(Refiner, OneStepGivesOneSampleAndRejectsUnconditionalModels) {
  auto prior = tiny_prior();
  const auto& pc = prior->config();
  Refiner r(prior, TokenTransformer(refine_config(pc, true)));
  auto prob = torch::rand({1, 6, pc.image_size, pc.image_size});
  auto range = torch::zeros({1, 1, pc.image_size, pc.image_size});
  RefineOptions opt;
  auto out = r.refine(prob, range, opt);
  EXPECT_EQ(out.samples.size(1), 1);
  TransformerConfig unc = TransformerConfig::tiny();
  unc.vocab_size = pc.codebook_size;
  unc.window = pc.latent_size();
  EXPECT_THROW(Refiner(prior, TokenTransformer(unc)), ModelError);
  EXPECT_THROW(r.refine(torch::rand({1, 3, pc.image_size, pc.image_size}), range, opt), InputError);
}

TEST(Refiner, GuideSteersTheSamplesTowardsTheOneStepModel) {
  auto prior = tiny_prior();
  const auto& pc = prior->config();
  torch::manual_seed(4);
  Refiner ar(prior, TokenTransformer(refine_config(pc, false)));
  torch::manual_seed(5);
  TokenTransformer guide(refine_config(pc, true));
  {  // A sure guide: an untrained head gives near-uniform codes, so sharpen its logits.
    torch::NoGradGuard ng;
    guide->named_parameters()["head.weight"].mul_(200.0);
  }
  Refiner one(prior, guide);
  auto prob = torch::rand({2, 6, pc.image_size, pc.image_size});
  auto range = refine_range(pc.image_size, 0, 0, pc.image_size / 2.0, pc.image_size / 2.0).expand({2, 1, -1, -1});
  RefineOptions opt;
  opt.samples = 4;
  const auto target = one.refine(prob, range, opt).codes;  // [2, 1, N] argmax of the guide
  const auto unguided = ar.refine(prob, range, opt).codes;  // [2, 4, N]
  ar.set_guide(guide);
  EXPECT_TRUE(ar.guided());
  opt.guide_weight = 0;  // off: the same draws as without a guide
  EXPECT_TRUE(torch::equal(ar.refine(prob, range, opt).codes, unguided));
  // A heavy guide makes every sample its argmax (the nucleus shrinks to one code per cell).
  opt.guide_weight = 60;
  const auto steered = ar.refine(prob, range, opt).codes;
  EXPECT_TRUE(torch::equal(steered, target.expand_as(steered)));
  EXPECT_FALSE(torch::equal(unguided, target.expand_as(unguided)));
  // Product of experts with weight 1: agreement with the guide lies in between.
  opt.guide_weight = 1;
  const auto agree = [&](const torch::Tensor& c) {
    return c.eq(target.expand_as(c)).to(torch::kFloat).mean().item<float>();
  };
  const float mid = agree(ar.refine(prob, range, opt).codes);
  EXPECT_GT(mid, agree(unguided));
  EXPECT_LT(mid, 1.0f);
}

TEST(Refiner, GuideMustBeAOneStepModelOfTheSamePrior) {
  auto prior = tiny_prior();
  const auto& pc = prior->config();
  Refiner ar(prior, TokenTransformer(refine_config(pc, false)));
  EXPECT_THROW(ar.set_guide(TokenTransformer(refine_config(pc, false))), ModelError);
  TransformerConfig other = refine_config(pc, true);
  other.vocab_size = other.cond_vocab_size = pc.codebook_size * 2;
  EXPECT_THROW(ar.set_guide(TokenTransformer(other)), ModelError);
  EXPECT_FALSE(ar.guided());
  RefineOptions opt;
  opt.guide_weight = -1;
  EXPECT_THROW(opt.check(), InputError);
}
