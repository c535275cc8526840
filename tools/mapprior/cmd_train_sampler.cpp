// mapprior train sampler: the token transformer on code sequences of the frozen prior.
//   mapprior train sampler --mode uncond --prior P --data D --out RUN [--minutes M] [--steps N]
//                          [--resume] [--device cuda] [--seed S]
#include <memory>

#include "commands.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#ifdef MAPPRIOR_HAVE_MODEL
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/route_guide.h"
#include "mapprior/model/sampler_trainer.h"
#endif

namespace mapprior::cli {

void register_train_sampler(CLI::App& train, Registry& reg) {
  auto* cmd = train.add_subcommand(
      "sampler",
      "Train the token transformer (the frontier-expansion sampler) on code sequences of a frozen "
      "prior, with the 8-fold dihedral augmentation. Checkpoints go to RUN/checkpoint.pt every few "
      "minutes, weights to RUN/sampler.safetensors; Ctrl-C saves and exits; --resume continues.");
#ifdef MAPPRIOR_HAVE_MODEL
  auto o = std::make_shared<SamplerTrainOptions>();
  auto prior = std::make_shared<std::string>(), data = std::make_shared<std::string>(),
       out = std::make_shared<std::string>(), config = std::make_shared<std::string>();
  cmd->add_option("--mode", o->mode,
                  "uncond: the generate sampler; refine: T(z', x) for `mapprior refine`, trained "
                  "on simulated perception (--preset) of the train windows")
      ->check(CLI::IsMember({"uncond", "refine"}));
  cmd->add_option("--prior", *prior, "The frozen prior's .safetensors")->required();
  cmd->add_option("--data", *data, "Dataset directory with train.mpw and val.mpw")->required();
  cmd->add_option("--out", *out, "Run directory (created)")->required();
  cmd->add_option("--config", *config,
                  "Transformer config JSON (default: built-in, sized to the prior; the "
                  "checkpoint's when resuming)");
  cmd->add_option("--minutes", o->minutes, "Wall-clock budget of this invocation (0 = none)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--steps", o->steps, "Stop at this global step (0 = none)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--resume", o->resume, "Continue from RUN/checkpoint.pt");
  cmd->add_option("--device", o->device, "cpu or cuda")->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->add_option("--seed", o->seed, "Seed of initialisation, batches and augmentation");
  cmd->add_option("--batch-size", o->batch_size, "Sequences per step")->check(CLI::PositiveNumber);
  cmd->add_option("--lr", o->lr, "Adam learning rate");
  add_lr_schedule_options(cmd, o->lr_schedule, o->lr_min_ratio);
  cmd->add_option("--grad-clip", o->grad_clip, "Max gradient norm (0 = off)");
  cmd->add_option("--checkpoint-minutes", o->checkpoint_minutes,
                  "Minutes between checkpoints (a SIGKILL loses at most this much)");
  cmd->add_option("--eval-every", o->eval_every, "Steps between validation losses");
  cmd->add_option("--val-batch", o->val_batch, "Sequences in the fixed validation batch");
  cmd->add_flag("--pixel-augment", o->pixel_augment,
                "Also flip/rotate windows in pixel space before encoding (8x more encodings)");
  auto init = std::make_shared<std::string>();
  cmd->add_option("--preset", o->preset,
                  "refine: what makes y' of a window: camera, lidar or fused (simulated perception), "
                  "sketch (its road centre lines as corridors: generate's sketch model) or "
                  "sketch-widths (corridors as wide as each road's width class: narrow, medium, wide)")
      ->check(CLI::IsMember({"camera", "lidar", "fused", "sketch", "sketch-widths"}));
  cmd->add_flag("--one-step", o->one_step, "refine: the one-step variant (all tokens in one pass)");
  cmd->add_flag("!--no-features", o->features, "refine: no features x (the ablation)");
  cmd->add_option("--output-loss", o->output_loss,
                  "refine: weight of L_out through the frozen decoder (0 = off, the ablation)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--output-loss-windows", o->output_loss_windows,
                  "refine: sequences per batch that L_out decodes (its CPU cost)");
  cmd->add_option("--init", *init,
                  "refine: start from this unconditional sampler's weights (same size), for "
                  "example assets/models/sampler-uncond.safetensors");
  cmd->add_option("--max-windows", o->max_windows,
                  "refine: train windows simulated up front (0 = all)");
  reg.push_back({cmd, [o, prior, data, out, config, init] {
                   o->init = *init;
                   reexec_with_passive_omp_wait();  // 3-4x faster on busy cores (omp_env.h)
                   o->prior = *prior;
                   o->data = *data;
                   o->out = *out;
                   o->config = *config;
                   SamplerTrainResult r = train_sampler(*o);
                   log::info() << "trained to step " << r.step << " (" << r.samples
                               << " sequences in " << static_cast<long>(r.seconds) << " s, "
                               << r.samples_per_second << " sequences/s, loss " << r.last_loss
                               << ", val " << r.val_loss << "); weights: "
                               << (fs::path(*out) / "sampler.safetensors").string();
                   if (r.interrupted) throw Interrupted("training interrupted; state saved");
                   return 0;
                 }});
#else
  reg.push_back({cmd, []() -> int {
                   throw ModelError("this mapprior was built without LibTorch; install it "
                                    "(libtorch-dev) and rebuild to train");
                 }});
#endif

  auto* guide = train.add_subcommand(
      "route-guide",
      "Measure what each code of the prior means on the ground (drivable fraction per 2 m "
      "sub-cell, on real windows) for route following: `generate` keeps the codes that are "
      "drivable under the route.");
#ifdef MAPPRIOR_HAVE_MODEL
  struct GuideArgs {
    std::string prior, data, out, split = "train";
    long windows = 4000;
    std::uint64_t seed = 1;
  };
  auto g = std::make_shared<GuideArgs>();
  guide->add_option("--prior", g->prior, "The prior's .safetensors")->required();
  guide->add_option("--data", g->data, "Dataset directory with train.mpw")->required();
  guide->add_option("--out", g->out, "Output .safetensors (for example assets/models/prior-codes.safetensors)")
      ->required();
  guide->add_option("--split", g->split, "train or val")->check(CLI::IsMember({"train", "val"}));
  guide->add_option("--windows", g->windows, "Windows to measure (a seeded subsample; 0 = all)")
      ->check(CLI::NonNegativeNumber);
  guide->add_option("--seed", g->seed, "Seed of the subsample");
  reg.push_back({guide, [g] {
                   reexec_with_passive_omp_wait();
                   VQAutoencoder prior = load_prior(g->prior);
                   const fs::path ds_path = fs::path(g->data) / (g->split + ".mpw");
                   if (!fs::exists(ds_path))
                     throw InputError(ds_path.string() + ": no such window file; build the dataset "
                                      "with `mapprior dataset build --out " + g->data + "`");
                   WindowDataset ds(ds_path);
                   CodeStats cs = measure_code_stats(prior, ds, g->windows, g->seed);
                   cs.prior_id = weights_id(g->prior);
                   save_code_stats(cs, g->out);
                   const long used = (cs.count > 0).sum().item<long>();
                   log::info() << "measured " << cs.windows << " windows: " << used << " of "
                               << cs.count.size(0) << " codes seen; wrote " << g->out;
                   return 0;
                 }});
#else
  reg.push_back({guide, []() -> int {
                   throw ModelError("this mapprior was built without LibTorch; install it "
                                    "(libtorch-dev) and rebuild");
                 }});
#endif
}

}  // namespace mapprior::cli
