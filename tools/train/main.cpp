// mapprior_train: the trainer without the full CLI (LibTorch + core only, no GDAL or OpenCV),
// so a GPU machine can train. Same options as `mapprior train prior`.
//
//   mapprior_train prior --data data/ds --out runs/prior1 --minutes 60 --device cuda
#include <cstdlib>
#include <functional>
#include <iostream>
#include <map>
#include <string>

#include <torch/torch.h>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/threads.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/trainer.h"

namespace {
const char* kUsage =
    "usage: mapprior_train prior --data DIR --out RUN [--minutes M] [--steps N] [--resume]\n"
    "       [--threads N] [--device cpu|cuda] [--seed S] [--config FILE] [--batch-size B]\n"
    "       [--lr LR] [--checkpoint-minutes M] [--eval-every N] [-v] [-q]\n";
}

int main(int argc, char** argv) {
  using namespace mapprior;
  reexec_with_passive_omp_wait();  // before any work: see omp_env.h
  PriorTrainOptions opt;
  int threads = 0;
  bool verbose = false, quiet = false;
  std::map<std::string, std::function<void(const std::string&)>> with_value = {
      {"--data", [&](const std::string& v) { opt.data = v; }},
      {"--out", [&](const std::string& v) { opt.out = v; }},
      {"--config", [&](const std::string& v) { opt.config = v; }},
      {"--minutes", [&](const std::string& v) { opt.minutes = std::stod(v); }},
      {"--steps", [&](const std::string& v) { opt.steps = std::stol(v); }},
      {"--threads", [&](const std::string& v) { threads = std::stoi(v); }},
      {"--device", [&](const std::string& v) { opt.device = v; }},
      {"--seed", [&](const std::string& v) { opt.seed = std::stoull(v); }},
      {"--batch-size", [&](const std::string& v) { opt.batch_size = std::stoi(v); }},
      {"--lr", [&](const std::string& v) { opt.lr = std::stod(v); }},
      {"--checkpoint-minutes", [&](const std::string& v) { opt.checkpoint_minutes = std::stod(v); }},
      {"--eval-every", [&](const std::string& v) { opt.eval_every = std::stoi(v); }},
  };
  if (argc < 2 || std::string(argv[1]) != "prior") {
    std::cerr << kUsage;
    return 2;
  }
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--resume") {
      opt.resume = true;
    } else if (a == "-v" || a == "--verbose") {
      verbose = true;
    } else if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (with_value.count(a) && i + 1 < argc) {
      try {
        with_value[a](argv[++i]);
      } catch (const std::exception&) {
        std::cerr << a << ": bad value '" << argv[i] << "'\n" << kUsage;
        return 2;
      }
    } else {
      std::cerr << "unknown or incomplete option '" << a << "'\n" << kUsage;
      return 2;
    }
  }
  log::set_level(quiet ? log::Level::kQuiet : verbose ? log::Level::kDebug : log::Level::kInfo);
  set_thread_count(threads);
  setenv("OMP_NUM_THREADS", std::to_string(thread_count()).c_str(), 1);
  try {
    PriorTrainResult r = train_prior(opt);
    std::cout << "step " << r.step << ", " << r.samples_per_second << " samples/s\n";
    return r.interrupted ? Interrupted("").exit_code() : 0;
  } catch (const Error& e) {
    log::error() << e.what();
    return e.exit_code();
  } catch (const std::exception& e) {
    log::error() << "internal error: " << e.what();
    return 1;
  }
}
