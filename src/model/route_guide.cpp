#include "mapprior/model/route_guide.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>

#include "mapprior/core/classes.h"
#include "mapprior/core/error.h"
#include "mapprior/core/progress.h"
#include "mapprior/model/safetensors.h"

namespace mapprior {

CodeStats measure_code_stats(VQAutoencoder& prior, const WindowDataset& ds, long max_windows,
                             std::uint64_t seed, int sub) {
  const PriorConfig& pc = prior->config();
  ds.require(pc.in_channels, pc.image_size, "the prior",
             "build the dataset with the prior's window size or pass the prior trained on it");
  const int n = pc.latent_size(), ppt = pc.image_size / n;
  if (sub < 1 || sub * sub > 16 || ppt % sub != 0)
    throw InputError("code stats: sub-cells per token side must divide " + std::to_string(ppt) +
                     " and be at most 4");
  const int K = pc.codebook_size, cell = ppt / sub;
  std::vector<std::uint64_t> idx(ds.size());
  std::iota(idx.begin(), idx.end(), 0);
  if (max_windows > 0 && static_cast<std::uint64_t>(max_windows) < idx.size()) {
    std::mt19937_64 rng(seed);
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(static_cast<std::size_t>(max_windows));
    std::sort(idx.begin(), idx.end());
  }
  c10::InferenceMode inference;
  prior->eval();
  std::vector<double> sum(static_cast<std::size_t>(K) * sub * sub, 0.0);
  std::vector<std::int64_t> count(K, 0);
  const int batch = 16, S = pc.image_size;
  const std::size_t per = ds.values_per_window();
  Progress bar("code stats", idx.size(), "windows");
  std::vector<float> buf;
  for (std::size_t b0 = 0; b0 < idx.size(); b0 += batch) {
    const std::size_t nb = std::min<std::size_t>(batch, idx.size() - b0);
    buf.resize(nb * per);
    for (std::size_t i = 0; i < nb; ++i) ds.unpack(idx[b0 + i], buf.data() + i * per);
    auto x = torch::from_blob(buf.data(), {static_cast<long>(nb), pc.in_channels, S, S});
    auto codes = prior->encode(x).contiguous();  // [nb, n, n]
    const auto* cd = codes.data_ptr<std::int64_t>();
    for (std::size_t i = 0; i < nb; ++i) {
      const float* drv =
          buf.data() + i * per + static_cast<std::size_t>(LayoutClass::kDrivable) * S * S;
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) {
          const std::int64_t k = cd[(i * n + r) * n + c];
          ++count[k];
          for (int sr = 0; sr < sub; ++sr)
            for (int sc = 0; sc < sub; ++sc) {
              double on = 0;
              for (int y = 0; y < cell; ++y)
                for (int xx = 0; xx < cell; ++xx)
                  on += drv[(r * ppt + sr * cell + y) * S + c * ppt + sc * cell + xx];
              sum[(static_cast<std::size_t>(k) * sub + sr) * sub + sc] += on / (cell * cell);
            }
        }
    }
    bar.tick(nb);
  }
  bar.finish();
  CodeStats cs;
  cs.sub = sub;
  cs.windows = static_cast<long>(idx.size());
  cs.drivable = torch::zeros({K, sub, sub});
  cs.count = torch::tensor(count);
  auto a = cs.drivable.accessor<float, 3>();
  for (int k = 0; k < K; ++k)
    for (int sr = 0; sr < sub; ++sr)
      for (int sc = 0; sc < sub; ++sc)
        a[k][sr][sc] = count[k] ? static_cast<float>(
                                      sum[(static_cast<std::size_t>(k) * sub + sr) * sub + sc] / count[k])
                                : 0.0f;
  return cs;
}

void save_code_stats(const CodeStats& stats, const fs::path& path) {
  SafeTensors st;
  st.tensors["drivable"] = stats.drivable;
  st.tensors["count"] = stats.count;
  st.metadata["mapprior_kind"] = "code_stats";
  st.metadata["prior_id"] = stats.prior_id;
  st.metadata["sub"] = std::to_string(stats.sub);
  st.metadata["windows"] = std::to_string(stats.windows);
  write_safetensors(st, path, StorageDtype::kF32);
}

CodeStats load_code_stats(const fs::path& path) {
  if (!fs::exists(path))
    throw ModelError(path.string() + ": the code statistics for route following do not exist; make "
                     "them with `mapprior train route-guide --prior PRIOR --data D --out " + path.string() +
                     "` or pass --unconditional");
  SafeTensors st = read_safetensors(path);
  auto kind = st.metadata.find("mapprior_kind");
  if (kind == st.metadata.end() || kind->second != "code_stats" || !st.tensors.count("drivable") ||
      !st.tensors.count("count"))
    throw ModelError(path.string() + ": not a code statistics file (mapprior train route-guide writes them)");
  CodeStats cs;
  cs.drivable = st.tensors["drivable"].to(torch::kFloat);
  cs.count = st.tensors["count"].to(torch::kLong);
  cs.prior_id = st.metadata.count("prior_id") ? st.metadata["prior_id"] : "";
  try {
    cs.sub = std::stoi(st.metadata.at("sub"));
    cs.windows = std::stol(st.metadata.at("windows"));
  } catch (const std::exception&) {
    throw ModelError(path.string() + ": code statistics without a valid 'sub' or 'windows' entry");
  }
  if (cs.drivable.dim() != 3 || cs.drivable.size(1) != cs.sub || cs.drivable.size(2) != cs.sub ||
      cs.count.dim() != 1 || cs.count.size(0) != cs.drivable.size(0))
    throw ModelError(path.string() + ": code statistics tensors have inconsistent shapes");
  return cs;
}

RouteGuide::RouteGuide(CodeStats stats, double min_drivable)
    : stats_(std::move(stats)), min_drivable_(min_drivable) {
  if (!(min_drivable >= 0 && min_drivable <= 1))
    throw InputError("route guide: the drivable threshold must be in [0, 1]");
}

torch::Tensor RouteGuide::mean_drivable(std::uint16_t cells) const {
  const int s = stats_.sub;
  auto flat = stats_.drivable.view({stats_.drivable.size(0), s * s});
  std::vector<std::int64_t> bits;
  for (int i = 0; i < s * s; ++i)
    if (cells & (1u << i)) bits.push_back(i);
  if (bits.empty()) return torch::ones({stats_.drivable.size(0)});
  return flat.index_select(1, torch::tensor(bits)).mean(1);
}

const torch::Tensor& RouteGuide::allowed(std::uint16_t cells) {
  auto it = cache_.find(cells);
  if (it != cache_.end()) return it->second;
  torch::Tensor ok = (mean_drivable(cells) >= min_drivable_).logical_and(stats_.count > 0);
  return cache_.emplace(cells, ok).first->second;
}

const torch::Tensor& RouteGuide::log_drivable(std::uint16_t cells) {
  auto it = log_cache_.find(cells);
  if (it != log_cache_.end()) return it->second;
  torch::Tensor l = (mean_drivable(cells) + 0.01).log().masked_fill(
      stats_.count == 0, -std::numeric_limits<float>::infinity());
  return log_cache_.emplace(cells, l).first->second;
}

}  // namespace mapprior
