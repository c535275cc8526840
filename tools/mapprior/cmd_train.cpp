// mapprior train: training commands. `train` is a parent; `prior` trains the VQ autoencoder map
// prior. Later subcommands (sampler) add a register_train_<name>() beside register_train_prior().
//   mapprior train prior --data D --out RUN [--minutes M] [--steps N] [--resume] [--device cuda]
#include <memory>

#include "commands.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#ifdef MAPPRIOR_HAVE_MODEL
#include "mapprior/model/omp_env.h"
#include "mapprior/model/trainer.h"
#endif

namespace mapprior::cli {

void add_lr_schedule_options(CLI::App* cmd, std::string& schedule, double& min_ratio) {
  cmd->add_option("--lr-schedule", schedule,
                  "constant, or cosine: decay to lr * --lr-min-ratio at --steps")
      ->capture_default_str()
      ->check(CLI::IsMember({"constant", "cosine"}));
  cmd->add_option("--lr-min-ratio", min_ratio,
                  "Final learning rate of the cosine schedule, as a fraction of --lr")
      ->capture_default_str();
}

namespace {

void register_train_prior(CLI::App& train, Registry& reg) {
  auto* cmd = train.add_subcommand(
      "prior",
      "Train the map prior (VQ autoencoder with PatchGAN) on a window dataset. Checkpoints go to "
      "RUN/checkpoint.pt every few minutes, weights to RUN/prior.safetensors (fp16); Ctrl-C saves "
      "and exits; --resume continues.");
#ifdef MAPPRIOR_HAVE_MODEL
  auto o = std::make_shared<PriorTrainOptions>();
  auto data = std::make_shared<std::string>(), out = std::make_shared<std::string>(),
       config = std::make_shared<std::string>();
  cmd->add_option("--data", *data, "Dataset directory with train.mpw, val.mpw (and manifest.json)")
      ->required();
  cmd->add_option("--out", *out, "Run directory (created)")->required();
  cmd->add_option("--config", *config,
                  "Model config JSON (default: the built-in config, or the checkpoint's when "
                  "resuming)");
  cmd->add_option("--minutes", o->minutes, "Wall-clock budget of this invocation (0 = none)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--steps", o->steps, "Stop at this global step (0 = none)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--resume", o->resume, "Continue from RUN/checkpoint.pt");
  cmd->add_option("--device", o->device, "cpu or cuda")
      ->capture_default_str()
      ->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->add_option("--seed", o->seed, "Seed of initialisation, batch order and code restarts")
      ->capture_default_str();
  cmd->add_option("--batch-size", o->batch_size, "Windows per step")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--lr", o->lr, "Adam learning rate")->capture_default_str();
  cmd->add_option("--checkpoint-minutes", o->checkpoint_minutes,
                  "Minutes between checkpoints (a SIGKILL loses at most this much)")
      ->capture_default_str();
  cmd->add_option("--eval-every", o->eval_every,
                  "Steps between per-class IoU on the fixed validation batch")
      ->capture_default_str();
  cmd->add_option("--val-batch", o->val_batch, "Windows in the fixed validation batch")
      ->capture_default_str();
  auto init = std::make_shared<std::string>();
  cmd->add_option("--init", *init,
                  "Start a new run from these prior weights (fine-tuning; their config is used)");
  cmd->add_flag("--decoder-only", o->decoder_only,
                "Train only the decoder of --init: the encoder and codebook stay frozen, so the "
                "codes, and every sampler, sketch and refine model trained on them, stay valid");
  add_lr_schedule_options(cmd, o->lr_schedule, o->lr_min_ratio);
  reg.push_back({cmd, [o, data, out, config, init] {
                   reexec_with_passive_omp_wait();  // 3-4x faster on busy cores (omp_env.h)
                   o->data = *data;
                   o->out = *out;
                   o->config = *config;
                   o->init = *init;
                   PriorTrainResult r = train_prior(*o);
                   log::info() << "trained to step " << r.step << " (" << r.samples
                               << " samples in " << static_cast<long>(r.seconds) << " s, "
                               << r.samples_per_second << " samples/s); weights: "
                               << (fs::path(*out) / "prior.safetensors").string();
                   if (r.interrupted) throw Interrupted("training interrupted; state saved");
                   return 0;
                 }});
#else
  reg.push_back({cmd, [] () -> int {
                   throw ModelError("this mapprior was built without LibTorch; install it "
                                    "(libtorch-dev) and rebuild to train");
                 }});
#endif
}

}  // namespace

void register_train(CLI::App& app, Registry& reg) {
  auto* train = app.add_subcommand("train", "Train models (the map prior)");
  train->require_subcommand(1);
  register_train_prior(*train, reg);
  register_train_sampler(*train, reg);
}

}  // namespace mapprior::cli
