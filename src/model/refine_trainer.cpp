// Training T(z', x) for refine (DESIGN §3, the paper's conditional transformer). Each train
// window gets one simulated perception y' (core/perception.h, seeded by the window's index), and
// is stored as three things computed once up front and kept in RUN/refine-cache.bin: the prior's
// codes of the ground truth (the targets z), of the binarised y' (the condition c), and y' pooled
// to 4 x 4 sub-cells per token (the features x). Steps then need no encoder. Loss: cross-entropy
// over the codebook plus lambda_out * L_out, the prior's reconstruction loss of the ground truth
// against G(gumbel_softmax(logits, tau = 1, hard) . codebook) on a few sequences per batch.
#include <algorithm>
#include <chrono>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/Parallel.h>
#include <torch/torch.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/log.h"
#include "mapprior/core/perception.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/sketch.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/version.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/lr_schedule.h"
#include "mapprior/model/refine.h"
#include "mapprior/model/sampler_trainer.h"
#include "mapprior/model/transformer.h"
#include "mapprior/model/vq_autoencoder.h"
#include "token_run.h"

namespace mapprior {

namespace {

using Clock = std::chrono::steady_clock;

// The perception seed of window i of a split: the same y' for the same window in every run.
std::uint64_t perception_seed(std::uint64_t base, std::uint64_t window, bool val) {
  return (base * 1000003ull + window) * 2 + (val ? 1 : 0);
}

// Codes of the ground truth and of the binarised y', and y' pooled, for windows [0, count).
struct RefineSet {
  long count = 0, tokens = 0, pooled = 0;  // pooled values per window: 6 * (n * 4)^2
  std::vector<std::int16_t> gt, cond;
  std::vector<std::uint8_t> feat;          // pooled y' * 255

  void build(const WindowDataset& ds, long n_windows, VQAutoencoder& prior,
             const PerceptionParams& pp, std::uint64_t seed, bool val, const std::string& what) {
    torch::NoGradGuard ng;
    const auto& pc = prior->config();
    const long S = pc.image_size, n = pc.latent_size(), C = pc.in_channels;
    count = n_windows;
    tokens = n * n;
    const long side = n * kRefineSubcells;
    pooled = C * side * side;
    gt.assign(count * tokens, 0);
    cond.assign(count * tokens, 0);
    feat.assign(count * pooled, 0);
    Progress bar((is_sketch_preset(pp.name) ? "sketching " : "simulating " + pp.name + " perception of ") + what, static_cast<std::uint64_t>(count),
                 "windows");
    const long chunk = 32;
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(C * S * S));
    for (long w0 = 0; w0 < count; w0 += chunk) {
      if (interrupted()) throw Interrupted("interrupted while simulating perception; nothing saved");
      const long m = std::min(chunk, count - w0);
      auto x = torch::empty({m, C, S, S});
      auto y = torch::empty({m, C, S, S});
      for (long i = 0; i < m; ++i)
        ds.unpack(static_cast<std::uint64_t>(w0 + i), x[i].data_ptr<float>());
      at::parallel_for(0, m, 1, [&](int64_t b0, int64_t b1) {
        std::vector<std::uint8_t> g(static_cast<std::size_t>(C * S * S));
        for (int64_t i = b0; i < b1; ++i) {
          const float* src = x[i].data_ptr<float>();
          for (std::size_t k = 0; k < g.size(); ++k) g[k] = src[k] > 0.5f ? 1 : 0;
          const std::uint64_t s = perception_seed(seed, static_cast<std::uint64_t>(w0 + i), val);
          if (is_sketch_preset(pp.name)) {
            SketchParams sp;
            sp.widths = pp.name == kSketchWidthsPreset;
            const std::vector<float> p = simulate_sketch(g.data(), static_cast<int>(S), static_cast<int>(S), sp, s);
            std::copy(p.begin(), p.end(), y[i].data_ptr<float>());
          } else {
            Perception p = simulate_perception(g.data(), static_cast<int>(S), static_cast<int>(S), pp, s);
            std::copy(p.prob.begin(), p.prob.end(), y[i].data_ptr<float>());
          }
        }
      });
      auto zg = prior->encode(x).flatten(1);
      auto zc = prior->encode((y >= 0.5).to(torch::kFloat)).flatten(1);
      auto f = (torch::adaptive_avg_pool2d(y, {side, side}) * 255).round().clamp(0, 255)
                   .to(torch::kUInt8).contiguous();
      auto ag = zg.accessor<long, 2>(), ac = zc.accessor<long, 2>();
      for (long i = 0; i < m; ++i)
        for (long t = 0; t < tokens; ++t) {
          gt[(w0 + i) * tokens + t] = static_cast<std::int16_t>(ag[i][t]);
          cond[(w0 + i) * tokens + t] = static_cast<std::int16_t>(ac[i][t]);
        }
      std::memcpy(feat.data() + w0 * pooled, f.data_ptr<std::uint8_t>(), static_cast<std::size_t>(m * pooled));
      bar.tick(static_cast<std::uint64_t>(m));
    }
    bar.finish();
  }

  // Batch tensors of windows `idx`: z [B, N], cond [B, N], features [B, 97, n, n].
  void batch(const std::vector<std::int64_t>& idx, int n, const torch::Tensor& range_pooled,
             torch::Tensor& z, torch::Tensor& c, torch::Tensor& f) const {
    const long B = static_cast<long>(idx.size());
    z = torch::empty({B, tokens}, torch::kLong);
    c = torch::empty({B, tokens}, torch::kLong);
    auto raw = torch::empty({B, pooled}, torch::kUInt8);
    auto az = z.accessor<long, 2>(), cz = c.accessor<long, 2>();
    for (long b = 0; b < B; ++b) {
      for (long t = 0; t < tokens; ++t) {
        az[b][t] = gt[idx[b] * tokens + t];
        cz[b][t] = cond[idx[b] * tokens + t];
      }
      std::memcpy(raw[b].data_ptr<std::uint8_t>(), feat.data() + idx[b] * pooled, static_cast<std::size_t>(pooled));
    }
    const long side = n * kRefineSubcells, C = pooled / (side * side);
    auto p = raw.to(torch::kFloat).div_(255).view({B, C, n, kRefineSubcells, n, kRefineSubcells})
                 .permute({0, 1, 3, 5, 2, 4})
                 .reshape({B, C * kRefineSubcells * kRefineSubcells, n, n});
    f = torch::cat({p, range_pooled.expand({B, 1, n, n})}, 1);
  }

  // "MPREFN01", u64 count, u64 tokens, u64 pooled, 16 bytes prior id, 64 bytes key, then data.
  void save(const fs::path& path, const std::string& key) const {
    AtomicFile file(path);
    {
      std::ofstream o(file.temp_path(), std::ios::binary);
      const std::uint64_t h[3] = {static_cast<std::uint64_t>(count), static_cast<std::uint64_t>(tokens),
                                  static_cast<std::uint64_t>(pooled)};
      std::string k = key;
      k.resize(80, '\0');
      o.write("MPREFN01", 8);
      o.write(reinterpret_cast<const char*>(h), sizeof h);
      o.write(k.data(), 80);
      o.write(reinterpret_cast<const char*>(gt.data()), static_cast<std::streamsize>(gt.size() * 2));
      o.write(reinterpret_cast<const char*>(cond.data()), static_cast<std::streamsize>(cond.size() * 2));
      o.write(reinterpret_cast<const char*>(feat.data()), static_cast<std::streamsize>(feat.size()));
      if (!o) throw OutputError(path.string() + ": cannot write the refine cache (disk full?)");
    }
    file.commit();
  }
  bool load(const fs::path& path, const std::string& key, long want_count) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    char magic[8];
    std::uint64_t h[3];
    std::string k(80, '\0'), want = key;
    want.resize(80, '\0');
    in.read(magic, 8);
    in.read(reinterpret_cast<char*>(h), sizeof h);
    in.read(k.data(), 80);
    if (!in || std::string(magic, 8) != "MPREFN01" || k != want ||
        h[0] != static_cast<std::uint64_t>(want_count)) {
      log::info() << path.string() << ": made for other windows, prior or preset; rebuilding";
      return false;
    }
    count = static_cast<long>(h[0]), tokens = static_cast<long>(h[1]), pooled = static_cast<long>(h[2]);
    gt.resize(count * tokens);
    cond.resize(count * tokens);
    feat.resize(count * pooled);
    in.read(reinterpret_cast<char*>(gt.data()), static_cast<std::streamsize>(gt.size() * 2));
    in.read(reinterpret_cast<char*>(cond.data()), static_cast<std::streamsize>(cond.size() * 2));
    in.read(reinterpret_cast<char*>(feat.data()), static_cast<std::streamsize>(feat.size()));
    if (!in) {
      log::warn() << path.string() << ": truncated; rebuilding";
      return false;
    }
    log::info() << path.string() << ": " << count << " simulated windows reloaded";
    return true;
  }
};

// Starts a refine model from an unconditional sampler: every tensor of the same name and shape
// is copied; the token embedding keeps its first columns (the rest of the width holds the
// features), the condition embedding starts as the token embedding of the same codes, and the
// position table of the z sequence is copied to the z positions and to the condition positions
// (condition token p and z_p describe the same cell).
void init_from_uncond(TokenTransformer& model, const fs::path& path) {
  TokenTransformer src = load_sampler(path);
  const auto& sc = src->config();
  const auto& c = model->config();
  if (sc.vocab_size != c.vocab_size || sc.window != c.window || sc.n_embd != c.n_embd ||
      sc.n_layer != c.n_layer || sc.n_head != c.n_head)
    throw InputError(path.string() + ": --init needs a sampler of the same size (vocab, window, "
                     "layers, heads, width) as the refine model");
  auto from = module_tensors(*src);
  torch::NoGradGuard ng;
  const long N = c.z_length(), L = c.cond_length;
  const long tokw = c.n_embd - c.feature_embd;
  int copied = 0;
  for (auto& p : model->named_parameters()) {
    const std::string& name = p.key();
    auto& dst = p.value();
    if (name == "tok_emb.weight") {
      const long rows = std::min(dst.size(0), from[name].size(0));
      dst.slice(0, 0, rows).copy_(from[name].slice(0, 0, rows).slice(1, 0, tokw));
    } else if (name == "cond_emb.weight") {
      dst.copy_(from["tok_emb.weight"].slice(0, 0, dst.size(0)).slice(1, 0, tokw));
    } else if (name == "pos_emb.weight") {
      const auto& src_pos = from[name];  // [N, E]
      if (c.one_step) {
        dst.copy_(src_pos.slice(0, 0, N));
      } else {
        dst.slice(0, L, L + N).copy_(src_pos.slice(0, 0, N));
        dst.slice(0, 0, std::min(L, N)).copy_(src_pos.slice(0, 0, std::min(L, N)));
      }
    } else if (from.count(name) && from[name].sizes() == dst.sizes()) {
      dst.copy_(from[name]);
    } else {
      continue;
    }
    ++copied;
  }
  log::info() << "initialised " << copied << " tensors from " << path.string();
}

}  // namespace

SamplerTrainResult train_refine(const SamplerTrainOptions& opt) {
  opt.check();
  torch::set_num_threads(thread_count());
  const torch::Device dev = token_run::device_of(opt.device);
  const fs::path ckpt_path = opt.out / "checkpoint.pt";
  const fs::path weights_path = opt.out / "sampler.safetensors";
  token_run::check_run(ckpt_path, opt.resume);
  VQAutoencoder prior = token_run::load_frozen_prior(opt.prior, dev);
  const PriorConfig& pc = prior->config();
  const int n = pc.latent_size();
  const long N = static_cast<long>(n) * n;

  WindowDataset train(opt.data / "train.mpw");
  WindowDataset val(opt.data / "val.mpw");
  token_run::require_windows(train, val, pc, opt.prior);
  ensure_writable_dir(opt.out);
  if (const int n = remove_stale_temporaries(opt.out))
    log::info() << opt.out.string() << ": removed " << n << " temporaries of an earlier killed run";
  // The sketch "preset" draws centre-line corridors instead of simulating a sensor.
  PerceptionParams pp;
  if (is_sketch_preset(opt.preset)) pp.name = opt.preset;
  else pp = PerceptionParams::preset(opt.preset);

  // Config: the checkpoint's when resuming, else --config / defaults, made a refine model.
  TransformerConfig cfg;
  if (!opt.config.empty()) {
    try {
      auto j = nlohmann::json::parse(read_file(opt.config));
      if (j.is_object() && !j.contains("vocab_size")) j["vocab_size"] = pc.codebook_size;
      if (j.is_object() && !j.contains("window")) j["window"] = n;
      cfg = TransformerConfig::from_json(j);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(opt.config.string() + ": not valid JSON (" + e.what() + ")");
    } catch (const ModelError& e) {
      throw InputError(opt.config.string() + ": " + e.what());
    }
  } else if (!opt.init.empty()) {
    cfg = load_sampler(opt.init)->config();  // the size of the model it starts from
  }
  cfg.vocab_size = pc.codebook_size;
  cfg.window = n;
  cfg.cond_vocab_size = pc.codebook_size;
  cfg.cond_length = static_cast<int>(N);
  cfg.one_step = opt.one_step;
  cfg.feature_channels = opt.features ? kRefineFeatureChannels : 0;
  cfg.feature_embd = opt.features ? (cfg.feature_embd > 0 ? cfg.feature_embd : cfg.n_embd / 6) : 0;
  torch::serialize::InputArchive ckpt;
  if (opt.resume) {
    const TransformerConfig saved = TransformerConfig::from_json(open_training_checkpoint(ckpt, ckpt_path));
    if (saved.one_step != cfg.one_step || (saved.feature_channels > 0) != opt.features)
      throw InputError(ckpt_path.string() + ": the run was started with other --one-step / "
                       "--no-features settings; resume it with the same ones");
    cfg = saved;
  }
  cfg.check();

  torch::manual_seed(opt.seed);
  TokenTransformer model(cfg);
  if (!opt.resume && !opt.init.empty()) init_from_uncond(model, opt.init);
  model->to(dev);
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(opt.lr).betas({0.9, 0.95}));
  const LrSchedule schedule{opt.lr_schedule, opt.lr, opt.lr_min_ratio, opt.steps};
  at::Generator gen = at::detail::createCPUGenerator(opt.seed);
  token_run::State st;
  if (opt.resume) {
    token_run::read_state(ckpt, *model, adam, st, gen);
    model->to(dev);
    log::info() << "resuming " << ckpt_path.string() << " at step " << st.step;
  }

  // Simulated perception of the train windows (once; cached beside the checkpoint) and of a
  // fixed validation batch spread over the val split.
  const std::string prior_id = weights_id(opt.prior);
  const long n_train = opt.max_windows > 0 ? std::min<long>(opt.max_windows, static_cast<long>(train.size()))
                                           : static_cast<long>(train.size());
  const std::string key = prior_id + " " + pp.name + " " + std::to_string(opt.seed) + " " +
                          std::to_string(train.size());
  const fs::path cache_path = opt.out / "refine-cache.bin";
  RefineSet tr;
  if (!tr.load(cache_path, key, n_train)) {
    tr.build(train, n_train, prior, pp, opt.seed, false, "train windows");
    tr.save(cache_path, key);
  }
  // Validation: evenly spaced val windows, gathered into a small dataset of their own.
  RefineSet va;
  const long nval = std::min<long>(opt.val_batch, static_cast<long>(val.size()));
  {
    const fs::path vtmp = opt.out / "val-batch.mpw";
    WindowDatasetWriter w(vtmp, pc.in_channels, pc.image_size, pc.image_size);
    std::vector<float> buf(val.values_per_window());
    std::vector<std::uint8_t> bytes(buf.size());
    for (long i = 0; i < nval; ++i) {
      val.unpack(static_cast<std::uint64_t>(i * static_cast<long>(val.size()) / nval), buf.data());
      for (std::size_t k = 0; k < buf.size(); ++k) bytes[k] = buf[k] > 0.5f ? 1 : 0;
      w.append(bytes.data(), {});
    }
    w.close();
    WindowDataset vds(vtmp);
    va.build(vds, nval, prior, pp, opt.seed, true, "the validation batch");
  }
  // A sketch has no ego: its range plane is 0 (refine_features of a sketch, as generate makes).
  const auto range_pooled =
      is_sketch_preset(pp.name)
          ? torch::zeros({1, 1, n, n})
          : torch::adaptive_avg_pool2d(refine_range(pc.image_size, 0, 0, pc.image_size / 2.0, pc.image_size / 2.0), {n, n});

  auto logits_of = [&](const torch::Tensor& z, const torch::Tensor& c, const torch::Tensor& f) {
    if (cfg.one_step) return model->forward_one_step(c, cfg.feature_channels ? f : torch::Tensor());
    auto order = torch::zeros({z.size(0)}, torch::kLong).to(dev);
    return model->forward(z, order, c, cfg.feature_channels ? f : torch::Tensor());
  };
  std::vector<std::int64_t> val_idx(nval);
  for (long i = 0; i < nval; ++i) val_idx[i] = i;
  auto validate = [&]() {
    torch::NoGradGuard ng;
    model->eval();
    double sum = 0;
    for (long b = 0; b < nval; b += 32) {
      std::vector<std::int64_t> idx(val_idx.begin() + b, val_idx.begin() + std::min(nval, b + 32));
      torch::Tensor z, c, f;
      va.batch(idx, n, range_pooled, z, c, f);
      z = z.to(dev), c = c.to(dev), f = f.to(dev);
      auto logits = logits_of(z, c, f);
      sum += torch::nn::functional::cross_entropy(
                 logits.reshape({-1, cfg.vocab_size}), z.reshape({-1}),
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
  const std::string mode_name = std::string("refine-") + pp.name + (cfg.one_step ? "-1step" : "");

  auto card = [&]() {
    nlohmann::json c = token_run::card_fields(opt, prior_id, n_train, st, res.val_loss);
    c["model"] = "mapprior conditional transformer T(z', x) (refine)";
    c["mode"] = mode_name;
    c["preset"] = pp.name;
    c["one_step"] = cfg.one_step;
    c["features"] = cfg.feature_channels > 0;
    c["output_loss"] = opt.output_loss;
    c["output_loss_windows"] = opt.output_loss_windows;
    c["init"] = opt.init.empty() ? nlohmann::json(nullptr) : nlohmann::json(opt.init.filename().string());
    return c;
  };
  auto save = [&](const char* why) {
    st.wall_seconds = wall_at_start + since(t0);
    torch::serialize::OutputArchive root;
    token_run::write_state(root, *model, adam, cfg.to_json().dump(), st, gen);
    save_training_checkpoint(root, ckpt_path);  // checked writes: a full disk is an error
    save_sampler(model, weights_path, mode_name, card());
    log::debug() << "checkpoint (" << why << ") at step " << st.step;
  };

  InterruptGuard guard;
  model->train();
  const long B = opt.batch_size;
  auto codebook = prior->quantizer->codebook.detach();  // [K, d]
  Progress bar("training " + mode_name, opt.steps > 0 ? static_cast<std::uint64_t>(opt.steps) : 0, "steps");
  bar.resume_at(static_cast<std::uint64_t>(st.step));  // rate and ETA of this invocation
  auto last_ckpt = Clock::now();
  double acc = 0, acc_out = 0;
  int acc_n = 0;
  long samples_here = 0;
  std::vector<float> gt_buf(train.values_per_window());
  while (true) {
    if (opt.steps > 0 && st.step >= opt.steps) break;
    if (opt.minutes > 0 && since(t0) >= opt.minutes * 60) break;
    if (interrupted()) {
      res.interrupted = true;
      break;
    }
    auto pick = torch::randint(n_train, {B}, gen, torch::kLong);
    std::vector<std::int64_t> idx(pick.data_ptr<int64_t>(), pick.data_ptr<int64_t>() + B);
    torch::Tensor z, c, f;
    tr.batch(idx, n, range_pooled, z, c, f);
    z = z.to(dev), c = c.to(dev), f = f.to(dev);
    auto logits = logits_of(z, c, f);  // [B, N, K], row t predicts z_t
    auto ce = torch::nn::functional::cross_entropy(logits.reshape({-1, cfg.vocab_size}), z.reshape({-1}));
    auto loss = ce;
    double out_l = 0;
    if (opt.output_loss > 0) {
      const long w = std::min<long>(opt.output_loss_windows, B);
      auto soft = torch::nn::functional::gumbel_softmax(
          logits.slice(0, 0, w), torch::nn::functional::GumbelSoftmaxFuncOptions().tau(1).hard(true).dim(-1));
      auto zq = torch::matmul(soft, codebook).view({w, n, n, -1}).permute({0, 3, 1, 2});
      auto y = prior->decoder(zq.contiguous());
      auto target = torch::empty({w, pc.in_channels, pc.image_size, pc.image_size});
      for (long b = 0; b < w; ++b) {
        train.unpack(static_cast<std::uint64_t>(idx[b]), gt_buf.data());
        std::memcpy(target[b].data_ptr<float>(), gt_buf.data(), gt_buf.size() * sizeof(float));
      }
      auto lout = reconstruction_loss(y, target.to(dev), pc);
      loss = loss + opt.output_loss * lout;
      out_l = lout.item<double>();
    }
    adam.zero_grad();
    loss.backward();
    if (opt.grad_clip > 0) torch::nn::utils::clip_grad_norm_(model->parameters(), opt.grad_clip);
    schedule.apply(adam, st.step);
    adam.step();
    ++st.step;
    st.samples += B;
    samples_here += B;
    const double l = ce.item<double>();
    if (res.first_loss < 0) res.first_loss = l;
    acc += l;
    acc_out += out_l;
    ++acc_n;
    const double sps = samples_here / std::max(1e-9, since(t0));
    if (st.step % opt.log_every == 0) {
      res.last_loss = acc / acc_n;
      metrics << nlohmann::json({{"step", st.step},
                                 {"time_s", wall_at_start + since(t0)},
                                 {"loss", res.last_loss},
                                 {"output_loss", acc_out / acc_n},
                                 {"samples_per_s", sps}})
                     .dump()
              << "\n"
              << std::flush;
      acc = acc_out = 0;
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
