#pragma once
// Real-vs-generated comparison of two window files (core/window_dataset.h): linear MMD over every
// window, RBF MMD and layout statistics over a seeded subsample of each set.
//
//   WindowCompareOptions opt;  opt.max_windows = 2000;  opt.seed = 1;
//   WindowComparison c = compare_windows("data/val.mpw", "gen/samples.mpw", opt);
//   std::cout << c.linear_mmd << " " << c.rbf.mmd2 << "\n";
//   nlohmann::json j = to_json(c);
#include <cstdint>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mapprior/eval/metrics.h"

namespace mapprior {

namespace fs = std::filesystem;

struct WindowCompareOptions {
  int max_windows = 2000;      // per set, for RBF MMD and layout statistics (0 = all windows)
  std::uint64_t seed = 1;      // which windows the subsample takes
  int pool = 4;                // RBF MMD average pooling (192 -> 48)
  double sigma2 = 0;           // RBF bandwidth σ²; 0 = median heuristic
  double resolution = kMetersPerPixel;  // metres per pixel of the windows (for layout statistics)
  void check() const;
};

struct WindowComparison {
  double linear_mmd = 0;       // ‖mean(real) − mean(generated)‖², every window of both files
  std::uint64_t real_windows = 0, generated_windows = 0;
  RbfMmdResult rbf;
  LayoutStats real_stats, generated_stats;  // pooled over the subsample
};

// Both files must have the same classes (6) and window size. Throws InputError naming the file.
WindowComparison compare_windows(const fs::path& real, const fs::path& generated,
                                 const WindowCompareOptions& options = {});
nlohmann::json to_json(const WindowComparison& c);

// `count` distinct indices of [0, n) in increasing order, chosen by `seed` (all when count >= n
// or count == 0).
std::vector<std::uint64_t> subsample_indices(std::uint64_t n, std::uint64_t count,
                                             std::uint64_t seed);

}  // namespace mapprior
