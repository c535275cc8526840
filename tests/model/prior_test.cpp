// The map prior on a tiny config: shapes, learning, bit-exact save/load, determinism, resume,
// interrupt, and clear errors for bad weights files.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/discriminator.h"
#include "mapprior/model/safetensors.h"
#include "mapprior/model/sampler_trainer.h"
#include "mapprior/model/trainer.h"
#include "mapprior/model/vq_autoencoder.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {

// Road-like windows: a horizontal or vertical road band with a centre divider and walkways.
std::vector<std::uint8_t> synthetic_window(int size, std::mt19937& rng) {
  std::vector<std::uint8_t> v(static_cast<std::size_t>(kNumClasses) * size * size, 0);
  auto at = [&](int c, int y, int x) -> std::uint8_t& {
    return v[(static_cast<std::size_t>(c) * size + y) * size + x];
  };
  const bool vertical = rng() % 2;
  const int centre = 8 + static_cast<int>(rng() % (size - 16));
  const int half = 3 + static_cast<int>(rng() % 3);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const int d = std::abs((vertical ? x : y) - centre);
      if (d < half) at(0, y, x) = 1;
      if (d >= half && d < half + 2) at(2, y, x) = 1;
      if (d == 0) at(5, y, x) = 1;
    }
  return v;
}

void write_dataset(const fs::path& dir, int size, int n_train, int n_val) {
  fs::create_directories(dir);
  std::mt19937 rng(7);
  for (auto [name, n] : {std::pair<const char*, int>{"train.mpw", n_train}, {"val.mpw", n_val}}) {
    WindowDatasetWriter w(dir / name, kNumClasses, size, size);
    for (int i = 0; i < n; ++i) w.append(synthetic_window(size, rng).data(), {});
    w.close();
  }
}

torch::Tensor synthetic_batch(int n, int size, unsigned seed) {
  std::mt19937 rng(seed);
  auto x = torch::empty({n, kNumClasses, size, size});
  for (int i = 0; i < n; ++i) {
    auto v = synthetic_window(size, rng);
    auto t = torch::from_blob(v.data(), {kNumClasses, size, size}, torch::kUInt8);
    x[i].copy_(t.to(torch::kFloat));
  }
  return x;
}

PriorTrainOptions tiny_options(const fs::path& data, const fs::path& out, const fs::path& cfg) {
  PriorTrainOptions o;
  o.data = data;
  o.out = out;
  o.config = cfg;
  o.batch_size = 4;
  o.val_batch = 4;
  o.eval_every = 3;
  o.log_every = 1;
  o.lr = 1e-3;
  return o;
}

fs::path write_tiny_config(const fs::path& dir, int disc_start = -1) {
  PriorConfig c = PriorConfig::tiny();
  c.disc_start = disc_start;
  fs::path p = dir / "tiny.json";
  std::ofstream(p) << c.to_json().dump();
  return p;
}

void expect_same_tensors(const SafeTensors& a, const SafeTensors& b) {
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (const auto& [name, t] : a.tensors) {
    ASSERT_TRUE(b.tensors.count(name)) << name;
    EXPECT_TRUE(torch::equal(t, b.tensors.at(name))) << name;
  }
}

template <typename F>
std::string model_error(F f) {
  try {
    f();
  } catch (const ModelError& e) {
    return e.what();
  }
  return "(no ModelError)";
}

}  // namespace

TEST(PriorConfig, JsonRoundTripAndChecks) {
  PriorConfig c = PriorConfig::tiny();
  EXPECT_EQ(PriorConfig::from_json(c.to_json()).to_json(), c.to_json());
  EXPECT_EQ(PriorConfig{}.latent_size(), 12);  // 192 / 2^4
  EXPECT_EQ(c.latent_size(), 8);               // 32 / 2^2
  auto j = c.to_json();
  j["chanels"] = {8};
  EXPECT_NE(model_error([&] { PriorConfig::from_json(j); }).find("unknown field 'chanels'"),
            std::string::npos);
  PriorConfig bad = c;
  bad.channels = {8, 10};  // 10 is not a multiple of groups (4)
  EXPECT_NE(model_error([&] { bad.check(); }).find("groups"), std::string::npos);
  bad = c;
  bad.image_size = 30;
  EXPECT_NE(model_error([&] { bad.check(); }).find("image_size 30"), std::string::npos);
}

// Found by fuzz/prior_config_fuzz.cpp: 1e10 for an int field was undefined behaviour (a cast in
// the JSON library), 2^32 + 192 wrapped to 192, 40 stages shifted 1 << 40, and an infinite beta
// passed check() but was saved as null, so the model could not be loaded again.
TEST(PriorConfig, NumbersOutsideTheirTypeAreModelErrors) {
  const auto base = PriorConfig::tiny().to_json();
  auto rejects = [&](const char* key, const nlohmann::json& v, const std::string& words) {
    auto j = base;
    j[key] = v;
    std::string e = model_error([&] { PriorConfig::from_json(j).check(); });
    EXPECT_NE(e.find(words), std::string::npos) << key << " = " << v.dump() << ": " << e;
  };
  rejects("image_size", 1e10, "'image_size' (10000000000.0) is not a whole number");
  rejects("image_size", 4294967488ull, "not a whole number in the range of int");
  rejects("codebook_size", 5.8, "'codebook_size' (5.8) is not a whole number");
  rejects("channels", {8, 1e12}, "'channels'");
  rejects("disc_layers", 40, "disc_layers 40 is too many");
  auto deep = base;
  deep["res_blocks"] = std::vector<int>(40, 1);
  deep["channels"] = std::vector<int>(40, 8);
  EXPECT_NE(model_error([&] { PriorConfig::from_json(deep).check(); }).find("at most 16"),
            std::string::npos);
  rejects("beta", 1e39, "must be finite");  // a float: inf
  rejects("class_weight", {1, 1, 1, 1, 1, 1e39}, "must be finite");
  auto j = base;
  j["image_size"] = 32.0;  // a whole number written as a float still reads
  EXPECT_EQ(PriorConfig::from_json(j).image_size, 32);
}

TEST(Prior, OutputShapes) {
  torch::manual_seed(0);
  PriorConfig cfg = PriorConfig::tiny();
  VQAutoencoder prior(cfg);
  auto x = synthetic_batch(2, 32, 1);
  auto out = prior->forward(x);
  EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{2, 6, 32, 32}));
  EXPECT_EQ(out.z_e.sizes(), (std::vector<int64_t>{2, 8, 8, 8}));
  EXPECT_EQ(out.indices.sizes(), (std::vector<int64_t>{2, 8, 8}));
  EXPECT_EQ(out.vq_loss.dim(), 0);
  auto idx = prior->encode(x);
  EXPECT_TRUE(torch::equal(idx, out.indices));
  EXPECT_GE(idx.min().item<long>(), 0);
  EXPECT_LT(idx.max().item<long>(), cfg.codebook_size);
  EXPECT_EQ(prior->decode_indices(idx).sizes(), out.logits.sizes());
  PatchDiscriminator disc(cfg);
  EXPECT_EQ(disc->forward(x).sizes(), (std::vector<int64_t>{2, 1, 8, 8}));  // 32 / 2^2
}

TEST(Prior, QuantizerPicksNearestCodeAndRestartsDeadOnes) {
  VectorQuantizer q(3, 2, 0.25f);
  {
    torch::NoGradGuard ng;
    q->codebook.copy_(torch::tensor({{0.f, 0.f}, {1.f, 0.f}, {0.f, 5.f}}));
  }
  // Four vectors as a [1, 2, 2, 2] map: (0.1,0), (0.9,0.2), (0,4), (0.6,0).
  auto z = torch::tensor({0.1f, 0.9f, 0.f, 0.6f, 0.f, 0.2f, 4.f, 0.f}).view({1, 2, 2, 2});
  auto idx = q->nearest(z);
  EXPECT_TRUE(torch::equal(idx, torch::tensor({0L, 1L, 2L, 1L}).view({1, 2, 2})));
  q->train();
  q->usage.zero_();
  q->forward(z.slice(3, 0, 1));  // uses codes 0 and 2 only: (0.1,0) and (0,4)
  EXPECT_EQ(q->usage[1].item<float>(), 0.f);
  at::Generator gen = at::detail::createCPUGenerator(3);
  EXPECT_EQ(q->restart_dead_codes(z, gen), 1);
  // Code 1 now sits (up to the small noise) on one of the encoder outputs.
  auto c1 = q->codebook[1];
  auto zf = z.permute({0, 2, 3, 1}).reshape({-1, 2});
  EXPECT_LT((zf - c1).norm(2, 1).min().item<float>(), 0.2f);
  EXPECT_EQ(q->usage.sum().item<float>(), 0.f);
}

TEST(Prior, IouCountsByHand) {
  // One class plane of 4 pixels: prediction {1,1,0,0}, truth {1,0,1,0}: I = 1, U = 3.
  auto logits = torch::full({1, kNumClasses, 2, 2}, -5.0f);
  auto target = torch::zeros({1, kNumClasses, 2, 2});
  logits[0][0][0][0] = 5;
  logits[0][0][0][1] = 5;
  target[0][0][0][0] = 1;
  target[0][0][1][0] = 1;
  logits[0][3][1][1] = 5;  // stop_line predicted but absent from the truth: n/a, not 0
  IouCounts c;
  c.add(logits, target);
  EXPECT_DOUBLE_EQ(c.iou(0), 1.0 / 3.0);
  EXPECT_EQ(c.iou(3), -1.0);
  EXPECT_DOUBLE_EQ(c.miou(), 1.0 / 3.0);
}

TEST(Prior, FewStepsLowerTheLoss) {
  torch::manual_seed(0);
  PriorConfig cfg = PriorConfig::tiny();
  VQAutoencoder prior(cfg);
  torch::optim::Adam opt(prior->parameters(), torch::optim::AdamOptions(3e-3));
  auto x = synthetic_batch(8, 32, 2);
  auto loss_of = [&] {
    auto out = prior->forward(x);
    return reconstruction_loss(out.logits, x, cfg) + out.vq_loss;
  };
  const double first = loss_of().item<double>();
  for (int i = 0; i < 40; ++i) {
    auto l = loss_of();
    opt.zero_grad();
    l.backward();
    opt.step();
  }
  const double last = loss_of().item<double>();
  EXPECT_LT(last, 0.8 * first) << "first " << first << " last " << last;
}

TEST(Prior, AdaptiveGanWeightIsGradientRatio) {
  // rec = sum(w) has gradient 1 per element, gan = 3 sum(w) has 3: lambda = 1/3 (up to 1e-4).
  auto w = torch::ones({4}, torch::requires_grad());
  auto rec = w.sum();
  auto gan = 3 * w.sum();
  EXPECT_NEAR(adaptive_gan_weight(rec, gan, w).item<double>(), 2.0 / (6.0 + 1e-4), 1e-6);
  // Hinge: real scores 2 (no loss), fake scores 0 (loss 1) -> 0.5 * (0 + 1).
  EXPECT_DOUBLE_EQ(hinge_d_loss(torch::full({3}, 2.0), torch::zeros({3})).item<double>(), 0.5);
}

TEST(SafeTensors, HeaderLayoutByHand) {
  TempDir dir;
  SafeTensors st;
  st.tensors["a"] = torch::tensor({1.0f, 2.0f});
  st.metadata["k"] = "v";
  write_safetensors(st, dir / "a.safetensors");
  std::string bytes = read_file(dir / "a.safetensors");
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[i]);
  EXPECT_EQ(n % 8, 0u);
  ASSERT_EQ(bytes.size(), 8 + n + 8);
  auto h = nlohmann::json::parse(bytes.substr(8, n));
  EXPECT_EQ(h["a"]["dtype"], "F32");
  EXPECT_EQ(h["a"]["shape"], nlohmann::json({2}));
  EXPECT_EQ(h["a"]["data_offsets"], nlohmann::json({0, 8}));
  EXPECT_EQ(h["__metadata__"]["k"], "v");
  float v[2];
  std::memcpy(v, bytes.data() + 8 + n, 8);
  EXPECT_EQ(v[0], 1.0f);
  EXPECT_EQ(v[1], 2.0f);
  // F16: 1.0 is 0x3c00.
  write_safetensors(st, dir / "h.safetensors", StorageDtype::kF16);
  bytes = read_file(dir / "h.safetensors");
  n = static_cast<unsigned char>(bytes[0]) | (static_cast<unsigned char>(bytes[1]) << 8);
  EXPECT_EQ(nlohmann::json::parse(bytes.substr(8, n))["a"]["dtype"], "F16");
  EXPECT_EQ(static_cast<unsigned char>(bytes[8 + n + 1]), 0x3c);
  EXPECT_TRUE(torch::equal(read_safetensors(dir / "h.safetensors").tensors.at("a"), st.tensors["a"]));
}

TEST(SafeTensors, PriorRoundTripIsBitExact) {
  TempDir dir;
  torch::manual_seed(5);
  VQAutoencoder prior(PriorConfig::tiny());
  save_prior(prior, dir / "p.safetensors", {{"note", "test"}}, StorageDtype::kF32);
  VQAutoencoder back = load_prior(dir / "p.safetensors");
  auto a = module_tensors(*prior), b = module_tensors(*back);
  for (const auto& [name, t] : a)
    if (name != "quantizer.usage") EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
  prior->eval();
  auto x = synthetic_batch(2, 32, 3);
  torch::NoGradGuard ng;
  EXPECT_TRUE(torch::equal(prior->forward(x).logits, back->forward(x).logits));
  auto card = read_model_card(dir / "p.safetensors");
  EXPECT_EQ(card["kind"], "prior");
  EXPECT_EQ(card["card"]["note"], "test");
  EXPECT_EQ(card["config"], PriorConfig::tiny().to_json());
  // fp16 storage: every value is the nearest half.
  save_prior(prior, dir / "h.safetensors", {}, StorageDtype::kF16);
  auto h = module_tensors(*load_prior(dir / "h.safetensors"));
  for (const auto& [name, t] : a)
    if (name != "quantizer.usage")
      EXPECT_TRUE(torch::equal(t.to(torch::kHalf).to(torch::kFloat), h.at(name))) << name;
}

TEST(SafeTensors, BadFilesGiveModelErrors) {
  TempDir dir;
  torch::manual_seed(5);
  VQAutoencoder prior(PriorConfig::tiny());
  const fs::path good = dir / "p.safetensors";
  save_prior(prior, good, {}, StorageDtype::kF32);
  const std::string bytes = read_file(good);
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[i]);
  auto write = [&](const std::string& name, const std::string& b) {
    std::ofstream(dir / name, std::ios::binary) << b;
    return dir / name;
  };

  std::string e = model_error([&] { load_prior(dir / "missing.safetensors"); });
  EXPECT_NE(e.find("missing.safetensors: weights file not found"), std::string::npos) << e;

  e = model_error([&] { load_prior(write("short.safetensors", bytes.substr(0, 5))); });
  EXPECT_NE(e.find("short.safetensors"), std::string::npos) << e;

  e = model_error([&] { load_prior(write("trunc.safetensors", bytes.substr(0, bytes.size() - 10))); });
  EXPECT_NE(e.find("trunc.safetensors"), std::string::npos) << e;
  EXPECT_NE(e.find("outside"), std::string::npos) << e;

  e = model_error([&] { load_prior(write("hdr.safetensors", bytes.substr(0, 8 + n / 2))); });
  EXPECT_NE(e.find("hdr.safetensors"), std::string::npos) << e;

  std::string garbled = bytes;
  garbled[8] = '[';  // header no longer a JSON object
  garbled[9] = 'x';
  e = model_error([&] { load_prior(write("json.safetensors", garbled)); });
  EXPECT_NE(e.find("not valid JSON"), std::string::npos) << e;

  // A config whose shapes do not match the tensors (channels 8,16 stored, 8,8 claimed).
  SafeTensors st = read_safetensors(good);
  auto cfg = PriorConfig::tiny().to_json();
  cfg["channels"] = {8, 8};
  st.metadata[kConfigKey] = cfg.dump();
  write_safetensors(st, dir / "mismatch.safetensors");
  e = model_error([&] { load_prior(dir / "mismatch.safetensors"); });
  EXPECT_NE(e.find("mismatch.safetensors"), std::string::npos) << e;
  EXPECT_NE(e.find("has shape"), std::string::npos) << e;

  // No config at all.
  st.metadata.erase(kConfigKey);
  write_safetensors(st, dir / "nocfg.safetensors");
  e = model_error([&] { load_prior(dir / "nocfg.safetensors"); });
  EXPECT_NE(e.find("not a mapprior prior"), std::string::npos) << e;

  // A different expected config.
  PriorConfig other = PriorConfig::tiny();
  other.codebook_size = 32;
  e = model_error([&] { load_prior(good, &other); });
  EXPECT_NE(e.find("does not match"), std::string::npos) << e;
  EXPECT_EQ(read_file(good), bytes);  // the input is untouched
}

// Found by fuzz/safetensors_header_fuzz.cpp: a size past int64 (next to a 0) or sizes whose
// product wraps around 2^64 passed the size check, and torch::empty threw c10::Error, which no
// caller catches.
TEST(SafeTensors, HugeShapesAreModelErrorsNotTorchErrors) {
  TempDir dir;
  auto write = [&](const std::string& name, const std::string& shape) {
    const std::string h =
        "{\"t\":{\"dtype\":\"U8\",\"shape\":" + shape + ",\"data_offsets\":[0,0]}}";
    std::string b(8, '\0');
    for (int i = 0; i < 8; ++i) b[i] = static_cast<char>(h.size() >> (8 * i));
    std::ofstream(dir / name, std::ios::binary) << b << h;
    return dir / name;
  };
  for (const char* shape : {"[0,9223372036854775808]", "[4294967296,4294967296,1]",
                            "[0,18446744073709551615]", "[1099511627777]"}) {
    std::string e = model_error([&] { read_safetensors(write("big.safetensors", shape)); });
    EXPECT_NE(e.find("big.safetensors: tensor 't': shape is implausibly large"), std::string::npos)
        << shape << ": " << e;
  }
  EXPECT_EQ(read_safetensors(write("empty.safetensors", "[0,4]")).tensors.at("t").numel(), 0);
}

TEST(Trainer, SameSeedSameResultAndResumeContinues) {
  TempDir dir;
  write_dataset(dir / "ds", 32, 24, 6);
  const fs::path cfg = write_tiny_config(dir.path, /*disc_start=*/3);

  auto a = tiny_options(dir / "ds", dir / "a", cfg);
  a.steps = 6;
  PriorTrainResult ra = train_prior(a);
  EXPECT_EQ(ra.step, 6);
  EXPECT_TRUE(fs::exists(dir / "a" / "checkpoint.pt"));
  EXPECT_GE(ra.val_iou[0], 0.0);

  auto b = tiny_options(dir / "ds", dir / "b", cfg);
  b.steps = 6;
  train_prior(b);
  expect_same_tensors(read_safetensors(dir / "a" / "prior.safetensors"),
                      read_safetensors(dir / "b" / "prior.safetensors"));

  // Stop at 3, resume to 6: the same weights as the straight run.
  auto c = tiny_options(dir / "ds", dir / "c", cfg);
  c.steps = 3;
  EXPECT_EQ(train_prior(c).step, 3);
  c.steps = 6;
  c.resume = true;
  PriorTrainResult rc = train_prior(c);
  EXPECT_EQ(rc.step, 6);
  EXPECT_EQ(rc.samples, 3 * 4);  // only the remaining steps ran
  expect_same_tensors(read_safetensors(dir / "a" / "prior.safetensors"),
                      read_safetensors(dir / "c" / "prior.safetensors"));
  auto card = read_model_card(dir / "c" / "prior.safetensors");
  EXPECT_EQ(card["card"]["step"], 6);

  // Starting again over an existing run is refused; so is resuming nothing.
  auto again = tiny_options(dir / "ds", dir / "a", cfg);
  again.steps = 2;
  EXPECT_THROW(train_prior(again), InputError);
  auto none = tiny_options(dir / "ds", dir / "none", cfg);
  none.steps = 2;
  none.resume = true;
  EXPECT_THROW(train_prior(none), InputError);
}

TEST(Trainer, InterruptSavesAndResumes) {
  TempDir dir;
  write_dataset(dir / "ds", 32, 12, 4);
  const fs::path cfg = write_tiny_config(dir.path);
  auto o = tiny_options(dir / "ds", dir / "run", cfg);
  o.steps = 4;
  request_interrupt();
  PriorTrainResult r = train_prior(o);
  clear_interrupt();
  EXPECT_TRUE(r.interrupted);
  EXPECT_EQ(r.step, 0);
  EXPECT_TRUE(fs::exists(dir / "run" / "checkpoint.pt"));
  o.resume = true;
  r = train_prior(o);
  EXPECT_FALSE(r.interrupted);
  EXPECT_EQ(r.step, 4);
}

TEST(Trainer, WrongWindowSizeIsAnInputError) {
  TempDir dir;
  write_dataset(dir / "ds", 24, 4, 2);  // 24 x 24 windows, tiny config wants 32
  auto o = tiny_options(dir / "ds", dir / "run", write_tiny_config(dir.path));
  o.steps = 1;
  try {
    train_prior(o);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("24 x 24"), std::string::npos) << e.what();
  }
}

TEST(Trainer, DecoderOnlyFineTuneKeepsTheCodes) {
  TempDir dir;
  write_dataset(dir / "ds", 32, 24, 6);
  const fs::path cfg = write_tiny_config(dir.path);
  auto base = tiny_options(dir / "ds", dir / "base", cfg);
  base.steps = 4;
  train_prior(base);
  const fs::path init = dir / "base" / "prior.safetensors";

  auto ft = tiny_options(dir / "ds", dir / "ft", "");
  ft.init = init;
  ft.decoder_only = true;
  ft.steps = 6;
  ft.lr_schedule = "cosine";
  ft.check();
  train_prior(ft);
  // The encoder and codebook are bit-identical, the decoder has moved.
  const SafeTensors a = read_safetensors(init), b = read_safetensors(dir / "ft" / "prior.safetensors");
  int decoder_changed = 0;
  for (const auto& [name, t] : a.tensors) {
    ASSERT_TRUE(b.tensors.count(name)) << name;
    if (name.rfind("decoder.", 0) == 0)
      decoder_changed += !torch::equal(t, b.tensors.at(name));
    else
      EXPECT_TRUE(torch::equal(t, b.tensors.at(name))) << name;
  }
  EXPECT_GT(decoder_changed, 0);
  // The card names the prior whose codes it keeps; prior_code_ids follows it.
  const auto ids = prior_code_ids(dir / "ft" / "prior.safetensors");
  ASSERT_EQ(ids.size(), 2u);
  EXPECT_EQ(ids[0], weights_id(dir / "ft" / "prior.safetensors"));
  EXPECT_EQ(ids[1], weights_id(init));
  EXPECT_EQ(prior_code_ids(init).size(), 1u);

  // Interrupted at once and resumed (without --init or --decoder-only: the checkpoint has
  // them), it ends where the straight run ended.
  auto part = ft;
  part.out = dir / "part";
  request_interrupt();
  EXPECT_TRUE(train_prior(part).interrupted);
  clear_interrupt();
  part.resume = true;
  part.init.clear();
  part.decoder_only = false;
  EXPECT_EQ(train_prior(part).step, 6);
  expect_same_tensors(b, read_safetensors(dir / "part" / "prior.safetensors"));
  EXPECT_EQ(prior_code_ids(dir / "part" / "prior.safetensors").at(1), weights_id(init));

  // Bad combinations are input errors.
  auto no_init = tiny_options(dir / "ds", dir / "x", cfg);
  no_init.steps = 2;
  no_init.decoder_only = true;
  EXPECT_THROW(no_init.check(), InputError);
  auto cosine_no_steps = tiny_options(dir / "ds", dir / "x", cfg);
  cosine_no_steps.minutes = 1;
  cosine_no_steps.lr_schedule = "cosine";
  EXPECT_THROW(cosine_no_steps.check(), InputError);
}

TEST(Prior, HeadBlocksStartAsTheIdentity) {
  torch::manual_seed(3);
  PriorConfig c = PriorConfig::tiny();
  VQAutoencoder plain(c);
  c.decoder_head_blocks = 2;
  VQAutoencoder grown(c);
  plain->eval();
  grown->eval();
  // Copy every shared tensor; the head is what is left.
  auto src = module_tensors(*plain);
  int head = 0;
  {
    torch::NoGradGuard ng;
    for (auto& [name, dst] : module_tensors(*grown)) {
      if (src.count(name)) dst.copy_(src.at(name));
      else head += name.rfind("decoder.head.", 0) == 0;
    }
  }
  EXPECT_GT(head, 0);
  auto idx = torch::randint(c.codebook_size, {2, c.latent_size(), c.latent_size()}, torch::kLong);
  torch::NoGradGuard ng;
  EXPECT_TRUE(torch::equal(plain->decode_indices(idx), grown->decode_indices(idx)));
  c.decoder_head_blocks = -1;
  EXPECT_THROW(c.check(), ModelError);
  EXPECT_EQ(PriorConfig::from_json(PriorConfig::tiny().to_json()).decoder_head_blocks, 0);
}

TEST(Trainer, DecoderOnlyCanGrowTheHead) {
  TempDir dir;
  write_dataset(dir / "ds", 32, 24, 6);
  const fs::path cfg = write_tiny_config(dir.path);
  auto base = tiny_options(dir / "ds", dir / "base", cfg);
  base.steps = 3;
  train_prior(base);
  const fs::path init = dir / "base" / "prior.safetensors";
  PriorConfig grown = PriorConfig::tiny();
  grown.disc_start = -1;
  grown.decoder_head_blocks = 1;
  const fs::path gcfg = dir / "grown.json";
  {
    std::ofstream f(gcfg);
    f << grown.to_json().dump();
  }
  auto ft = tiny_options(dir / "ds", dir / "ft", gcfg);
  ft.init = init;
  ft.decoder_only = true;
  ft.steps = 5;
  train_prior(ft);
  const SafeTensors a = read_safetensors(init), b = read_safetensors(dir / "ft" / "prior.safetensors");
  for (const auto& [name, t] : a.tensors)
    if (name.rfind("decoder.", 0) != 0) EXPECT_TRUE(torch::equal(t, b.tensors.at(name))) << name;
  EXPECT_GT(b.tensors.size(), a.tensors.size());  // the head's tensors
  EXPECT_EQ(prior_code_ids(dir / "ft" / "prior.safetensors").at(1), weights_id(init));
  EXPECT_EQ(load_prior(dir / "ft" / "prior.safetensors")->config().decoder_head_blocks, 1);
  // Any other change to the config is still refused.
  grown.codebook_size *= 2;
  {
    std::ofstream f(gcfg);
    f << grown.to_json().dump();
  }
  auto bad = tiny_options(dir / "ds", dir / "bad", gcfg);
  bad.init = init;
  bad.decoder_only = true;
  bad.steps = 2;
  EXPECT_THROW(train_prior(bad), InputError);
}
