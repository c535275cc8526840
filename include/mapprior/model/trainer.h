#pragma once
// Training the map prior on window files. Checkpoints (model, discriminator, optimizers, step,
// RNG) are written atomically every few minutes; Ctrl-C saves and returns; resume continues at
// the saved step, and the same seed gives the same run.
//
//   PriorTrainOptions opt;  opt.data = "data/ds";  opt.out = "runs/prior1";  opt.minutes = 60;
//   opt.check();
//   PriorTrainResult r = train_prior(opt);   // RUN/checkpoint.pt, metrics.jsonl, prior.safetensors
#include <filesystem>
#include <optional>
#include <string>

#include "mapprior/model/config.h"

namespace mapprior {

namespace fs = std::filesystem;

struct PriorTrainOptions {
  fs::path data;                 // directory with train.mpw and val.mpw (manifest.json optional)
  fs::path out;                  // run directory: checkpoint.pt, metrics.jsonl, prior.safetensors
  fs::path config;               // model config JSON; empty = defaults (or the checkpoint's)
  double minutes = 0;            // wall-clock budget for this invocation; 0 = no limit
  long steps = 0;                // stop at this global step; 0 = no limit (one of the two needed)
  bool resume = false;           // continue from out/checkpoint.pt
  std::string device = "cpu";    // cpu | cuda
  std::uint64_t seed = 1;        // initialisation, batch order, code restarts
  int batch_size = 8;
  double lr = 4e-4;              // Adam, betas (0.5, 0.9), for both networks
  double checkpoint_minutes = 5; // interval between checkpoints (and fp16 exports)
  int eval_every = 100;          // steps between IoU on the fixed validation batch
  int val_batch = 32;            // windows in the fixed validation batch
  int log_every = 10;            // steps between metrics.jsonl lines
  bool export_each_checkpoint = true;  // also write prior.safetensors at each checkpoint
  // Fine-tuning. init: start a new run from these prior weights (their config is used).
  // decoder_only: train the decoder alone; the encoder and codebook stay frozen, so every code
  // (and every sampler, sketch or refine model trained on codes) stays valid. The weights record
  // the ids of the priors whose codes they share ("code_ids", prior_code_ids()).
  fs::path init;
  bool decoder_only = false;
  // constant, or cosine: lr falls to lr * lr_min_ratio at --steps (needs --steps). The schedule
  // is computed from the step, so a resumed run continues it when given the same options.
  std::string lr_schedule = "constant";
  double lr_min_ratio = 0.05;

  void check() const;  // throws InputError naming the option and the fix
};

struct PriorTrainResult {
  long step = 0;             // global step reached
  long samples = 0;          // samples seen in this invocation
  double seconds = 0;        // wall time of this invocation
  double samples_per_second = 0;
  double last_loss = 0;      // mean total loss over the last log interval
  std::array<double, kNumClasses> val_iou{};  // last evaluation on the fixed batch (-1 = absent)
  bool interrupted = false;  // stopped by Ctrl-C (state saved)
};

PriorTrainResult train_prior(const PriorTrainOptions& opt);

}  // namespace mapprior
