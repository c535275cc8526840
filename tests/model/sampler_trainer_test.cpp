// Training the token transformer on a tiny random prior: a few steps lower the loss, resume
// continues at the saved step, Ctrl-C saves, and bad options are clear errors.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/lr_schedule.h"
#include "mapprior/model/refine.h"
#include "mapprior/model/sampler_trainer.h"
#include "mapprior/model/transformer.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {

// Road-like windows: a horizontal or vertical band with walkways and a divider.
void write_dataset(const fs::path& dir, int size, int n_train, int n_val) {
  fs::create_directories(dir);
  std::mt19937 rng(7);
  for (auto [name, n] : {std::pair<const char*, int>{"train.mpw", n_train}, {"val.mpw", n_val}}) {
    WindowDatasetWriter w(dir / name, kNumClasses, size, size);
    for (int i = 0; i < n; ++i) {
      std::vector<std::uint8_t> v(static_cast<std::size_t>(kNumClasses) * size * size, 0);
      const bool vertical = rng() % 2;
      const int centre = 8 + static_cast<int>(rng() % (size - 16)), half = 3 + static_cast<int>(rng() % 3);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const int d = std::abs((vertical ? x : y) - centre);
          auto at = [&](int c) -> std::uint8_t& { return v[(static_cast<std::size_t>(c) * size + y) * size + x]; };
          if (d < half) at(0) = 1;
          if (d >= half && d < half + 2) at(2) = 1;
          if (d == 0) at(5) = 1;
        }
      w.append(v.data(), {});
    }
    w.close();
  }
}

struct TinyRun {
  TempDir dir;
  fs::path prior, config;
  TinyRun() {
    write_dataset(dir / "ds", 32, 24, 8);
    torch::manual_seed(2);
    VQAutoencoder p(PriorConfig::tiny());
    prior = dir / "prior.safetensors";
    save_prior(p, prior, {{"note", "random"}}, StorageDtype::kF32);
    auto cfg = TransformerConfig::tiny();
    cfg.dropout = 0.1f;  // resume must restore the dropout generator too
    auto j = cfg.to_json();
    j.erase("vocab_size");  // taken from the prior
    j.erase("window");
    config = dir / "sampler.json";
    std::ofstream(config) << j.dump();
  }
  SamplerTrainOptions options(const std::string& run) const {
    SamplerTrainOptions o;
    o.prior = prior;
    o.data = dir / "ds";
    o.out = dir / run;
    o.config = config;
    o.batch_size = 8;
    o.val_batch = 16;
    o.eval_every = 5;
    o.log_every = 1;
    o.lr = 3e-3;
    return o;
  }
};

int lines(const fs::path& p) {
  std::ifstream in(p);
  int n = 0;
  for (std::string l; std::getline(in, l);) ++n;
  return n;
}

}  // namespace

TEST(SamplerTrainer, FewStepsLowerTheLossAndExport) {
  TinyRun s;
  auto o = s.options("a");
  o.steps = 30;
  o.pixel_augment = true;  // the resume test covers the default
  SamplerTrainResult r = train_sampler(o);
  EXPECT_EQ(r.step, 30);
  EXPECT_LT(r.last_loss, r.first_loss * 0.8) << r.first_loss << " -> " << r.last_loss;
  EXPECT_LT(r.val_loss, std::log(16.0));  // better than uniform over 16 codes
  ASSERT_TRUE(fs::exists(o.out / "sampler.safetensors"));
  std::string mode;
  TokenTransformer back = load_sampler(o.out / "sampler.safetensors", &mode);
  EXPECT_EQ(mode, "uncond");
  EXPECT_EQ(back->config().vocab_size, 16);
  EXPECT_EQ(back->config().window, 8);
  auto card = read_safetensors_metadata(o.out / "sampler.safetensors");
  auto c = nlohmann::json::parse(card.at(kCardKey));
  EXPECT_EQ(c["step"], 30);
  EXPECT_EQ(c["prior_id"], weights_id(s.prior));
  EXPECT_GE(lines(o.out / "metrics.jsonl"), 30);
}

TEST(LrSchedule, CosineFallsFromLrToTheMinimumAtTheLastStep) {
  const LrSchedule c{"cosine", 4e-4, 0.05, 1000};
  c.check();
  EXPECT_DOUBLE_EQ(c.at(0), 4e-4);
  EXPECT_NEAR(c.at(500), 0.5 * (4e-4 + 2e-5), 1e-12);  // halfway: the mean of both ends
  EXPECT_NEAR(c.at(1000), 2e-5, 1e-12);
  EXPECT_NEAR(c.at(5000), 2e-5, 1e-12);                 // past the end it stays there
  EXPECT_GT(c.at(250), c.at(750));
  EXPECT_DOUBLE_EQ((LrSchedule{"constant", 4e-4, 0.05, 0}.at(777)), 4e-4);
  EXPECT_THROW((LrSchedule{"cosine", 4e-4, 0.05, 0}.check()), InputError);  // needs --steps
  EXPECT_THROW((LrSchedule{"linear", 4e-4, 0.05, 10}.check()), InputError);
  EXPECT_THROW((LrSchedule{"cosine", 4e-4, 1.5, 10}.check()), InputError);
}

TEST(SamplerTrainer, CosineScheduleReachesItsMinimumAtTheLastStep) {
  TinyRun s;
  auto o = s.options("cos");
  o.steps = 10;
  o.lr_schedule = "cosine";
  o.lr_min_ratio = 0.1;
  train_sampler(o);
  std::ifstream in(o.out / "metrics.jsonl");
  std::vector<double> lr;
  for (std::string l; std::getline(in, l);) {
    auto j = nlohmann::json::parse(l);
    if (j.contains("lr")) lr.push_back(j["lr"].get<double>());
  }
  ASSERT_EQ(lr.size(), 10u);
  for (std::size_t i = 1; i < lr.size(); ++i) EXPECT_LT(lr[i], lr[i - 1]);
  EXPECT_NEAR(lr.back(), 3e-4, 1e-9);  // 3e-3 * 0.1
  o.steps = 0;
  o.minutes = 1;
  o.resume = true;
  EXPECT_THROW(train_sampler(o), InputError);  // cosine without --steps has no end to decay to
}

TEST(SamplerTrainer, ResumeContinuesAtTheSavedStepAndMatchesOneRun) {
  TinyRun s;
  auto whole = s.options("whole");
  whole.steps = 12;
  SamplerTrainResult rw = train_sampler(whole);
  auto part = s.options("part");
  part.steps = 5;
  EXPECT_EQ(train_sampler(part).step, 5);
  part.steps = 12;
  EXPECT_THROW(train_sampler(part), InputError);  // a run exists: needs --resume
  part.resume = true;
  SamplerTrainResult rp = train_sampler(part);
  EXPECT_EQ(rp.step, 12);
  EXPECT_EQ(rp.samples, 7 * 8);  // only the remaining steps ran
  EXPECT_TRUE(fs::exists(part.out / "codes.bin"));  // encoded windows, reloaded on resume
  // Same seed, same batches, resumed optimizer: the same weights as one uninterrupted run.
  auto a = read_safetensors(whole.out / "sampler.safetensors");
  auto b = read_safetensors(part.out / "sampler.safetensors");
  for (const auto& [name, t] : a.tensors) EXPECT_TRUE(torch::allclose(t, b.tensors.at(name), 1e-4, 1e-5)) << name;
  EXPECT_NEAR(rw.val_loss, rp.val_loss, 1e-4);
}

TEST(SamplerTrainer, InterruptSavesAndBadOptionsAreClear) {
  TinyRun s;
  auto o = s.options("int");
  o.steps = 1000;
  request_interrupt();
  SamplerTrainResult r = train_sampler(o);
  clear_interrupt();
  EXPECT_TRUE(r.interrupted);
  EXPECT_TRUE(fs::exists(o.out / "checkpoint.pt"));
  EXPECT_TRUE(fs::exists(o.out / "sampler.safetensors"));

  auto bad = s.options("bad");
  bad.steps = 1;
  bad.mode = "sketch";
  EXPECT_THROW(train_sampler(bad), InputError);
  bad.mode = "uncond";
  bad.prior = s.dir / "nope.safetensors";
  try {
    train_sampler(bad);
    FAIL();
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("mapprior train prior"), std::string::npos);
  }
  bad.prior = s.prior;
  bad.steps = 0;
  EXPECT_THROW(train_sampler(bad), InputError);  // never stops
  // A config whose vocabulary disagrees with the prior.
  auto j = TransformerConfig::tiny().to_json();
  j["vocab_size"] = 32;
  std::ofstream(s.dir / "wrong.json") << j.dump();
  bad.steps = 1;
  bad.config = s.dir / "wrong.json";
  EXPECT_THROW(train_sampler(bad), InputError);
  EXPECT_FALSE(fs::exists(s.dir / "bad" / "checkpoint.pt"));
}

TEST(SamplerTrainer, RefineModeTrainsResumesAndExports) {
  TinyRun s;
  auto o = s.options("refine");
  o.mode = "refine";
  o.steps = 20;
  SamplerTrainResult r = train_sampler(o);
  EXPECT_EQ(r.step, 20);
  EXPECT_LT(r.last_loss, r.first_loss) << r.first_loss << " -> " << r.last_loss;
  EXPECT_TRUE(fs::exists(o.out / "refine-cache.bin"));  // simulated y' and codes, once per run
  std::string mode;
  TokenTransformer back = load_sampler(o.out / "sampler.safetensors", &mode);
  EXPECT_NE(mode.find("refine"), std::string::npos) << mode;
  EXPECT_EQ(back->config().cond_length, back->config().z_length());  // c = E(y'), one per cell
  EXPECT_EQ(back->config().feature_channels, kRefineFeatureChannels);
  EXPECT_FALSE(back->config().one_step);
  // Resume continues at the saved step and runs only the remaining ones.
  o.steps = 25;
  o.resume = true;
  SamplerTrainResult rr = train_sampler(o);
  EXPECT_EQ(rr.step, 25);
  EXPECT_EQ(rr.samples, 5 * 8);
  auto card = nlohmann::json::parse(read_safetensors_metadata(o.out / "sampler.safetensors").at(kCardKey));
  EXPECT_EQ(card["step"], 25);
  // The one-step variant without features (an ablation) is a refine model the Refiner accepts.
  auto q = s.options("one");
  q.mode = "refine";
  q.one_step = true;
  q.features = false;
  q.steps = 3;
  EXPECT_EQ(train_sampler(q).step, 3);
  TokenTransformer one = load_sampler(q.out / "sampler.safetensors");
  EXPECT_TRUE(one->config().one_step);
  EXPECT_EQ(one->config().feature_channels, 0);
  Refiner refiner(load_prior(s.prior), one);
  EXPECT_TRUE(refiner.one_step());
}
