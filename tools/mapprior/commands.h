#pragma once
// The CLI's command registry. Each cmd_<name>.cpp defines register_<name>(), which adds its
// subcommand(s) to the app, binds options to a library Options struct, and adds a Command whose
// run() calls the library. No logic lives here beyond option parsing.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace mapprior {
struct LayoutStatsOptions;  // eval/metrics.h
}

namespace mapprior::cli {

struct Command {
  CLI::App* app;               // the (sub)command this runs for
  std::function<int()> run;    // returns the exit code
};

using Registry = std::vector<Command>;

void register_render(CLI::App& app, Registry& reg);
void register_dataset(CLI::App& app, Registry& reg);
void register_eval(CLI::App& app, Registry& reg);
void register_eval_recon(CLI::App& eval, Registry& reg);  // cmd_eval_recon.cpp
void register_eval_realism(CLI::App& eval, Registry& reg);  // cmd_eval_realism.cpp
void register_info(CLI::App& app, Registry& reg);
void register_train(CLI::App& app, Registry& reg);
void register_export(CLI::App& app, Registry& reg);
void register_train_sampler(CLI::App& train, Registry& reg);  // cmd_train_sampler.cpp
void register_generate(CLI::App& app, Registry& reg);
void register_refine(CLI::App& app, Registry& reg);           // perceive, refine (cmd_refine.cpp)
void register_eval_refine(CLI::App& eval, Registry& reg);     // cmd_refine.cpp

// --spur-prune and --fill-holes bound to layout statistics options (eval stats, compare,
// realism; cmd_eval.cpp).
void add_layout_stats_options(CLI::App* cmd, LayoutStatsOptions& stats);

// --lr-schedule and --lr-min-ratio (train prior, train sampler; cmd_train.cpp).
void add_lr_schedule_options(CLI::App* cmd, std::string& schedule, double& min_ratio);

}  // namespace mapprior::cli
