#include "mapprior/refine/refine_eval.h"

#include <chrono>
#include <cmath>

#include <torch/torch.h>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/perception.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/refine/refine_images.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/refine.h"

namespace mapprior {

void RefineEvalOptions::check() const {
  auto fail = [](const std::string& m) { throw InputError(m); };
  if (data.empty()) fail("--data: give the dataset directory (with val.mpw)");
  if (prior.empty()) fail("--prior: give the prior's .safetensors");
  PerceptionParams::preset(preset);  // throws for an unknown preset
  if (windows < 2) fail("--windows must be >= 2 (MMD needs two windows per set)");
  if (samples < 1 || samples > 256) fail("--samples must be in 1..256");
  if (!(top_p > 0 && top_p <= 1)) fail("--top-p must be in (0, 1]");
  if (!(temperature > 0)) fail("--temperature must be > 0");
  if (!std::isfinite(guide_weight) || guide_weight < 0 || guide_weight > 100)
    fail("--guide-weight must be in 0..100");
  for (const auto& m : models)
    for (const auto& path : {m.path, m.guide})
      if (!path.empty() && !fs::exists(path))
        throw ModelError(path.string() + ": the " + m.name + " model does not exist");
}

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::vector<std::uint8_t> binarise(const float* p, std::size_t plane, int classes,
                                   const std::vector<double>& thr) {
  std::vector<std::uint8_t> out(plane * classes);
  for (int c = 0; c < classes; ++c)
    for (std::size_t i = 0; i < plane; ++i)
      out[c * plane + i] = p[c * plane + i] >= thr[static_cast<std::size_t>(c)] ? 1 : 0;
  return out;
}

// One figure row: y', ground truth, three samples, uncertainty (largest per-class standard
// deviation, black to yellow), error of the mean at 0.5 (white: a class wrong; magenta: drivable
// missed; blue: drivable added).
void figure_row(RgbImage& fig, int row, int S, const float* noisy, const std::uint8_t* gt,
                const torch::Tensor& samples, const float* mean, const float* var) {
  const std::size_t plane = static_cast<std::size_t>(S) * S;
  std::vector<float> g(plane * kNumClasses);
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = gt[i] ? 1.f : 0.f;
  std::vector<RgbImage> tiles{colorize(probability_raster(noisy, S, S)), colorize(probability_raster(g.data(), S, S))};
  for (long k = 0; k < 3; ++k) {
    auto s = samples[std::min<long>(k, samples.size(0) - 1)].contiguous();
    tiles.push_back(colorize(probability_raster(s.data_ptr<float>(), S, S)));
  }
  RgbImage err = tiles[0];
  for (std::size_t i = 0; i < plane; ++i) {
    int wrong = 0;
    for (int c = 0; c < kNumClasses; ++c) wrong += (mean[c * plane + i] >= 0.5f) != (gt[c * plane + i] != 0);
    std::uint8_t* e = err.rgb.data() + i * 3;
    const bool dm = gt[i] && mean[i] < 0.5f, da = !gt[i] && mean[i] >= 0.5f;
    e[0] = dm ? 230 : da ? 40 : wrong ? 255 : 30;
    e[1] = dm || da ? 40 : wrong ? 255 : 30;
    e[2] = dm || da ? 230 : wrong ? 255 : 30;
  }
  tiles.push_back(uncertainty_image(var, S, S));
  tiles.push_back(err);
  const int gap = 4;
  for (std::size_t t = 0; t < tiles.size(); ++t)
    for (int r = 0; r < S; ++r)
      std::copy_n(tiles[t].rgb.data() + static_cast<std::size_t>(r) * S * 3, S * 3,
                  fig.px(row * (S + gap) + r, static_cast<int>(t) * (S + gap)));
}

}  // namespace

RefineEvalResult evaluate_refine(const RefineEvalOptions& opt) {
  opt.check();
  VQAutoencoder prior = load_prior(opt.prior);
  const auto& pc = prior->config();
  WindowDataset val(opt.data / "val.mpw");
  val.require(pc.in_channels, pc.image_size, "the prior " + opt.prior.string(),
              "use the dataset the prior was trained on");
  const int S = pc.image_size, C = pc.in_channels;
  const std::size_t plane = static_cast<std::size_t>(S) * S, wsize = plane * C;
  const int n = std::min<int>(opt.windows, static_cast<int>(val.size()));
  const PerceptionParams pp = PerceptionParams::preset(opt.preset);

  RefineEvalResult res;
  res.preset = pp.name;
  res.windows = n;
  res.threads = opt.threads > 0 ? opt.threads : thread_count();

  // Ground truth and simulated perception of every window.
  std::vector<std::uint8_t> gt(wsize * n);
  std::vector<float> noisy(wsize * n), buf(wsize);
  double perceive_s = 0;
  for (int i = 0; i < n; ++i) {
    val.unpack(static_cast<std::uint64_t>(static_cast<long>(i) * static_cast<long>(val.size()) / n), buf.data());
    for (std::size_t k = 0; k < wsize; ++k) gt[i * wsize + k] = buf[k] > 0.5f ? 1 : 0;
    const auto t0 = Clock::now();
    Perception y = simulate_perception(&gt[i * wsize], S, S, pp, opt.seed * 1000003ull + i);
    perceive_s += since(t0);
    std::copy(y.prob.begin(), y.prob.end(), noisy.begin() + static_cast<long>(i * wsize));
  }

  // Baseline: the perception itself, each class at its best threshold.
  {
    RefineEvalRow row;
    row.name = "baseline";
    row.model = "simulated " + pp.name + " perception";
    row.best_threshold = true;
    IoUAccumulator iou(C);
    EceAccumulator ece(C);
    for (int i = 0; i < n; ++i) {
      iou.add(&noisy[i * wsize], &gt[i * wsize], S, S);
      ece.add(&noisy[i * wsize], &gt[i * wsize], S, S);
    }
    row.iou = iou.result();
    row.ece = ece.result();
    for (const auto& c : row.iou.classes) row.thresholds.push_back(c.present ? c.best_threshold : 0.5);
    LinearMmd mmd(wsize);
    for (int i = 0; i < n; ++i) {
      mmd.add_real(&gt[i * wsize]);
      mmd.add_generated(binarise(&noisy[i * wsize], plane, C, row.thresholds).data());
    }
    row.mmd_linear = mmd.value();
    row.fps = n / std::max(1e-9, perceive_s);
    res.rows.push_back(std::move(row));
  }

  const auto range = refine_range(S, 0, 0, S / 2.0, S / 2.0);
  for (const auto& m : opt.models) {
    const std::string& name = m.name;
    Refiner refiner(prior, load_sampler(m.path));
    RefineEvalRow row;
    row.name = name;
    row.model = m.path.filename().string();
    if (!m.guide.empty()) {
      refiner.set_guide(load_sampler(m.guide));
      row.model += " + " + m.guide.filename().string() + " (guide weight " +
                   std::to_string(opt.guide_weight).substr(0, 4) + ")";
    }
    row.thresholds.assign(C, 0.5);
    row.samples = refiner.one_step() ? 1 : opt.samples;
    IoUAccumulator iou(C);
    EceAccumulator ece(C);
    LinearMmd mmd(wsize);
    AurocAccumulator auroc(0, 0.25);  // the variance of values in [0, 1] is at most 1/4
    RefineOptions ro;
    ro.samples = row.samples;
    ro.sampling.top_p = opt.top_p;
    ro.sampling.temperature = opt.temperature;
    ro.guide_weight = opt.guide_weight;
    double seconds = 0;
    Progress bar("eval refine " + name, static_cast<std::uint64_t>(n), "windows");
    std::vector<float> mean(wsize), var(wsize);
    const bool draw = !opt.figure.empty() && &m == &opt.models.front();
    const int fig_rows = std::min(opt.figure_windows, n);
    RgbImage fig;
    if (draw) {
      fig.width = 7 * (S + 4) - 4;
      fig.height = fig_rows * (S + 4) - 4;
      fig.rgb.assign(static_cast<std::size_t>(fig.width) * fig.height * 3, 255);
    }
    for (int i = 0; i < n; ++i) {
      ro.seed = opt.seed * 7919ull + static_cast<std::uint64_t>(i);
      auto x = torch::from_blob(&noisy[i * wsize], {1, C, S, S}, torch::kFloat);
      const auto t0 = Clock::now();
      auto samples = refiner.refine(x, range, ro).samples[0];  // [K, C, S, S]
      auto m = samples.mean(0).contiguous();
      auto v = samples.var(0, /*unbiased=*/false).contiguous();
      seconds += since(t0);
      std::copy_n(m.data_ptr<float>(), wsize, mean.begin());
      std::copy_n(v.data_ptr<float>(), wsize, var.begin());
      const std::uint8_t* g = &gt[i * wsize];
      iou.add(mean.data(), g, S, S);
      ece.add(mean.data(), g, S, S);
      mmd.add_real(g);
      mmd.add_generated(mean.data());
      for (std::size_t k = 0; k < wsize; ++k) auroc.add(var[k], (mean[k] >= 0.5f) != (g[k] != 0));
      if (draw && fig_rows > 0 && i % std::max(1, n / fig_rows) == 0 && i / std::max(1, n / fig_rows) < fig_rows)
        figure_row(fig, i / std::max(1, n / fig_rows), S, &noisy[i * wsize], g, samples, mean.data(), var.data());
      bar.tick();
    }
    bar.finish();
    if (draw) write_png(fig, opt.figure);
    row.iou = iou.result();
    row.ece = ece.result();
    row.mmd_linear = mmd.value();
    row.auroc = auroc.value();
    row.fps = n / std::max(1e-9, seconds);
    res.rows.push_back(std::move(row));
  }
  return res;
}

nlohmann::json to_json(const RefineEvalResult& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : r.rows) {
    nlohmann::json iou = nlohmann::json::object();
    for (std::size_t c = 0; c < row.iou.classes.size(); ++c) {
      const auto& k = row.iou.classes[c];
      iou[class_name(static_cast<int>(c))] =
          k.present ? nlohmann::json(row.best_threshold ? k.best_iou : k.iou) : nlohmann::json("n/a");
    }
    const auto miou = row.best_threshold ? row.iou.miou_best : row.iou.miou;
    nlohmann::json j{{"name", row.name},
                     {"model", row.model},
                     {"iou", iou},
                     {"miou", miou ? nlohmann::json(*miou) : nlohmann::json(nullptr)},
                     {"threshold", row.best_threshold ? "best per class" : "0.5"},
                     {"thresholds", row.thresholds},
                     {"mmd_linear", row.mmd_linear},
                     {"ece", row.ece.ece ? nlohmann::json(*row.ece.ece) : nlohmann::json(nullptr)},
                     {"fps", row.fps},
                     {"samples", row.samples}};
    if (row.auroc) j["uncertainty_auroc"] = *row.auroc;
    rows.push_back(j);
  }
  return {{"preset", r.preset}, {"windows", r.windows}, {"threads", r.threads}, {"rows", rows}};
}

}  // namespace mapprior
