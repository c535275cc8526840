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
  stats.check();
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

WindowSet WindowSet::of(const WindowDataset& d) {
  WindowSet s;
  s.name = d.path().string();
  s.classes = d.classes();
  s.height = d.height();
  s.width = d.width();
  s.size = d.size();
  s.unpack = [&d](std::uint64_t i, std::uint8_t* out) { d.unpack(i, out); };
  return s;
}

WindowSet WindowSet::of(const std::vector<std::uint8_t>& values, int classes, int height,
                        int width, std::string name) {
  WindowSet s;
  s.name = std::move(name);
  s.classes = classes;
  s.height = height;
  s.width = width;
  const std::size_t per = s.values_per_window();
  if (!per || values.size() % per)
    throw InputError(s.name + ": " + std::to_string(values.size()) +
                     " values are not whole windows of " + std::to_string(classes) + "x" +
                     std::to_string(height) + "x" + std::to_string(width));
  s.size = values.size() / per;
  s.unpack = [&values, per](std::uint64_t i, std::uint8_t* out) {
    const std::uint8_t* w = values.data() + i * per;
    for (std::size_t k = 0; k < per; ++k) out[k] = w[k] != 0;
  };
  return s;
}

WindowSet WindowSet::subset(const std::vector<std::uint64_t>& indices) const {
  for (std::uint64_t i : indices)
    if (i >= size)
      throw InputError(name + ": window " + std::to_string(i) + " of a subset is past the end (" +
                       std::to_string(size) + " windows)");
  WindowSet s = *this;
  s.size = indices.size();
  s.unpack = [inner = unpack, indices](std::uint64_t i, std::uint8_t* out) {
    inner(indices[i], out);
  };
  s.groups.clear();
  if (!groups.empty())
    for (std::uint64_t i : indices) s.groups.push_back(groups[i]);
  return s;
}

WindowComparison compare_windows(const WindowSet& real, const WindowSet& gen,
                                 const WindowCompareOptions& options) {
  options.check();
  for (const WindowSet* d : {&real, &gen}) {
    if (d->classes != kNumClasses)
      throw InputError(d->name + ": windows have " + std::to_string(d->classes) +
                       " classes, expected " + std::to_string(kNumClasses));
    if (d->size < 2)
      throw InputError(d->name + ": has " + std::to_string(d->size) +
                       " windows, need at least 2 to compare");
  }
  if (real.height != gen.height || real.width != gen.width)
    throw InputError(gen.name + ": windows are " + std::to_string(gen.width) + "x" +
                     std::to_string(gen.height) + " px but " + real.name + " has " +
                     std::to_string(real.width) + "x" + std::to_string(real.height));
  if (!gen.groups.empty() && gen.groups.size() != gen.size)
    throw InputError(gen.name + ": " + std::to_string(gen.groups.size()) + " group ids for " +
                     std::to_string(gen.size) + " windows");
  const int h = real.height, w = real.width;
  int groups = 0;
  for (int g : gen.groups) groups = std::max(groups, g + 1);
  RbfMmdOptions ro;
  ro.pool = options.pool;
  ro.sigma2 = options.sigma2;
  ro.max_windows = 0;  // the subsample is chosen here, by index
  const std::size_t values = real.values_per_window();
  LinearMmd linear(values);
  std::vector<LinearMmd> group_linear(groups, LinearMmd(values));
  RbfMmd rbf(kNumClasses, h, w, ro);
  WindowComparison out;
  out.groups.resize(groups);
  std::vector<std::uint8_t> bits(values), planes(values);
  Progress bar("comparing windows", real.size + gen.size, "windows");
  for (int set = 0; set < 2; ++set) {
    const WindowSet& d = set == 0 ? real : gen;
    const auto chosen = subsample_indices(d.size, static_cast<std::uint64_t>(options.max_windows),
                                          options.seed + static_cast<std::uint64_t>(set));
    std::size_t next = 0;
    LayoutStats& stats = set == 0 ? out.real_stats : out.generated_stats;
    for (std::uint64_t i = 0; i < d.size; ++i) {
      d.unpack(i, bits.data());
      const int g = set == 1 && groups ? d.groups[i] : -1;
      if (set == 0) linear.add_real(bits.data());
      else linear.add_generated(bits.data());
      if (g >= 0) {
        group_linear[g].add_generated(bits.data());
        ++out.groups[g].windows;
      }
      if (next < chosen.size() && chosen[next] == i) {
        ++next;
        if (set == 0) rbf.add_real(bits.data());
        else rbf.add_generated(bits.data(), g);
        for (std::size_t k = 0; k < bits.size(); ++k) planes[k] = bits[k] ? 255 : 0;
        const LayoutStats ws = layout_stats(planes.data(), h, w, nullptr, options.resolution,
                                            options.stats);
        stats.add(ws);
        if (g >= 0) out.groups[g].stats.add(ws);
      }
      bar.tick();
    }
  }
  bar.finish();
  out.linear_mmd = linear.value();
  out.linear_mmd_unbiased = linear.value_unbiased();
  for (int g = 0; g < groups; ++g) {
    group_linear[g].add_real_of(linear);  // every group is compared with the whole real set
    GroupComparison& gc = out.groups[g];
    if (gc.windows >= 1) gc.linear_mmd = group_linear[g].value();
    if (gc.windows >= 2) gc.linear_mmd_unbiased = group_linear[g].value_unbiased();
  }
  out.real_windows = real.size;
  out.generated_windows = gen.size;
  log::info() << "RBF MMD on " << rbf.pooled_dims() << "-dim pooled windows ...";
  std::vector<std::optional<RbfMmdResult>> group_rbf;
  out.rbf = rbf.result(groups ? &group_rbf : nullptr);
  for (int g = 0; g < groups && g < static_cast<int>(group_rbf.size()); ++g)
    out.groups[g].rbf = group_rbf[g];
  return out;
}

WindowComparison compare_windows(const fs::path& real_path, const fs::path& gen_path,
                                 const WindowCompareOptions& options) {
  options.check();
  WindowDataset real(real_path), gen(gen_path);
  return compare_windows(WindowSet::of(real), WindowSet::of(gen), options);
}

nlohmann::json to_json(const WindowComparison& c) {
  nlohmann::json j;
  j["linear_mmd"] = c.linear_mmd;
  j["linear_mmd_unbiased"] = c.linear_mmd_unbiased;
  j["real_windows"] = c.real_windows;
  j["generated_windows"] = c.generated_windows;
  j["rbf_mmd"] = to_json(c.rbf);
  j["real_stats"] = to_json(c.real_stats);
  j["generated_stats"] = to_json(c.generated_stats);
  if (!c.groups.empty()) {
    nlohmann::json g = nlohmann::json::array();
    for (const GroupComparison& gc : c.groups) g.push_back(to_json(gc));
    j["groups"] = g;
  }
  return j;
}

nlohmann::json to_json(const GroupComparison& g) {
  auto opt = [](const std::optional<double>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
  };
  nlohmann::json j;
  j["windows"] = g.windows;
  j["linear_mmd"] = opt(g.linear_mmd);
  j["linear_mmd_unbiased"] = opt(g.linear_mmd_unbiased);
  j["rbf_mmd"] = g.rbf ? to_json(*g.rbf) : nlohmann::json(nullptr);
  j["stats"] = to_json(g.stats);
  return j;
}

}  // namespace mapprior
