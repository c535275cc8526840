#pragma once
// Real-vs-generated comparison of two window sets: linear MMD over every window, RBF MMD and
// layout statistics over a seeded subsample of each set. A set is a window file
// (core/window_dataset.h), windows held in memory, or a subset of either.
//
//   WindowCompareOptions opt;  opt.max_windows = 2000;  opt.seed = 1;
//   WindowComparison c = compare_windows("data/val.mpw", "gen/samples.mpw", opt);
//   WindowDataset val("data/val.mpw");             // values: n x 6 x 192 x 192 bytes in memory
//   WindowSet gen = WindowSet::of(values, 6, 192, 192, "generated");
//   WindowComparison d = compare_windows(WindowSet::of(val), gen, opt);
//   std::cout << c.linear_mmd << " " << c.rbf.mmd2 << "\n";   nlohmann::json j = to_json(c);
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapprior/eval/metrics.h"

namespace mapprior {

namespace fs = std::filesystem;

class WindowDataset;

struct WindowCompareOptions {
  int max_windows = 2000;      // per set, for RBF MMD and layout statistics (0 = all windows)
  std::uint64_t seed = 1;      // which windows the subsample takes
  int pool = 4;                // RBF MMD average pooling (192 -> 48)
  double sigma2 = 0;           // RBF bandwidth σ²; 0 = median heuristic
  double resolution = kMetersPerPixel;  // metres per pixel of the windows (for layout statistics)
  LayoutStatsOptions stats;    // statistics of each window (threshold, holes, spur pruning)
  void check() const;
};

// A set of binary windows (classes x height x width values, plane-major, 0 or 1), read one at
// a time. Views do not own what they read: a file or vector must outlive its set.
struct WindowSet {
  std::string name;            // for messages: the file, or what the windows are
  int classes = 0, height = 0, width = 0;
  std::uint64_t size = 0;
  // Writes window `index` (< size) as classes*height*width values 0 / 1.
  std::function<void(std::uint64_t index, std::uint8_t* out)> unpack;
  // Empty, or one group id per window (-1 = none): generated windows of one group (a stretch of
  // route) are also compared with the real set on their own (WindowComparison::groups).
  std::vector<int> groups;

  std::size_t values_per_window() const {
    return static_cast<std::size_t>(classes) * height * width;
  }
  static WindowSet of(const WindowDataset& d);
  // values: size x classes x height x width bytes, nonzero = on.
  static WindowSet of(const std::vector<std::uint8_t>& values, int classes, int height, int width,
                      std::string name);
  // The windows at `indices` (each < size), in that order; groups follow them.
  WindowSet subset(const std::vector<std::uint64_t>& indices) const;
};

// One group of generated windows against the whole real set.
struct GroupComparison {
  std::uint64_t windows = 0;                  // generated windows in the group
  std::optional<double> linear_mmd;           // every window of the group (nullopt: none)
  std::optional<double> linear_mmd_unbiased;  // nullopt with < 2 windows
  std::optional<RbfMmdResult> rbf;            // the group's subsampled windows, the overall σ²
  LayoutStats stats;                          // the group's subsampled windows
};

struct WindowComparison {
  double linear_mmd = 0;       // ‖mean(real) − mean(generated)‖², every window of both sets
  double linear_mmd_unbiased = 0;  // LinearMmd::value_unbiased, every window of both sets
  std::uint64_t real_windows = 0, generated_windows = 0;
  RbfMmdResult rbf;
  LayoutStats real_stats, generated_stats;  // pooled over the subsample
  std::vector<GroupComparison> groups;      // by group id, when the generated set has groups
};

// Both sets must have the same classes (6) and window size and at least 2 windows. Throws
// InputError naming the set.
WindowComparison compare_windows(const WindowSet& real, const WindowSet& generated,
                                 const WindowCompareOptions& options = {});
// The same for two window files.
WindowComparison compare_windows(const fs::path& real, const fs::path& generated,
                                 const WindowCompareOptions& options = {});
nlohmann::json to_json(const WindowComparison& c);
nlohmann::json to_json(const GroupComparison& g);

// `count` distinct indices of [0, n) in increasing order, chosen by `seed` (all when count >= n
// or count == 0).
std::vector<std::uint64_t> subsample_indices(std::uint64_t n, std::uint64_t count,
                                             std::uint64_t seed);

}  // namespace mapprior
