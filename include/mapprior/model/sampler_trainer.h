#pragma once
// Training the token transformer on sequences from the frozen prior (DESIGN §3). Each sample is
// a training window (optionally flipped/rotated in pixel space first: pixel_augment), encoded by
// the prior to its window x window codes, and read in a random
// one of the 8 dihedral scan orders (the order is the start token; frontier_sampler.h explains
// why the order acts on grid positions). Loss: cross-entropy over the codebook. Checkpoints,
// Ctrl-C and --resume follow the prior's trainer (trainer.h). Encoded windows are cached in
// memory and saved beside the checkpoint (RUN/codes.bin, tied to the prior's id), so a resumed
// run does not encode them again.
//
//   SamplerTrainOptions opt;  opt.prior = "prior.safetensors";  opt.data = "data/ds";
//   opt.out = "runs/sampler1";  opt.minutes = 60;
//   SamplerTrainResult r = train_sampler(opt);  // RUN/checkpoint.pt, metrics.jsonl, sampler.safetensors
#include <cstdint>
#include <filesystem>
#include <string>

namespace mapprior {

namespace fs = std::filesystem;

struct SamplerTrainOptions {
  std::string mode = "uncond";   // uncond | refine (sketch guidance is not built yet)
  fs::path prior;                // the frozen prior's .safetensors
  fs::path data;                 // directory with train.mpw and val.mpw
  fs::path out;                  // run directory: checkpoint.pt, metrics.jsonl, sampler.safetensors
  fs::path config;               // transformer config JSON; empty = defaults (or the checkpoint's).
                                 // vocab_size and window default to the prior's.
  double minutes = 0;            // wall-clock budget of this invocation; 0 = no limit
  long steps = 0;                // stop at this global step; 0 = no limit (one of the two needed)
  bool resume = false;           // continue from out/checkpoint.pt
  std::string device = "cpu";    // cpu | cuda
  std::uint64_t seed = 1;        // initialisation, batches, augmentation
  int batch_size = 16;           // sequences per step
  double lr = 3e-4;              // Adam, betas (0.9, 0.95)
  // constant, or cosine: lr falls to lr * lr_min_ratio at --steps (needs --steps); a function
  // of the global step (lr_schedule.h), so a resumed run continues it given the same options.
  std::string lr_schedule = "constant";
  double lr_min_ratio = 0.05;
  double grad_clip = 1.0;        // max gradient norm (0 = off)
  double checkpoint_minutes = 5; // interval between checkpoints (and exports)
  int eval_every = 100;          // steps between the validation loss on the fixed batch
  int val_batch = 64;            // sequences in the fixed validation batch
  int log_every = 10;            // steps between metrics.jsonl lines
  // Also flip/rotate windows in pixel space before encoding. Off by default: dataset windows are
  // already rotated and flipped when built, and each pixel transform is one more encoding per
  // window (the encoder, not the transformer, dominates a CPU step until every window is cached).
  bool pixel_augment = false;

  // --mode refine (refine.h): T(z', x) trained on simulated perception of the train windows.
  // Perception preset (core/perception.h) that makes y' of each train window, or "sketch":
  // y' is the window's road centre lines drawn as corridors (core/sketch.h), for the sketch
  // model that `generate` follows a route with (features are then y' pooled, range 0), or
  // "sketch-widths": the same with each corridor as wide as its road's width class.
  std::string preset = "lidar";
  bool one_step = false;         // the one-step variant (all tokens from one pass)
  bool features = true;          // the features x (false: the no-features ablation)
  double output_loss = 1.0;      // lambda_out of L_out through the frozen decoder (0: ablation off)
  int output_loss_windows = 4;   // sequences of each batch that L_out decodes (the CPU cost;
                                 // at most the batch)
  fs::path init;                 // an unconditional sampler to start from (shared shapes copied)
  long max_windows = 0;          // train windows simulated and encoded up front; 0 = all

  void check() const;  // throws InputError naming the option and the fix
};

struct SamplerTrainResult {
  long step = 0;             // global step reached
  long samples = 0;          // sequences seen in this invocation
  double seconds = 0;
  double samples_per_second = 0;
  double last_loss = 0;      // mean training loss over the last log interval
  double val_loss = -1;      // last validation loss (-1 = not evaluated)
  double first_loss = -1;    // loss of this invocation's first step
  bool interrupted = false;  // stopped by Ctrl-C (state saved)
};

SamplerTrainResult train_sampler(const SamplerTrainOptions& opt);
// --mode refine; train_sampler() calls it (refine_trainer.cpp).
SamplerTrainResult train_refine(const SamplerTrainOptions& opt);

// A short id of a weights file (FNV-1a 64 of its bytes, 16 hex digits): changes with the weights.
// Throws InputError when the file cannot be read.
std::string weights_id(const fs::path& path);

// The ids a prior's codes answer to: its own weights_id, then the ids in its card's "code_ids"
// (priors it was decoder-fine-tuned from, whose encoder and codebook it keeps). A model trained
// on codes of any of them works with this prior. Throws like weights_id and read_model_card.
std::vector<std::string> prior_code_ids(const fs::path& prior);

}  // namespace mapprior
