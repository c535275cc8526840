#include "mapprior/eval/window_compare.h"

#include <algorithm>
#include <numeric>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/window_dataset.h"

namespace mapprior {

void WindowCompareOptions::check() const {
  if (max_windows < 0 || max_windows == 1)
    throw InputError("--max-windows must be 0 (all) or >= 2, got " + std::to_string(max_windows));
  if (pool < 1) throw InputError("--pool must be >= 1");
  if (sigma2 < 0) throw InputError("--sigma2 must be >= 0 (0 = median heuristic)");
  if (!(resolution > 0)) throw InputError("--resolution must be > 0 m per pixel");
}

std::vector<std::uint64_t> subsample_indices(std::uint64_t n, std::uint64_t count,
                                             std::uint64_t seed) {
  std::vector<std::uint64_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  if (count == 0 || count >= n) return idx;
  std::uint64_t s = seed;
  auto next = [&s] {  // SplitMix64
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  for (std::uint64_t i = 0; i < count; ++i) std::swap(idx[i], idx[i + next() % (n - i)]);
  idx.resize(count);
  std::sort(idx.begin(), idx.end());
  return idx;
}

WindowComparison compare_windows(const fs::path& real_path, const fs::path& gen_path,
                                 const WindowCompareOptions& options) {
  options.check();
  WindowDataset real(real_path), gen(gen_path);
  for (const WindowDataset* d : {&real, &gen}) {
    if (d->classes() != kNumClasses)
      throw InputError(d->path().string() + ": windows have " + std::to_string(d->classes()) +
                       " classes, expected " + std::to_string(kNumClasses));
    if (d->size() < 2)
      throw InputError(d->path().string() + ": has " + std::to_string(d->size()) +
                       " windows, need at least 2 to compare");
  }
  if (real.height() != gen.height() || real.width() != gen.width())
    throw InputError(gen_path.string() + ": windows are " + std::to_string(gen.width()) + "x" +
                     std::to_string(gen.height()) + " px but " + real_path.string() + " has " +
                     std::to_string(real.width()) + "x" + std::to_string(real.height()));
  const int h = real.height(), w = real.width();
  RbfMmdOptions ro;
  ro.pool = options.pool;
  ro.sigma2 = options.sigma2;
  ro.max_windows = 0;  // the subsample is chosen here, by index
  LinearMmd linear(real.values_per_window());
  RbfMmd rbf(kNumClasses, h, w, ro);
  WindowComparison out;
  LayoutStatsOptions so;
  std::vector<std::uint8_t> bits(real.values_per_window()), planes(bits.size());
  Progress bar("comparing windows", real.size() + gen.size(), "windows");
  for (int set = 0; set < 2; ++set) {
    const WindowDataset& d = set == 0 ? real : gen;
    const auto chosen = subsample_indices(d.size(), static_cast<std::uint64_t>(options.max_windows),
                                          options.seed + static_cast<std::uint64_t>(set));
    std::size_t next = 0;
    LayoutStats& stats = set == 0 ? out.real_stats : out.generated_stats;
    for (std::uint64_t i = 0; i < d.size(); ++i) {
      d.unpack(i, bits.data());
      if (set == 0) linear.add_real(bits.data());
      else linear.add_generated(bits.data());
      if (next < chosen.size() && chosen[next] == i) {
        ++next;
        if (set == 0) rbf.add_real(bits.data());
        else rbf.add_generated(bits.data());
        for (std::size_t k = 0; k < bits.size(); ++k) planes[k] = bits[k] ? 255 : 0;
        stats.add(layout_stats(planes.data(), h, w, nullptr, options.resolution, so));
      }
      bar.tick();
    }
  }
  bar.finish();
  out.linear_mmd = linear.value();
  out.real_windows = real.size();
  out.generated_windows = gen.size();
  log::info() << "RBF MMD on " << rbf.pooled_dims() << "-dim pooled windows ...";
  out.rbf = rbf.result();
  return out;
}

nlohmann::json to_json(const WindowComparison& c) {
  nlohmann::json j;
  j["linear_mmd"] = c.linear_mmd;
  j["real_windows"] = c.real_windows;
  j["generated_windows"] = c.generated_windows;
  j["rbf_mmd"] = to_json(c.rbf);
  j["real_stats"] = to_json(c.real_stats);
  j["generated_stats"] = to_json(c.generated_stats);
  return j;
}

}  // namespace mapprior
