#pragma once
// `mapprior eval refine`: the paper's table on held-out windows (DESIGN §7). Each val window's
// ground truth goes through the simulated perception of a preset (the same seed per window for
// every row); the rows are the perception itself (the baseline, at its best threshold per class)
// and each refine model given. Every row has per-class IoU, mIoU, linear MMD, ECE and frames/s;
// refine rows also the AUROC of their uncertainty as a predictor of their error.
//
//   RefineEvalOptions o;  o.data = "data/ds";  o.prior = "prior.safetensors";  o.preset = "lidar";
//   o.models = {{"mapprior", "sampler-refine-lidar.safetensors"},
//               {"guided", "sampler-refine-lidar.safetensors", "sampler-refine-lidar-1step.safetensors"}};
//   RefineEvalResult r = evaluate_refine(o);
//   nlohmann::json j = to_json(r);
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapprior/eval/metrics.h"

namespace mapprior {

namespace fs = std::filesystem;

struct RefineEvalModel {
  std::string name;               // the row's name
  fs::path path;                  // the refine sampler
  fs::path guide;                 // a one-step model guiding an autoregressive one; empty = none
};

struct RefineEvalOptions {
  fs::path data;                  // directory with val.mpw
  fs::path prior;                 // the prior's .safetensors
  std::string preset = "lidar";   // perception preset
  std::vector<RefineEvalModel> models;
  int windows = 150;              // val windows, evenly spaced over the split
  int samples = 15;               // K for autoregressive models
  float top_p = 0.9f;
  float temperature = 1.0f;
  float guide_weight = 1.0f;      // for rows with a guide (RefineOptions::guide_weight)
  std::uint64_t seed = 1;         // perception and sampling
  int threads = 0;                // for the report (0 = whatever is set)
  fs::path figure;                // PNG: per window input, ground truth, 3 samples, uncertainty,
                                  // error of the first model's mean; empty = none
  int figure_windows = 3;         // rows of the figure (windows spread over the set)
  void check() const;             // InputError naming the option
};

struct RefineEvalRow {
  std::string name;
  std::string model;              // file name ("AR + GUIDE" when guided), or "simulated perception"
  IoUResult iou;
  bool best_threshold = false;    // baseline: IoU/mIoU at each class's best threshold
  std::vector<double> thresholds; // per class, the threshold used for IoU and MMD
  double mmd_linear = 0;          // the paper's: ‖mean X − mean Y‖² of binarised maps
  EceResult ece;
  std::optional<double> auroc;    // uncertainty vs error (refine rows)
  double fps = 0;                 // windows per second of this row's method alone
  int samples = 1;
};

struct RefineEvalResult {
  std::string preset;
  int windows = 0, threads = 0;
  std::vector<RefineEvalRow> rows;
};

// Throws InputError / ModelError naming the file.
RefineEvalResult evaluate_refine(const RefineEvalOptions& opt);
nlohmann::json to_json(const RefineEvalResult& r);

}  // namespace mapprior
