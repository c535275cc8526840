// mapprior eval recon: how well the prior reconstructs held-out windows (DESIGN §7 metrics).
//   mapprior eval recon --model M --data D --split val --json [--examples 6 --examples-png P]
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/eval/metrics.h"
#include "mapprior/io/png.h"
#ifdef MAPPRIOR_HAVE_MODEL
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/omp_env.h"
#endif

namespace mapprior::cli {

namespace {

struct ReconArgs {
  std::string model = "assets/models/prior.safetensors";
  std::string data;
  std::string split = "val";
  int batch = 16;
  long max_windows = 0;  // 0 = every window of the split
  int examples = 0;      // windows in the ground-truth | reconstruction PNG
  std::string examples_png;
  bool json = false;
};

#ifdef MAPPRIOR_HAVE_MODEL
// Ground truth (left) beside reconstruction (right), one row per window, 8 px nodata gaps.
void write_examples(const std::vector<std::vector<std::uint8_t>>& gt,
                    const std::vector<std::vector<float>>& rec, int size, const fs::path& path) {
  const int gap = 8, n = static_cast<int>(gt.size());
  LayoutRaster r(2 * size + gap, n * size + (n - 1) * gap);
  r.valid().assign(r.plane_size(), 0);
  for (int k = 0; k < n; ++k) {
    const int y0 = k * (size + gap);
    for (int c = 0; c < kNumClasses; ++c)
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const std::size_t i = (static_cast<std::size_t>(c) * size + y) * size + x;
          r.at(c, y0 + y, x) = gt[k][i] ? 255 : 0;
          r.at(c, y0 + y, size + gap + x) = rec[k][i] >= 0.5f ? 255 : 0;
        }
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        r.valid()[static_cast<std::size_t>(y0 + y) * r.width() + x] = 1;
        r.valid()[static_cast<std::size_t>(y0 + y) * r.width() + size + gap + x] = 1;
      }
  }
  write_png(colorize(r), path);
}

int run_recon(const ReconArgs& a) {
  if (a.split != "val" && a.split != "train")
    throw InputError("--split must be val or train, not '" + a.split + "'");
  if (a.examples > 0 && a.examples_png.empty())
    throw InputError("--examples needs --examples-png PATH");
  torch::set_num_threads(thread_count());
  VQAutoencoder prior = load_prior(a.model);
  const PriorConfig& cfg = prior->config();
  WindowDataset ds(fs::path(a.data) / (a.split + ".mpw"));
  if (ds.classes() != cfg.in_channels || ds.height() != cfg.image_size ||
      ds.width() != cfg.image_size)
    throw InputError(ds.path().string() + ": windows are " + std::to_string(ds.classes()) + " x " +
                     std::to_string(ds.height()) + " x " + std::to_string(ds.width()) +
                     " but the model needs " + std::to_string(cfg.in_channels) + " x " +
                     std::to_string(cfg.image_size) + " x " + std::to_string(cfg.image_size));
  const long n = a.max_windows > 0 ? std::min<long>(a.max_windows, ds.size())
                                   : static_cast<long>(ds.size());
  const std::size_t vals = ds.values_per_window();
  const int size = cfg.image_size;

  IoUAccumulator iou(kNumClasses);
  LinearMmd mmd_lin(vals);
  RbfMmd mmd_rbf(kNumClasses, size, size);
  std::vector<double> counts(static_cast<std::size_t>(cfg.codebook_size), 0.0);
  std::vector<std::vector<std::uint8_t>> ex_gt;
  std::vector<std::vector<float>> ex_rec;
  // Examples: evenly spaced windows, so the picture is not cherry-picked.
  std::vector<long> ex_idx;
  for (int k = 0; k < a.examples; ++k) ex_idx.push_back(k * n / std::max(1, a.examples));

  Progress bar("reconstructing " + a.split, static_cast<std::uint64_t>(n), "windows");
  std::vector<std::uint8_t> gt(vals * a.batch);
  torch::NoGradGuard ng;
  for (long b0 = 0; b0 < n; b0 += a.batch) {
    const long nb = std::min<long>(a.batch, n - b0);
    auto x = torch::empty({nb, ds.classes(), size, size});
    for (long i = 0; i < nb; ++i) {
      ds.unpack(static_cast<std::uint64_t>(b0 + i), gt.data() + i * vals);
      ds.unpack(static_cast<std::uint64_t>(b0 + i), x.data_ptr<float>() + i * vals);
    }
    auto idx = prior->encode(x);
    auto p = prior->decode_indices(idx).sigmoid().contiguous();
    auto idx_flat = idx.reshape({-1}).contiguous();
    const auto* ip = idx_flat.data_ptr<int64_t>();
    for (long i = 0; i < idx_flat.numel(); ++i) counts[static_cast<std::size_t>(ip[i])] += 1;
    const float* pp = p.data_ptr<float>();
    for (long i = 0; i < nb; ++i) {
      const std::uint8_t* g = gt.data() + i * vals;
      const float* q = pp + i * vals;
      iou.add(q, g, size, size);
      mmd_lin.add_real(g);
      mmd_lin.add_generated(q);
      mmd_rbf.add_real(g);
      mmd_rbf.add_generated(q);
      if (std::find(ex_idx.begin(), ex_idx.end(), b0 + i) != ex_idx.end()) {
        ex_gt.emplace_back(g, g + vals);
        ex_rec.emplace_back(q, q + vals);
      }
    }
    bar.tick(static_cast<std::uint64_t>(nb));
  }
  bar.finish();

  double total = 0, used = 0, entropy = 0;
  for (double c : counts) total += c;
  for (double c : counts)
    if (c > 0) {
      used += 1;
      entropy -= (c / total) * std::log(c / total);
    }
  IoUResult r = iou.result();
  nlohmann::json out;
  out["model"] = a.model;
  out["split"] = a.split;
  out["windows"] = n;
  nlohmann::json per = nlohmann::json::object();
  for (int c = 0; c < kNumClasses; ++c)
    per[class_name(c)] = r.classes[c].present ? nlohmann::json(r.classes[c].iou) : nlohmann::json();
  out["iou"] = per;
  // The paper's threshold sweep and the predicted area at 0.5 against the ground truth's: a
  // ratio under 1 says the decoder draws the class thinner or rarer than it is.
  nlohmann::json sweep = nlohmann::json::object(), area = nlohmann::json::object();
  for (int c = 0; c < kNumClasses; ++c) {
    const ClassIoU& k = r.classes[c];
    if (!k.present) continue;
    nlohmann::json row = nlohmann::json::object();
    for (int t = 0; t < kNumIoUThresholds; ++t) {
      std::ostringstream key;
      key << std::fixed << std::setprecision(2) << iou_threshold(t);
      row[key.str()] = k.iou_at(t);
    }
    sweep[class_name(c)] = row;
    const double predicted = static_cast<double>(k.union_[kIoUThreshold050]) -
                             static_cast<double>(k.gt_pixels) +
                             static_cast<double>(k.intersection[kIoUThreshold050]);
    area[class_name(c)] = predicted / static_cast<double>(k.gt_pixels);
  }
  out["iou_sweep"] = sweep;
  out["area_ratio"] = area;
  out["miou"] = r.miou ? nlohmann::json(*r.miou) : nlohmann::json();
  out["codebook_usage"] = used / cfg.codebook_size;
  out["perplexity"] = std::exp(entropy);
  out["mmd_linear"] = mmd_lin.value();
  out["mmd_rbf"] = n >= 2 ? nlohmann::json(mmd_rbf.result().mmd2) : nlohmann::json();
  if (!ex_gt.empty()) {
    write_examples(ex_gt, ex_rec, size, a.examples_png);
    out["examples_png"] = a.examples_png;
  }
  if (a.json) {
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << std::fixed << std::setprecision(4) << a.model << " on " << ds.path().string()
              << " (" << n << " windows)\n";
    for (int c = 0; c < kNumClasses; ++c)
      std::cout << "  IoU " << std::left << std::setw(14) << class_name(c) << std::right
                << (r.classes[c].present ? std::to_string(r.classes[c].iou) : "n/a") << "\n";
    std::cout << "  mIoU              " << (r.miou ? std::to_string(*r.miou) : "n/a") << "\n"
              << "  codebook usage    " << used / cfg.codebook_size << "\n"
              << "  perplexity        " << std::exp(entropy) << "\n"
              << "  MMD linear        " << out["mmd_linear"].get<double>() << "\n"
              << "  MMD RBF           " << out["mmd_rbf"].dump() << "\n";
  }
  return 0;
}
#endif

}  // namespace

void register_eval_recon(CLI::App& eval, Registry& reg) {
  auto a = std::make_shared<ReconArgs>();
  auto* cmd = eval.add_subcommand(
      "recon",
      "Reconstruction quality of the map prior on a dataset split: per-class IoU at 0.5, mIoU, "
      "codebook usage and perplexity, linear and RBF MMD of reconstructions against ground truth");
  cmd->add_option("--model", a->model, "Prior weights (.safetensors)")->capture_default_str();
  cmd->add_option("--data", a->data, "Dataset directory with train.mpw and val.mpw")->required();
  cmd->add_option("--split", a->split, "val or train")
      ->capture_default_str()
      ->check(CLI::IsMember({"val", "train"}));
  cmd->add_option("--batch-size", a->batch, "Windows per forward pass")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-windows", a->max_windows, "Evaluate only the first N windows (0 = all)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--examples", a->examples,
                  "Write N evenly spaced windows, ground truth beside reconstruction, to "
                  "--examples-png")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--examples-png", a->examples_png, "PNG path for --examples");
  cmd->add_flag("--json", a->json, "Print a JSON object");
  reg.push_back({cmd, [a]() -> int {
#ifdef MAPPRIOR_HAVE_MODEL
                   reexec_with_passive_omp_wait();  // see omp_env.h
                   return run_recon(*a);
#else
                   throw ModelError("this mapprior was built without LibTorch; rebuild with it "
                                    "to evaluate the prior");
#endif
                 }});
}

}  // namespace mapprior::cli
