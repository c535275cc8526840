#include "mapprior/model/trainer.h"

#include <chrono>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/log.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/version.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/discriminator.h"
#include "mapprior/model/lr_schedule.h"
#include "mapprior/model/sampler_trainer.h"
#include "mapprior/model/vq_autoencoder.h"

namespace mapprior {

void PriorTrainOptions::check() const {
  auto fail = [](const std::string& m) { throw InputError(m); };
  if (data.empty()) fail("--data: give the dataset directory (with train.mpw and val.mpw)");
  if (out.empty()) fail("--out: give a run directory for checkpoints and weights");
  if (!(minutes >= 0)) fail("--minutes must be >= 0");
  if (steps < 0) fail("--steps must be >= 0");
  if (minutes == 0 && steps == 0)
    fail("give --minutes or --steps (or both), otherwise training never stops");
  if (device != "cpu" && device != "cuda") fail("--device must be cpu or cuda, not '" + device + "'");
  if (batch_size < 1) fail("--batch-size must be >= 1");
  if (!(lr > 0)) fail("--lr must be > 0");
  if (!(checkpoint_minutes > 0)) fail("--checkpoint-minutes must be > 0");
  if (eval_every < 1 || val_batch < 1 || log_every < 1)
    fail("eval_every, val_batch and log_every must be >= 1");
  LrSchedule{lr_schedule, lr, lr_min_ratio, steps}.check();
  if (!init.empty() && resume)
    fail("--init starts a new run from a prior; drop it when resuming (the checkpoint has it)");
  if (decoder_only && init.empty() && !resume)
    fail("--decoder-only fine-tunes an existing prior; give --init PRIOR.safetensors");
}

namespace {

using Clock = std::chrono::steady_clock;

// Fills x [B, C, H, W] (CPU float) with the given windows.
void load_batch(const WindowDataset& ds, const std::vector<std::int64_t>& idx, torch::Tensor& x) {
  const std::size_t n = ds.values_per_window();
  float* p = x.data_ptr<float>();
  for (std::size_t b = 0; b < idx.size(); ++b)
    ds.unpack(static_cast<std::uint64_t>(idx[b]), p + b * n);
}

torch::Tensor batch_of(const WindowDataset& ds, const std::vector<std::int64_t>& idx) {
  auto x = torch::empty({static_cast<long>(idx.size()), ds.classes(), ds.height(), ds.width()});
  load_batch(ds, idx, x);
  return x;
}

void check_dataset(const WindowDataset& ds, const PriorConfig& cfg) {
  ds.require(cfg.in_channels, cfg.image_size, "the model config",
             "build the dataset with that window size or change image_size");
}

// Everything a resumed run needs, beyond the networks.
struct TrainState {
  long step = 0;
  long samples = 0;         // over all invocations
  double wall_seconds = 0;  // over all invocations
  bool codebook_initialized = false;
};

struct Evaluation {
  IouCounts iou;
  double usage = 0;  // fraction of codes used on the batch
  double perplexity = 0;
};

Evaluation evaluate(VQAutoencoder& model, const torch::Tensor& val_x, torch::Device dev) {
  torch::NoGradGuard ng;
  model->eval();
  Evaluation ev;
  const auto k = model->config().codebook_size;
  auto counts = torch::zeros({k}, torch::kDouble);
  for (long b = 0; b < val_x.size(0); b += 8) {
    auto x = val_x.slice(0, b, std::min<long>(b + 8, val_x.size(0))).to(dev);
    auto out = model->forward(x);
    ev.iou.add(out.logits, x);
    counts += torch::bincount(out.indices.reshape({-1}).cpu(), {}, k).to(torch::kDouble);
  }
  auto p = counts / counts.sum();
  ev.usage = (counts > 0).sum().item<double>() / static_cast<double>(k);
  ev.perplexity = torch::exp(-(p * torch::log(p.clamp_min(1e-12))).sum()).item<double>();
  model->train();
  return ev;
}

std::string iou_status(const IouCounts& iou) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << "IoU";
  for (int c = 0; c < kNumClasses; ++c) {
    if (iou.iou(c) < 0) continue;
    s << " " << class_name(c).substr(0, 4) << " " << iou.iou(c);
  }
  return s.str();
}

nlohmann::json iou_json(const IouCounts& iou) {
  nlohmann::json j = nlohmann::json::object();
  for (int c = 0; c < kNumClasses; ++c)
    j[class_name(c)] = iou.iou(c) < 0 ? nlohmann::json(nullptr) : nlohmann::json(iou.iou(c));
  return j;
}

}  // namespace

PriorTrainResult train_prior(const PriorTrainOptions& opt) {
  opt.check();
  torch::set_num_threads(thread_count());
  if (opt.device == "cuda" && !torch::cuda::is_available())
    throw InputError("--device cuda: no CUDA device is available to this LibTorch build; use "
                     "--device cpu, or build against a CUDA LibTorch");
  const torch::Device dev(opt.device == "cuda" ? torch::kCUDA : torch::kCPU);

  const fs::path ckpt_path = opt.out / "checkpoint.pt";
  const fs::path weights_path = opt.out / "prior.safetensors";
  if (opt.resume && !fs::exists(ckpt_path))
    throw InputError(ckpt_path.string() + ": no checkpoint to resume; drop --resume to start a "
                     "new run");
  if (!opt.resume && fs::exists(ckpt_path))
    throw InputError(ckpt_path.string() +
                     ": a run already exists here; pass --resume to continue "
                     "it or choose another --out");
  WindowDataset train(opt.data / "train.mpw");
  WindowDataset val(opt.data / "val.mpw");

  // Config: the checkpoint's when resuming (a --config must then agree), else --config or defaults.
  torch::serialize::InputArchive ckpt;
  PriorConfig cfg;
  PriorConfig init_cfg;  // the config of --init (cfg may grow its decoder head)
  std::optional<PriorConfig> given;
  if (!opt.config.empty()) {
    try {
      given = PriorConfig::from_json(nlohmann::json::parse(read_file(opt.config)));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(opt.config.string() + ": not valid JSON (" + e.what() + ")");
    } catch (const ModelError& e) {
      throw InputError(opt.config.string() + ": " + e.what());
    }
  }
  if (opt.resume) {
    cfg = PriorConfig::from_json(open_training_checkpoint(ckpt, ckpt_path));
    if (given && given->to_json() != cfg.to_json())
      throw InputError(opt.config.string() + ": differs from the config of the run being resumed (" +
                       ckpt_path.string() + "); drop --config when resuming");
  } else if (!opt.init.empty()) {
    cfg = PriorConfig::from_json(read_model_card(opt.init)["config"]);
    init_cfg = cfg;
    if (given) {
      // A --config may grow the decoder's head (decoder_head_blocks), and change nothing else.
      PriorConfig same = *given;
      same.decoder_head_blocks = cfg.decoder_head_blocks;
      if (same.to_json() != cfg.to_json() || given->decoder_head_blocks < cfg.decoder_head_blocks)
        throw InputError(opt.config.string() + ": differs from the config of --init " +
                         opt.init.string() + "; drop --config when fine-tuning, or change only "
                         "decoder_head_blocks (upwards) to grow the decoder");
      cfg = *given;
    }
  } else if (given) {
    cfg = *given;
  }
  cfg.check();
  check_dataset(train, cfg);
  check_dataset(val, cfg);
  ensure_writable_dir(opt.out);  // after every input check: a bad input leaves no run directory
  if (const int n = remove_stale_temporaries(opt.out))
    log::info() << opt.out.string() << ": removed " << n << " temporaries of an earlier killed run";

  torch::manual_seed(opt.seed);
  VQAutoencoder model(cfg);
  PatchDiscriminator disc(cfg);
  model->to(dev);
  disc->to(dev);
  use_channels_last(*model);
  use_channels_last(*disc);
  // Fine-tuning state: whether only the decoder trains, and the ids of the priors whose codes
  // these weights share (kept in the checkpoint, written to the weights' card).
  bool decoder_only = opt.decoder_only;
  nlohmann::json code_ids = nlohmann::json::array();
  if (!opt.init.empty()) {
    VQAutoencoder init = load_prior(opt.init, &init_cfg);
    torch::NoGradGuard ng;
    auto src = module_tensors(*init);
    if (cfg.decoder_head_blocks == init_cfg.decoder_head_blocks) {
      load_module_tensors(*model, src, opt.init.string());
    } else {
      // Growing the head: every tensor of --init is copied; the new head blocks keep their
      // identity start, so the grown prior decodes exactly as --init does at step 0.
      auto mine = module_tensors(*model);
      for (auto& [name, dst] : mine) {
        auto it = src.find(name);
        if (it != src.end() && it->second.sizes() == dst.sizes()) {
          dst.copy_(it->second.to(dst.device(), dst.scalar_type()));
        } else if (name.rfind("decoder.head.", 0) != 0) {
          throw ModelError(opt.init.string() + ": tensor '" + name + "' is missing or has another shape");
        }
      }
      log::info() << "growing the decoder head from " << init_cfg.decoder_head_blocks << " to "
                  << cfg.decoder_head_blocks << " blocks";
    }
    model->to(dev);
    if (decoder_only) code_ids = prior_code_ids(opt.init);
    log::info() << "starting from " << opt.init.string()
                << (decoder_only ? " (decoder only; encoder and codebook frozen)" : "");
  }
  if (opt.resume) {  // before the optimizer: it holds only the decoder's parameters then
    torch::Tensor dec_only;
    if (ckpt.try_read("decoder_only", dec_only)) {
      decoder_only = dec_only.item<bool>();
      c10::IValue ids;
      if (ckpt.try_read("code_ids", ids)) code_ids = nlohmann::json::parse(ids.toStringRef());
    }
    if (opt.decoder_only && !decoder_only)
      throw InputError(ckpt_path.string() + ": this run trains the whole prior; drop "
                       "--decoder-only when resuming it");
  }
  auto adam = torch::optim::AdamOptions(opt.lr).betas({0.5, 0.9});
  torch::optim::Adam opt_g(decoder_only ? model->decoder->parameters() : model->parameters(), adam);
  torch::optim::Adam opt_d(disc->parameters(), adam);
  at::Generator gen = at::detail::createCPUGenerator(opt.seed);
  TrainState st;

  if (opt.resume) {
    torch::serialize::InputArchive a;
    ckpt.read("model", a);
    model->load(a);
    ckpt.read("disc", a);
    disc->load(a);
    ckpt.read("opt_g", a);
    opt_g.load(a);
    ckpt.read("opt_d", a);
    opt_d.load(a);
    // read() into a defined tensor would set_() it: take a fresh one for every key.
    auto get = [&](const char* key) {
      torch::Tensor t;
      ckpt.read(key, t);
      return t;
    };
    st.step = get("step").item<long>();
    st.samples = get("samples").item<long>();
    st.wall_seconds = get("wall_seconds").item<double>();
    st.codebook_initialized = get("codebook_initialized").item<bool>();
    gen.set_state(get("rng"));
    model->to(dev);
    disc->to(dev);
    log::info() << "resuming " << ckpt_path.string() << " at step " << st.step;
  }

  // The fixed validation batch: evenly spaced windows, the same every run.
  std::vector<std::int64_t> val_idx;
  const long nval = std::min<long>(opt.val_batch, static_cast<long>(val.size()));
  for (long i = 0; i < nval; ++i)
    val_idx.push_back(static_cast<std::int64_t>(i * static_cast<long>(val.size()) / nval));
  const torch::Tensor val_x = batch_of(val, val_idx);

  std::ofstream metrics(opt.out / "metrics.jsonl", std::ios::app);
  if (!metrics) throw OutputError((opt.out / "metrics.jsonl").string() + ": cannot open for writing");

  const auto t0 = Clock::now();
  auto since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  double wall_at_start = st.wall_seconds;
  PriorTrainResult res;
  res.val_iou.fill(-1);

  nlohmann::json last_eval_iou = nullptr;
  auto card = [&]() {
    nlohmann::json c;
    c["model"] = "mapprior VQ autoencoder prior";
    c["version"] = MAPPRIOR_VERSION;
    c["data"] = fs::absolute(opt.data).lexically_normal().string();
    c["train_windows"] = train.size();
    c["val_windows"] = val.size();
    c["step"] = st.step;
    c["samples"] = st.samples;
    c["wall_seconds"] = st.wall_seconds;
    c["device"] = opt.device;
    c["threads"] = thread_count();
    c["batch_size"] = opt.batch_size;
    c["lr"] = opt.lr;
    c["seed"] = opt.seed;
    c["val_batch_iou"] = last_eval_iou;  // IoU on the fixed validation batch at the last eval
    c["lr_schedule"] = opt.lr_schedule;
    if (decoder_only) {
      c["decoder_only"] = true;
      c["code_ids"] = code_ids;  // priors with the same encoder and codebook (same codes)
    }
    return c;
  };

  auto save = [&](const char* why) {
    st.wall_seconds = wall_at_start + since(t0);
    torch::serialize::OutputArchive root;
    torch::serialize::OutputArchive m, d, og, od;
    model->save(m);
    disc->save(d);
    opt_g.save(og);
    opt_d.save(od);
    root.write("model", m);
    root.write("disc", d);
    root.write("opt_g", og);
    root.write("opt_d", od);
    root.write("config", c10::IValue(cfg.to_json().dump()));
    root.write("step", torch::tensor(static_cast<int64_t>(st.step)));
    root.write("samples", torch::tensor(static_cast<int64_t>(st.samples)));
    root.write("wall_seconds", torch::tensor(st.wall_seconds, torch::kDouble));
    root.write("codebook_initialized", torch::tensor(st.codebook_initialized));
    root.write("rng", gen.get_state());
    root.write("decoder_only", torch::tensor(decoder_only));
    root.write("code_ids", c10::IValue(code_ids.dump()));
    save_training_checkpoint(root, ckpt_path);
    if (opt.export_each_checkpoint || std::string(why) == "final")
      save_prior(model, weights_path, card(), StorageDtype::kF16);
    log::debug() << "checkpoint (" << why << ") at step " << st.step;
  };

  if (decoder_only) {
    st.codebook_initialized = true;
    for (auto& p : model->encoder->parameters()) p.set_requires_grad(false);
    for (auto& p : model->quantizer->parameters()) p.set_requires_grad(false);
  }
  const LrSchedule schedule{opt.lr_schedule, opt.lr, opt.lr_min_ratio, opt.steps};

  InterruptGuard guard;
  model->train();
  disc->train();
  const long B = opt.batch_size;
  auto x_cpu = torch::empty({B, cfg.in_channels, cfg.image_size, cfg.image_size});
  Progress bar("training prior", opt.steps > 0 ? static_cast<std::uint64_t>(opt.steps) : 0, "steps");
  bar.resume_at(static_cast<std::uint64_t>(st.step));  // rate and ETA of this invocation
  auto last_ckpt = Clock::now();
  double acc_loss = 0, acc_rec = 0, acc_vq = 0, acc_g = 0, acc_d = 0, acc_lambda = 0;
  int acc_n = 0, restarted = 0;
  long samples_here = 0;
  std::string iou_text;
  double ema_loss = -1;  // smoothed loss for the progress line

  while (true) {
    if (opt.steps > 0 && st.step >= opt.steps) break;
    if (opt.minutes > 0 && since(t0) >= opt.minutes * 60) break;
    if (interrupted()) {
      res.interrupted = true;
      break;
    }
    auto pick = torch::randint(static_cast<int64_t>(train.size()), {B}, gen, torch::kLong);
    std::vector<std::int64_t> idx(pick.data_ptr<int64_t>(), pick.data_ptr<int64_t>() + B);
    load_batch(train, idx, x_cpu);
    auto x = x_cpu.to(dev);

    if (!st.codebook_initialized) {
      torch::NoGradGuard ng;
      model->quantizer->init_from(model->encoder(x), gen);
      st.codebook_initialized = true;
    }
    PriorOutput out;
    if (decoder_only) {
      torch::Tensor z_q;
      {
        torch::NoGradGuard ng;
        out.z_e = model->encoder(x);
        z_q = model->quantizer(out.z_e).z_q;
      }
      out.logits = model->decoder(z_q);
      out.vq_loss = torch::zeros({}, x.options());
    } else {
      out = model->forward(x);
    }
    schedule.apply(opt_g, st.step);
    auto rec = reconstruction_loss(out.logits, x, cfg);
    auto loss = rec + out.vq_loss;
    const bool gan_on = cfg.disc_start >= 0 && st.step >= cfg.disc_start && cfg.disc_weight > 0;
    torch::Tensor fake, g_loss, lambda;
    if (gan_on) {
      fake = torch::sigmoid(out.logits);
      g_loss = -disc->forward(fake).mean();
      lambda = cfg.disc_weight *
               adaptive_gan_weight(rec, g_loss, model->decoder->last_layer_weight());
      loss = loss + lambda * g_loss;
    }
    opt_g.zero_grad();
    loss.backward();
    opt_g.step();
    double d_val = 0;
    if (gan_on) {
      opt_d.zero_grad();
      auto d_loss = hinge_d_loss(disc->forward(x), disc->forward(fake.detach()));
      d_loss.backward();
      opt_d.step();
      d_val = d_loss.item<double>();
    }
    ++st.step;
    st.samples += B;
    samples_here += B;
    if (!decoder_only && cfg.restart_every > 0 && st.step % cfg.restart_every == 0)
      restarted += model->quantizer->restart_dead_codes(out.z_e, gen);

    const double loss_now = loss.item<double>();
    ema_loss = st.step == 1 || ema_loss < 0 ? loss_now : 0.95 * ema_loss + 0.05 * loss_now;
    acc_loss += loss_now;
    acc_rec += rec.item<double>();
    acc_vq += out.vq_loss.item<double>();
    if (gan_on) {
      acc_g += g_loss.item<double>();
      acc_d += d_val;
      acc_lambda += lambda.item<double>();
    }
    ++acc_n;
    const double sps = samples_here / std::max(1e-9, since(t0));

    if (st.step % opt.log_every == 0) {
      nlohmann::json j = {{"step", st.step},
                          {"time_s", wall_at_start + since(t0)},
                          {"loss", acc_loss / acc_n},
                          {"rec", acc_rec / acc_n},
                          {"vq", acc_vq / acc_n},
                          {"samples_per_s", sps},
                          {"lr", schedule.at(st.step)},
                          {"restarted_codes", restarted}};
      if (gan_on) {
        j["g"] = acc_g / acc_n;
        j["d"] = acc_d / acc_n;
        j["lambda"] = acc_lambda / acc_n;
      }
      metrics << j.dump() << "\n" << std::flush;
      res.last_loss = acc_loss / acc_n;
      acc_loss = acc_rec = acc_vq = acc_g = acc_d = acc_lambda = 0;
      acc_n = 0;
      restarted = 0;
    }
    if (st.step % opt.eval_every == 0) {
      Evaluation ev = evaluate(model, val_x, dev);
      for (int c = 0; c < kNumClasses; ++c) res.val_iou[c] = ev.iou.iou(c);
      last_eval_iou = iou_json(ev.iou);
      iou_text = iou_status(ev.iou);
      metrics << nlohmann::json({{"step", st.step},
                                 {"time_s", wall_at_start + since(t0)},
                                 {"val_iou", last_eval_iou},
                                 {"val_miou", ev.iou.miou()},
                                 {"val_codebook_usage", ev.usage},
                                 {"val_perplexity", ev.perplexity}})
                     .dump()
              << "\n"
              << std::flush;
      log::debug() << "step " << st.step << " " << iou_text;
    }
    {
      std::ostringstream s;
      s << std::fixed << std::setprecision(3) << "loss " << ema_loss << ", "
        << std::setprecision(1) << sps << " samples/s" << (gan_on ? ", gan" : "") << ", "
        << iou_text;
      bar.set_status(s.str());
    }
    bar.tick();
    if (since(last_ckpt) >= opt.checkpoint_minutes * 60) {
      save("interval");
      last_ckpt = Clock::now();
    }
  }
  bar.finish();
  save("final");
  res.step = st.step;
  res.samples = samples_here;
  res.seconds = since(t0);
  res.samples_per_second = samples_here / std::max(1e-9, res.seconds);
  if (res.interrupted)
    log::info() << "interrupted at step " << st.step << "; saved " << ckpt_path.string()
                << " (continue with --resume)";
  return res;
}

}  // namespace mapprior
