#include "mapprior/model/sampler_trainer.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/log.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/version.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/frontier_sampler.h"
#include "mapprior/core/sketch.h"
#include "mapprior/model/lr_schedule.h"
#include "mapprior/model/transformer.h"
#include "mapprior/model/vq_autoencoder.h"
#include "token_run.h"

namespace mapprior {

void SamplerTrainOptions::check() const {
  auto fail = [](const std::string& m) { throw InputError(m); };
  if (mode != "uncond" && mode != "refine")
    fail("--mode " + mode + ": use uncond or refine (refine --preset sketch trains the sketch model)");
  if (mode == "refine") {
    if (preset != "camera" && preset != "lidar" && preset != "fused" && !is_sketch_preset(preset))
      fail("--preset " + preset + ": use camera, lidar, fused, sketch or sketch-widths");
    if (!(output_loss >= 0)) fail("--output-loss must be >= 0 (0 turns it off)");
    if (output_loss_windows < 1)
      fail("--output-loss-windows must be >= 1 (at most --batch-size are used)");
    if (max_windows < 0) fail("--max-windows must be >= 0");
  }
  if (prior.empty()) fail("--prior: give the frozen prior's .safetensors (mapprior train prior)");
  if (data.empty()) fail("--data: give the dataset directory (with train.mpw and val.mpw)");
  if (out.empty()) fail("--out: give a run directory for checkpoints and weights");
  if (!(minutes >= 0)) fail("--minutes must be >= 0");
  if (steps < 0) fail("--steps must be >= 0");
  if (minutes == 0 && steps == 0)
    fail("give --minutes or --steps (or both), otherwise training never stops");
  if (device != "cpu" && device != "cuda") fail("--device must be cpu or cuda, not '" + device + "'");
  if (batch_size < 1) fail("--batch-size must be >= 1");
  if (!(lr > 0)) fail("--lr must be > 0");
  LrSchedule{lr_schedule, lr, lr_min_ratio, steps}.check();
  if (!(grad_clip >= 0)) fail("--grad-clip must be >= 0");
  if (!(checkpoint_minutes > 0)) fail("--checkpoint-minutes must be > 0");
  if (eval_every < 1 || val_batch < 1 || log_every < 1)
    fail("eval_every, val_batch and log_every must be >= 1");
}

namespace {

using Clock = std::chrono::steady_clock;

// Code sequences of (window, pixel transform) pairs, encoded by the frozen prior on first use:
// the prior is frozen, so a sequence never changes and each is encoded once (and saved with the
// checkpoint, so a resumed run does not encode it again).
class TokenCache {
 public:
  TokenCache(const WindowDataset& ds, VQAutoencoder& prior, torch::Device dev, int slots)
      : ds_(ds), prior_(prior), dev_(dev), n_(prior->config().latent_size()), slots_(slots) {
    const int s = prior->config().image_size;
    for (int g = 0; g < slots; ++g) pixel_perm_[g] = torch::tensor(dihedral_permutation(g, s));
    codes_.resize(ds.size() * slots_ * n_ * n_);
    have_.assign(ds.size() * slots_, 0);
  }

  // [B, n * n] int64 codes, row-major in the transformed window's own orientation.
  torch::Tensor get(const std::vector<std::int64_t>& window, const std::vector<int>& g) {
    std::vector<std::size_t> missing;
    for (std::size_t b = 0; b < window.size(); ++b)
      if (!have_[slot(window[b], g[b])]) missing.push_back(b);
    const auto t0 = Clock::now();
    for (std::size_t i = 0; i < missing.size(); i += 16)
      encode(window, g, missing, i, std::min(missing.size(), i + 16));
    encode_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
    auto out = torch::empty({static_cast<long>(window.size()), n_ * n_}, torch::kLong);
    auto a = out.accessor<long, 2>();
    for (std::size_t b = 0; b < window.size(); ++b) {
      const std::int16_t* c = codes_.data() + slot(window[b], g[b]) * n_ * n_;
      for (int i = 0; i < n_ * n_; ++i) a[b][i] = c[i];
    }
    return out;
  }

  double encode_seconds() const { return encode_seconds_; }
  std::size_t cached() const { return static_cast<std::size_t>(std::count(have_.begin(), have_.end(), 1)); }

  // File: "MPCODES1", u32 slots, u32 tokens per window, u64 windows, 16 bytes prior id, the
  // have-flags, then the int16 codes.
  void save(const fs::path& path, const std::string& prior_id) const {
    AtomicFile f(path);
    {
      std::ofstream o(f.temp_path(), std::ios::binary);
      const std::uint32_t slots = slots_, tokens = n_ * n_;
      const std::uint64_t windows = ds_.size();
      o.write("MPCODES1", 8);
      o.write(reinterpret_cast<const char*>(&slots), 4);
      o.write(reinterpret_cast<const char*>(&tokens), 4);
      o.write(reinterpret_cast<const char*>(&windows), 8);
      o.write(prior_id.data(), 16);
      o.write(reinterpret_cast<const char*>(have_.data()), static_cast<std::streamsize>(have_.size()));
      o.write(reinterpret_cast<const char*>(codes_.data()),
              static_cast<std::streamsize>(codes_.size() * sizeof(std::int16_t)));
      o.flush();  // before the check: buffered bytes that do not fit fail only here
      if (o) o.close();
      if (!o)
        throw OutputError(path.string() + ": cannot write the code cache (" + std::strerror(errno) +
                          ")" + disk_full_hint(path.parent_path()));
    }
    f.commit();
  }
  // Loads a cache written for the same windows and prior; anything else is ignored (re-encoded).
  void load(const fs::path& path, const std::string& prior_id) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return;
    char magic[8], id[16];
    std::uint32_t slots = 0, tokens = 0;
    std::uint64_t windows = 0;
    in.read(magic, 8);
    in.read(reinterpret_cast<char*>(&slots), 4);
    in.read(reinterpret_cast<char*>(&tokens), 4);
    in.read(reinterpret_cast<char*>(&windows), 8);
    in.read(id, 16);
    if (!in || std::string(magic, 8) != "MPCODES1" || slots != static_cast<std::uint32_t>(slots_) ||
        tokens != static_cast<std::uint32_t>(n_ * n_) || windows != ds_.size() ||
        std::string(id, 16) != prior_id) {
      log::info() << path.string() << ": written for other windows or another prior; re-encoding";
      return;
    }
    std::vector<std::uint8_t> have(have_.size());
    std::vector<std::int16_t> codes(codes_.size());
    in.read(reinterpret_cast<char*>(have.data()), static_cast<std::streamsize>(have.size()));
    in.read(reinterpret_cast<char*>(codes.data()), static_cast<std::streamsize>(codes.size() * 2));
    if (!in) {
      log::warn() << path.string() << ": truncated; re-encoding";
      return;
    }
    have_.swap(have);
    codes_.swap(codes);
    log::info() << path.string() << ": " << cached() << " encoded windows reloaded";
  }

 private:
  std::size_t slot(std::int64_t window, int g) const {
    return static_cast<std::size_t>(window) * slots_ + static_cast<std::size_t>(g);
  }
  void encode(const std::vector<std::int64_t>& window, const std::vector<int>& g,
              const std::vector<std::size_t>& missing, std::size_t from, std::size_t to) {
    torch::NoGradGuard ng;
    const auto& pc = prior_->config();
    const long S = pc.image_size;
    auto x = torch::empty({static_cast<long>(to - from), pc.in_channels, S, S});
    for (std::size_t i = from; i < to; ++i) {
      const std::size_t b = missing[i];
      auto w = torch::empty({pc.in_channels, S * S});
      ds_.unpack(static_cast<std::uint64_t>(window[b]), w.data_ptr<float>());
      if (g[b] != 0) w = w.index_select(1, pixel_perm_[g[b]]);
      x[static_cast<long>(i - from)].copy_(w.view({pc.in_channels, S, S}));
    }
    auto idx = prior_->encode(x.to(dev_)).cpu().flatten(1);
    auto a = idx.accessor<long, 2>();
    for (std::size_t i = from; i < to; ++i) {
      const std::size_t b = missing[i];
      std::int16_t* c = codes_.data() + slot(window[b], g[b]) * n_ * n_;
      for (int j = 0; j < n_ * n_; ++j) c[j] = static_cast<std::int16_t>(a[static_cast<long>(i - from)][j]);
      have_[slot(window[b], g[b])] = 1;
    }
  }

  const WindowDataset& ds_;
  VQAutoencoder& prior_;
  torch::Device dev_;
  int n_, slots_;
  torch::Tensor pixel_perm_[8];
  std::vector<std::int16_t> codes_;
  std::vector<std::uint8_t> have_;
  double encode_seconds_ = 0;
};

// Reads each sequence in scan order d: seq[b, i] = codes[b, perm_d[i]].
torch::Tensor to_scan_order(const torch::Tensor& codes, const torch::Tensor& order,
                            const std::vector<torch::Tensor>& perms) {
  auto out = torch::empty_like(codes);
  auto o = order.accessor<long, 1>();
  for (long b = 0; b < codes.size(0); ++b) out[b].copy_(codes[b].index_select(0, perms[o[b]]));
  return out;
}

}  // namespace

std::string weights_id(const fs::path& p) {
  // FNV-1a 64 of the bytes: an id that changes when the weights change.
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InputError(p.string() + ": cannot read the file");
  std::uint64_t h = 1469598103934665603ULL;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ULL;
    }
  }
  std::ostringstream s;
  s << std::hex << std::setw(16) << std::setfill('0') << h;
  return s.str();
}

std::vector<std::string> prior_code_ids(const fs::path& prior) {
  std::vector<std::string> ids = {weights_id(prior)};
  const nlohmann::json card = read_model_card(prior)["card"];
  if (card.is_object() && card.contains("code_ids") && card["code_ids"].is_array())
    for (const auto& id : card["code_ids"])
      if (id.is_string() && std::find(ids.begin(), ids.end(), id.get<std::string>()) == ids.end())
        ids.push_back(id.get<std::string>());
  return ids;
}

SamplerTrainResult train_sampler(const SamplerTrainOptions& opt) {
  opt.check();
  if (opt.mode == "refine") return train_refine(opt);
  torch::set_num_threads(thread_count());
  const torch::Device dev = token_run::device_of(opt.device);
  const fs::path ckpt_path = opt.out / "checkpoint.pt";
  const fs::path weights_path = opt.out / "sampler.safetensors";
  token_run::check_run(ckpt_path, opt.resume);
  VQAutoencoder prior = token_run::load_frozen_prior(opt.prior, dev);
  const PriorConfig& pc = prior->config();

  WindowDataset train(opt.data / "train.mpw");
  WindowDataset val(opt.data / "val.mpw");
  token_run::require_windows(train, val, pc, opt.prior);

  // Config: the checkpoint's when resuming, else --config or the defaults, sized to the prior.
  TransformerConfig cfg;
  cfg.vocab_size = pc.codebook_size;
  cfg.window = pc.latent_size();
  std::optional<TransformerConfig> given;
  if (!opt.config.empty()) {
    try {
      auto j = nlohmann::json::parse(read_file(opt.config));
      if (j.is_object() && !j.contains("vocab_size")) j["vocab_size"] = pc.codebook_size;
      if (j.is_object() && !j.contains("window")) j["window"] = pc.latent_size();
      given = TransformerConfig::from_json(j);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(opt.config.string() + ": not valid JSON (" + e.what() + ")");
    } catch (const ModelError& e) {
      throw InputError(opt.config.string() + ": " + e.what());
    }
  }
  torch::serialize::InputArchive ckpt;
  if (opt.resume) {
    cfg = TransformerConfig::from_json(open_training_checkpoint(ckpt, ckpt_path));
    if (given && given->to_json() != cfg.to_json())
      throw InputError(opt.config.string() + ": differs from the config of the run being resumed (" +
                       ckpt_path.string() + "); drop --config when resuming");
  } else if (given) {
    cfg = *given;
  }
  cfg.check();
  if (cfg.vocab_size != pc.codebook_size || cfg.window != pc.latent_size())
    throw InputError("the sampler config has vocab_size " + std::to_string(cfg.vocab_size) +
                     " and window " + std::to_string(cfg.window) + " but the prior " +
                     opt.prior.string() + " has " + std::to_string(pc.codebook_size) + " codes on a " +
                     std::to_string(pc.latent_size()) + " grid; drop them from --config");
  if (cfg.cond_length > 0 || cfg.feature_channels > 0)
    throw InputError("--mode uncond trains a model without condition tokens or features; set "
                     "cond_length and feature_channels to 0");
  if (cfg.orders != 8) throw InputError("the sampler config needs orders = 8 (the dihedral scan orders)");
  ensure_writable_dir(opt.out);  // after every input check: a bad input leaves no run directory
  if (const int n = remove_stale_temporaries(opt.out))
    log::info() << opt.out.string() << ": removed " << n << " temporaries of an earlier killed run";

  torch::manual_seed(opt.seed);
  TokenTransformer model(cfg);
  model->to(dev);
  torch::optim::Adam adam(model->parameters(),
                          torch::optim::AdamOptions(opt.lr).betas({0.9, 0.95}));
  at::Generator gen = at::detail::createCPUGenerator(opt.seed);
  token_run::State st;
  if (opt.resume) {
    token_run::read_state(ckpt, *model, adam, st, gen);
    model->to(dev);
    log::info() << "resuming " << ckpt_path.string() << " at step " << st.step;
  }

  const int N = cfg.z_length();
  std::vector<torch::Tensor> perms;
  for (int d = 0; d < 8; ++d) perms.push_back(torch::tensor(dihedral_permutation(d, cfg.window)));
  const std::string prior_id = weights_id(opt.prior);
  const fs::path codes_path = opt.out / "codes.bin";
  TokenCache train_codes(train, prior, dev, opt.pixel_augment ? 8 : 1), val_codes(val, prior, dev, 1);
  if (opt.resume) train_codes.load(codes_path, prior_id);

  // The fixed validation batch: evenly spaced windows, untransformed, all 8 orders in turn.
  std::vector<std::int64_t> val_idx;
  std::vector<int> val_g;
  const long nval = std::min<long>(opt.val_batch, static_cast<long>(val.size()) * 8);
  for (long i = 0; i < nval; ++i) {
    val_idx.push_back(static_cast<std::int64_t>(i * static_cast<long>(val.size()) / nval));
    val_g.push_back(0);
  }
  auto val_order = torch::arange(nval, torch::kLong).remainder(8);
  auto val_z = to_scan_order(val_codes.get(val_idx, val_g), val_order, perms);
  auto validate = [&]() {
    torch::NoGradGuard ng;
    model->eval();
    double sum = 0;
    for (long b = 0; b < nval; b += 32) {
      long e = std::min(nval, b + 32);
      auto z = val_z.slice(0, b, e).to(dev);
      auto logits = model->forward(z, val_order.slice(0, b, e).to(dev));
      sum += torch::nn::functional::cross_entropy(logits.reshape({-1, cfg.vocab_size}), z.reshape({-1}),
                                                  torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kSum))
                 .item<double>();
    }
    model->train();
    return sum / static_cast<double>(nval * N);
  };

  std::ofstream metrics(opt.out / "metrics.jsonl", std::ios::app);
  if (!metrics) throw OutputError((opt.out / "metrics.jsonl").string() + ": cannot open for writing");
  const auto t0 = Clock::now();
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  const double wall_at_start = st.wall_seconds;
  SamplerTrainResult res;

  auto card = [&]() {
    nlohmann::json c = token_run::card_fields(opt, prior_id, static_cast<long>(train.size()), st, res.val_loss);
    c["model"] = "mapprior token transformer (frontier-expansion sampler)";
    c["mode"] = opt.mode;
    c["prior"] = fs::absolute(opt.prior).lexically_normal().string();
    c["prior_codebook_size"] = pc.codebook_size;
    return c;
  };
  auto save = [&](const char* why) {
    st.wall_seconds = wall_at_start + since(t0);
    torch::serialize::OutputArchive root;
    token_run::write_state(root, *model, adam, cfg.to_json().dump(), st, gen);
    save_training_checkpoint(root, ckpt_path);
    train_codes.save(codes_path, prior_id);
    save_sampler(model, weights_path, opt.mode, card());
    log::debug() << "checkpoint (" << why << ") at step " << st.step;
  };

  const LrSchedule schedule{opt.lr_schedule, opt.lr, opt.lr_min_ratio, opt.steps};
  InterruptGuard guard;
  model->train();
  const long B = opt.batch_size;
  Progress bar("training sampler", opt.steps > 0 ? static_cast<std::uint64_t>(opt.steps) : 0, "steps");
  bar.resume_at(static_cast<std::uint64_t>(st.step));  // rate and ETA of this invocation
  auto last_ckpt = Clock::now();
  double acc = 0;
  int acc_n = 0;
  long samples_here = 0;
  while (true) {
    if (opt.steps > 0 && st.step >= opt.steps) break;
    if (opt.minutes > 0 && since(t0) >= opt.minutes * 60) break;
    if (interrupted()) {
      res.interrupted = true;
      break;
    }
    auto pick = torch::randint(static_cast<int64_t>(train.size()), {B}, gen, torch::kLong);
    auto gpix = opt.pixel_augment ? torch::randint(8, {B}, gen, torch::kLong) : torch::zeros({B}, torch::kLong);
    auto order = torch::randint(8, {B}, gen, torch::kLong);
    std::vector<std::int64_t> idx(pick.data_ptr<int64_t>(), pick.data_ptr<int64_t>() + B);
    std::vector<int> g(gpix.data_ptr<int64_t>(), gpix.data_ptr<int64_t>() + B);
    auto z = to_scan_order(train_codes.get(idx, g), order, perms).to(dev);
    auto logits = model->forward(z, order.to(dev));
    auto loss = torch::nn::functional::cross_entropy(logits.reshape({-1, cfg.vocab_size}), z.reshape({-1}));
    adam.zero_grad();
    loss.backward();
    if (opt.grad_clip > 0) torch::nn::utils::clip_grad_norm_(model->parameters(), opt.grad_clip);
    schedule.apply(adam, st.step);
    adam.step();
    ++st.step;
    st.samples += B;
    samples_here += B;
    const double l = loss.item<double>();
    if (res.first_loss < 0) res.first_loss = l;
    acc += l;
    ++acc_n;
    const double sps = samples_here / std::max(1e-9, since(t0));
    if (st.step % opt.log_every == 0) {
      res.last_loss = acc / acc_n;
      metrics << nlohmann::json({{"step", st.step},
                                 {"time_s", wall_at_start + since(t0)},
                                 {"loss", res.last_loss},
                                 {"lr", schedule.at(st.step)},
                                 {"samples_per_s", sps},
                                 {"encode_s", train_codes.encode_seconds()},
                                 {"cached_windows", train_codes.cached()}})
                     .dump()
              << "\n"
              << std::flush;
      acc = 0;
      acc_n = 0;
    }
    if (st.step % opt.eval_every == 0) {
      res.val_loss = validate();
      token_run::log_val_loss(metrics, st.step, wall_at_start + since(t0), res.val_loss);
    }
    bar.set_status(token_run::status(acc_n ? acc / acc_n : res.last_loss, res.val_loss, sps));
    bar.tick();
    if (since(last_ckpt) >= opt.checkpoint_minutes * 60) {
      save("interval");
      last_ckpt = Clock::now();
    }
  }
  bar.finish();
  if (acc_n > 0) res.last_loss = acc / acc_n;
  res.val_loss = validate();
  save("final");
  token_run::finish(res, st, samples_here, since(t0), ckpt_path);
  return res;
}

}  // namespace mapprior
