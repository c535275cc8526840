// The token transformer and sampling: the KV cache gives the full pass's logits, top-k/top-p
// masks on hand-made logits, seeded sampling, config and save/load round trips.
#include <gtest/gtest.h>

#include <cmath>

#include "mapprior/core/error.h"
#include "mapprior/model/sampling.h"
#include "mapprior/model/transformer.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;

namespace {

float max_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<float>();
}

// Full forward vs start() + step() one token at a time, and vs extend() in chunks.
void expect_cache_matches(TransformerConfig cfg) {
  torch::manual_seed(3);
  TokenTransformer gpt(cfg);
  gpt->eval();
  torch::NoGradGuard ng;
  const long B = 2, N = cfg.z_length();
  auto z = torch::randint(cfg.vocab_size, {B, N}, torch::kLong);
  auto order = torch::tensor({3L, 5L});
  torch::Tensor cond, feat;
  if (cfg.cond_length) cond = torch::randint(cfg.cond_vocab_size, {B, cfg.cond_length}, torch::kLong);
  if (cfg.feature_channels) feat = torch::randn({B, cfg.feature_channels, cfg.window, cfg.window});
  auto full = gpt->forward(z, order, cond, feat);
  ASSERT_EQ(full.sizes(), (std::vector<long>{B, N, cfg.vocab_size}));

  KVCache cache;
  std::vector<torch::Tensor> rows{gpt->start(cache, order, cond, feat)};
  for (long t = 0; t + 1 < N; ++t) rows.push_back(gpt->step(cache, z.select(1, t), t));
  auto inc = torch::stack(rows, 1);
  EXPECT_LT(max_diff(full, inc), 1e-5f);
  EXPECT_EQ(cache.fed, cfg.cond_length + N);
  EXPECT_EQ(cache.k[0].size(2), cfg.cond_length + N);

  // Chunks of 5: extend returns the rows predicting the positions after each fed token.
  KVCache c2;
  std::vector<torch::Tensor> parts{gpt->start(c2, order, cond, feat).unsqueeze(1)};
  for (long t = 0; t + 1 < N; t += 5) {
    long n = std::min<long>(5, N - 1 - t);
    parts.push_back(gpt->extend(c2, z.slice(1, t, t + n), t));
  }
  EXPECT_LT(max_diff(full, torch::cat(parts, 1)), 1e-5f);
  // A prefix of z predicts the same first rows (causality).
  auto prefix = gpt->forward(z.slice(1, 0, 7), order, cond, feat);
  EXPECT_LT(max_diff(prefix, full.slice(1, 0, 7)), 1e-5f);
  // Out-of-order feeding is refused.
  EXPECT_THROW(gpt->step(c2, z.select(1, 0), 0), ModelError);
}

}  // namespace

TEST(Transformer, KvCacheGivesTheFullPassLogits) { expect_cache_matches(TransformerConfig::tiny()); }

TEST(Transformer, KvCacheWithConditionAndFeatures) {
  auto cfg = TransformerConfig::tiny();
  cfg.cond_vocab_size = 5;
  cfg.cond_length = 6;
  cfg.feature_channels = 3;
  cfg.feature_embd = 8;
  expect_cache_matches(cfg);
}

TEST(Transformer, OrderTokenAndFeaturesChangeThePrediction) {
  auto cfg = TransformerConfig::tiny();
  cfg.feature_channels = 2;
  cfg.feature_embd = 8;
  torch::manual_seed(1);
  TokenTransformer gpt(cfg);
  gpt->eval();
  torch::NoGradGuard ng;
  auto z = torch::randint(cfg.vocab_size, {1, cfg.z_length()}, torch::kLong);
  auto f = torch::randn({1, 2, cfg.window, cfg.window});
  auto a = gpt->forward(z, torch::tensor({0L}), {}, f);
  EXPECT_GT(max_diff(a, gpt->forward(z, torch::tensor({1L}), {}, f)), 1e-4f);
  // Features of cell 5 only change the rows at and after 5.
  auto f2 = f.clone();
  f2[0][0][1][1] += 3.0;  // cell 1 * 4 + 1 = 5
  auto b = gpt->forward(z, torch::tensor({0L}), {}, f2);
  EXPECT_LT(max_diff(a.slice(1, 0, 5), b.slice(1, 0, 5)), 1e-6f);
  EXPECT_GT(max_diff(a.select(1, 5), b.select(1, 5)), 1e-4f);
  // Wrong inputs are clear errors.
  EXPECT_THROW(gpt->forward(z, torch::tensor({0L})), ModelError);
  EXPECT_THROW(gpt->forward(z, torch::tensor({0L}), torch::zeros({1, 3}, torch::kLong), f), ModelError);
}

TEST(TransformerConfig, JsonRoundTripAndChecks) {
  auto c = TransformerConfig::tiny();
  EXPECT_EQ(TransformerConfig::from_json(c.to_json()).to_json(), c.to_json());
  auto j = c.to_json();
  j["n_layers"] = 3;
  EXPECT_THROW(TransformerConfig::from_json(j), ModelError);
  c.n_embd = 30;  // not a multiple of 4 heads... tiny has 2 heads; 31 is odd
  c.n_embd = 31;
  EXPECT_THROW(c.check(), ModelError);
  c = TransformerConfig::tiny();
  c.cond_length = 4;  // without a condition vocabulary
  EXPECT_THROW(c.check(), ModelError);
}

// fuzz/sampler_config_fuzz.cpp found {"window": 444444444}: accepted, and window^2 then
// overflowed int in sequence_length(). Sizes now have upper bounds.
TEST(TransformerConfig, SizesTooLargeForTheirPositionCountsAreModelErrors) {
  auto j = TransformerConfig::tiny().to_json();
  j["window"] = 444444444;
  EXPECT_THROW(TransformerConfig::from_json(j).check(), ModelError);
  j["window"] = 256;
  EXPECT_NO_THROW(TransformerConfig::from_json(j).check());
  EXPECT_EQ(TransformerConfig::from_json(j).z_length(), 65536);
  j = TransformerConfig::tiny().to_json();
  j["cond_vocab_size"] = 16;
  j["cond_length"] = 2000000000;
  EXPECT_THROW(TransformerConfig::from_json(j).check(), ModelError);
}

// As for PriorConfig (fuzz/prior_config_fuzz.cpp found it there; the sampler's copy had the same
// cast): 1e10 for an int field was undefined behaviour and 2^32 + 2 wrapped to 2.
TEST(TransformerConfig, NumbersOutsideIntAreModelErrors) {
  for (const nlohmann::json& v : {nlohmann::json(1e10), nlohmann::json(4294967298ull),
                                  nlohmann::json(2.5), nlohmann::json(-1e300)}) {
    auto j = TransformerConfig::tiny().to_json();
    j["n_layer"] = v;
    try {
      TransformerConfig::from_json(j);
      ADD_FAILURE() << v.dump() << " accepted";
    } catch (const ModelError& e) {
      EXPECT_NE(std::string(e.what()).find("'n_layer' (" + v.dump() + ") is not a whole number"),
                std::string::npos)
          << e.what();
    }
  }
  auto j = TransformerConfig::tiny().to_json();
  j["n_layer"] = 3.0;
  EXPECT_EQ(TransformerConfig::from_json(j).n_layer, 3);
}

TEST(Sampling, TopKKeepsTheKLargestAndTies) {
  auto l = torch::tensor({{1.0f, 5.0f, 3.0f, 2.0f, 4.0f}, {1.0f, 3.0f, 3.0f, 0.0f, -1.0f}});
  auto f = top_k_filter(l, 2);
  auto keep = torch::isfinite(f);
  EXPECT_TRUE(torch::equal(keep[0], torch::tensor({false, true, false, false, true})));
  EXPECT_TRUE(torch::equal(keep[1], torch::tensor({false, true, true, false, false})));
  EXPECT_TRUE(torch::equal(f[0][1], l[0][1]));  // kept logits are unchanged
  EXPECT_TRUE(torch::equal(top_k_filter(l, 0), l));
}

TEST(Sampling, TopPKeepsTheSmallestNucleus) {
  // Probabilities 0.5, 0.3, 0.15, 0.05 (shuffled); mass before each: 0, 0.5, 0.8, 0.95.
  auto l = torch::log(torch::tensor({{0.15, 0.5, 0.05, 0.3}}, torch::kDouble));
  auto keep = [&](float p) { return torch::isfinite(top_p_filter(l, p))[0]; };
  EXPECT_TRUE(torch::equal(keep(0.7f), torch::tensor({false, true, false, true})));
  EXPECT_TRUE(torch::equal(keep(0.5f), torch::tensor({false, true, false, false})));
  EXPECT_TRUE(torch::equal(keep(0.81f), torch::tensor({true, true, false, true})));
  EXPECT_TRUE(torch::equal(keep(0.01f), torch::tensor({false, true, false, false})));
  EXPECT_TRUE(torch::equal(keep(1.0f), torch::tensor({true, true, true, true})));
}

TEST(Sampling, SameSeedSameSamplesAndRightFrequencies) {
  auto probs = torch::tensor({0.7, 0.2, 0.1, 0.0}, torch::kDouble);
  auto l = torch::log(probs).to(torch::kFloat).unsqueeze(0).expand({4000, 4}).contiguous();
  SamplingOptions opt;
  auto g1 = make_generator(11), g2 = make_generator(11), g3 = make_generator(12);
  auto a = sample_logits(l, opt, g1), b = sample_logits(l, opt, g2), c = sample_logits(l, opt, g3);
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_FALSE(torch::equal(a, c));
  auto counts = torch::bincount(a, {}, 4).to(torch::kDouble) / 4000.0;
  EXPECT_NEAR(counts[0].item<double>(), 0.7, 0.03);
  EXPECT_NEAR(counts[1].item<double>(), 0.2, 0.03);
  EXPECT_NEAR(counts[2].item<double>(), 0.1, 0.03);
  EXPECT_EQ(counts[3].item<double>(), 0.0);  // zero probability is never drawn
  // top-k 1 is greedy; a low temperature nearly so.
  opt.top_k = 1;
  EXPECT_EQ(sample_logits(l, opt, g1).eq(0).all().item<bool>(), true);
  opt.top_k = 2;
  EXPECT_EQ(sample_logits(l, opt, g1).le(1).all().item<bool>(), true);
  opt.top_k = 0;
  opt.temperature = 0.0f;
  EXPECT_THROW(sample_logits(l, opt, g1), InputError);
}

TEST(Sampler, SaveLoadRoundTrip) {
  mapprior_test::TempDir tmp;
  torch::manual_seed(5);
  TokenTransformer gpt(TransformerConfig::tiny());
  gpt->eval();
  save_sampler(gpt, tmp / "s.safetensors", "uncond", {{"note", "test"}}, StorageDtype::kF32);
  std::string mode;
  TokenTransformer back = load_sampler(tmp / "s.safetensors", &mode);
  EXPECT_EQ(mode, "uncond");
  EXPECT_EQ(back->config().to_json(), gpt->config().to_json());
  torch::NoGradGuard ng;
  auto z = torch::randint(16, {1, 16}, torch::kLong);
  EXPECT_TRUE(torch::equal(gpt->forward(z, torch::tensor({2L})), back->forward(z, torch::tensor({2L}))));
  EXPECT_THROW(load_sampler(tmp / "missing.safetensors"), ModelError);
}
