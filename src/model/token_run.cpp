#include "token_run.h"

#include <algorithm>
#include <iomanip>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/version.h"
#include "mapprior/model/checkpoint.h"

namespace mapprior::token_run {

torch::Device device_of(const std::string& device) {
  if (device == "cuda" && !torch::cuda::is_available())
    throw InputError("--device cuda: no CUDA device is available to this LibTorch build; use "
                     "--device cpu, or build against a CUDA LibTorch");
  return torch::Device(device == "cuda" ? torch::kCUDA : torch::kCPU);
}

void check_run(const fs::path& ckpt_path, bool resume) {
  if (resume && !fs::exists(ckpt_path))
    throw InputError(ckpt_path.string() + ": no checkpoint to resume; drop --resume to start a new run");
  if (!resume && fs::exists(ckpt_path))
    throw InputError(ckpt_path.string() + ": a run already exists here; pass --resume to continue "
                     "it or choose another --out");
}

VQAutoencoder load_frozen_prior(const fs::path& path, const torch::Device& dev) {
  if (!fs::exists(path))
    throw ModelError(path.string() + ": the prior's weights do not exist; train one with "
                     "`mapprior train prior --data D --out RUN` (RUN/prior.safetensors)");
  VQAutoencoder prior = load_prior(path);
  prior->to(dev);
  prior->eval();
  for (auto& p : prior->parameters()) p.set_requires_grad(false);
  return prior;
}

void require_windows(const WindowDataset& train, const WindowDataset& val, const PriorConfig& pc,
                     const fs::path& prior) {
  for (const WindowDataset* ds : {&train, &val})
    ds->require(pc.in_channels, pc.image_size, "the prior " + prior.string(),
                "build the dataset with the prior's window size or pass the prior trained on it");
}

void write_state(torch::serialize::OutputArchive& root, torch::nn::Module& model,
                 torch::optim::Optimizer& opt, const std::string& config_json, const State& st,
                 const at::Generator& gen) {
  torch::serialize::OutputArchive m, o;
  model.save(m);
  opt.save(o);
  root.write("model", m);
  root.write("opt", o);
  root.write("config", c10::IValue(config_json));
  root.write("step", torch::tensor(static_cast<int64_t>(st.step)));
  root.write("samples", torch::tensor(static_cast<int64_t>(st.samples)));
  root.write("wall_seconds", torch::tensor(st.wall_seconds, torch::kDouble));
  root.write("rng", gen.get_state());
  root.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state());
}

void read_state(torch::serialize::InputArchive& ckpt, torch::nn::Module& model,
                torch::optim::Optimizer& opt, State& st, at::Generator& gen) {
  torch::serialize::InputArchive a;
  ckpt.read("model", a);
  model.load(a);
  ckpt.read("opt", a);
  opt.load(a);
  auto get = [&](const char* key) {
    torch::Tensor t;
    ckpt.read(key, t);
    return t;
  };
  st.step = get("step").item<long>();
  st.samples = get("samples").item<long>();
  st.wall_seconds = get("wall_seconds").item<double>();
  gen.set_state(get("rng"));
  at::Generator global = at::detail::getDefaultCPUGenerator();
  global.set_state(get("torch_rng"));
}

nlohmann::json card_fields(const SamplerTrainOptions& opt, const std::string& prior_id,
                           long train_windows, const State& st, double val_loss) {
  nlohmann::json c;
  c["version"] = MAPPRIOR_VERSION;
  c["prior_id"] = prior_id;
  c["data"] = fs::absolute(opt.data).lexically_normal().string();
  c["train_windows"] = train_windows;
  c["step"] = st.step;
  c["samples"] = st.samples;
  c["wall_seconds"] = st.wall_seconds;
  c["device"] = opt.device;
  c["batch_size"] = opt.batch_size;
  c["lr"] = opt.lr;
  c["lr_schedule"] = opt.lr_schedule;
  c["seed"] = opt.seed;
  c["val_loss"] = val_loss < 0 ? nlohmann::json(nullptr) : nlohmann::json(val_loss);
  return c;
}

void log_val_loss(std::ostream& metrics, long step, double time_s, double val_loss) {
  metrics << nlohmann::json({{"step", step}, {"time_s", time_s}, {"val_loss", val_loss}}).dump()
          << "\n"
          << std::flush;
}

std::string status(double loss, double val_loss, double samples_per_s) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << "loss " << loss;
  if (val_loss >= 0) s << ", val " << val_loss;
  s << ", " << std::setprecision(1) << samples_per_s << " samples/s";
  return s.str();
}

void finish(SamplerTrainResult& res, const State& st, long samples_here, double seconds,
            const fs::path& ckpt_path) {
  res.step = st.step;
  res.samples = samples_here;
  res.seconds = seconds;
  res.samples_per_second = samples_here / std::max(1e-9, seconds);
  if (res.interrupted)
    log::info() << "interrupted at step " << st.step << "; saved " << ckpt_path.string()
                << " (continue with --resume)";
}

}  // namespace mapprior::token_run
