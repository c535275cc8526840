#pragma once
// What the sampler and refine trainers share (internal to src/model): the run directory and the
// frozen prior they open, the checkpoint fields kept beside the model and its optimizer, the
// model-card fields every token model records, and the lines written to metrics.jsonl and the
// progress bar. The two trainers differ in their data and loss, not in how a run is kept.
//
//   const torch::Device dev = token_run::device_of(opt.device);
//   token_run::check_run(ckpt_path, opt.resume);
//   VQAutoencoder prior = token_run::load_frozen_prior(opt.prior, dev);
//   ...
//   token_run::write_state(root, *model, adam, cfg.to_json().dump(), st, gen);   // save
//   token_run::read_state(ckpt, *model, adam, st, gen);                          // resume
#include <filesystem>
#include <ostream>
#include <string>

#include <ATen/core/Generator.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "mapprior/core/window_dataset.h"
#include "mapprior/model/sampler_trainer.h"
#include "mapprior/model/vq_autoencoder.h"

namespace mapprior::token_run {

namespace fs = std::filesystem;

// Counters that survive a resume.
struct State {
  long step = 0, samples = 0;
  double wall_seconds = 0;  // over all invocations
};

// --device as a torch::Device; cuda without a CUDA build is an input error.
torch::Device device_of(const std::string& device);

// RUN/checkpoint.pt must exist with --resume and must not exist without it.
void check_run(const fs::path& ckpt_path, bool resume);

// The prior's weights on dev, in eval mode, with gradients off; a missing file is a ModelError.
VQAutoencoder load_frozen_prior(const fs::path& path, const torch::Device& dev);

// Both splits must hold the prior's window size and classes.
void require_windows(const WindowDataset& train, const WindowDataset& val, const PriorConfig& pc,
                     const fs::path& prior);

// Writes the model, the optimizer, the config, the counters and both RNG states (dropout draws
// from the default generator, so it is saved too and a resumed run matches one long run).
void write_state(torch::serialize::OutputArchive& root, torch::nn::Module& model,
                 torch::optim::Optimizer& opt, const std::string& config_json, const State& st,
                 const at::Generator& gen);
// Reads what write_state wrote into the given model, optimizer, counters and generator.
void read_state(torch::serialize::InputArchive& ckpt, torch::nn::Module& model,
                torch::optim::Optimizer& opt, State& st, at::Generator& gen);

// The card fields of every token model: version, prior id, data, counters and training options.
nlohmann::json card_fields(const SamplerTrainOptions& opt, const std::string& prior_id,
                           long train_windows, const State& st, double val_loss);

// One metrics.jsonl line for a validation pass.
void log_val_loss(std::ostream& metrics, long step, double time_s, double val_loss);
// The progress bar's status: "loss L[, val V], R samples/s".
std::string status(double loss, double val_loss, double samples_per_s);
// Fills the result's counters for this invocation and says how to go on after a Ctrl-C.
void finish(SamplerTrainResult& res, const State& st, long samples_here, double seconds,
            const fs::path& ckpt_path);

}  // namespace mapprior::token_run
