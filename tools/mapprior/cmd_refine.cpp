// mapprior perceive --preset lidar --in GT.tif --out NOISY.tif [--seed S]
// mapprior refine --input NOISY.tif|NOISY.npy [--samples 15] [--top-p 0.9] [--one-step] --out DIR
// mapprior eval refine --preset lidar --data D [--model NAME=PATH ...] [--json]
// Simulated perception (core/perception.h), refinement of any-size BEV frames
// (model/refine.h: refine_map) and the paper's table (refine/refine_eval.h).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include <unistd.h>

#include "commands.h"
#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/perception.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/version.h"
#include "mapprior/io/bev_input.h"
#include "mapprior/io/geotiff.h"
#include "mapprior/io/png.h"
#ifdef MAPPRIOR_HAVE_MODEL
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/refine.h"
#include "mapprior/refine/refine_eval.h"
#include "mapprior/refine/refine_images.h"
#endif

namespace mapprior::cli {

namespace {

const fs::path kModels = fs::path(MAPPRIOR_ASSETS_DIR) / "models";

// Output files go to DIR/.partial-PID first and are moved into DIR only when all are written,
// so a failure or Ctrl-C leaves DIR as it was.
class StagedDir {
 public:
  explicit StagedDir(const fs::path& dir) : dir_(dir) {
    ensure_writable_dir(dir);
    tmp_ = dir / (".partial-" + std::to_string(::getpid()));
    fs::remove_all(tmp_);
    fs::create_directories(tmp_);
  }
  ~StagedDir() {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
  fs::path path(const std::string& name) const { return tmp_ / name; }
  void commit() {
    for (const auto& e : fs::directory_iterator(tmp_)) {
      std::error_code ec;
      fs::rename(e.path(), dir_ / e.path().filename(), ec);
      if (ec) throw OutputError((dir_ / e.path().filename()).string() + ": cannot move into place (" + ec.message() + ")");
    }
  }

 private:
  fs::path dir_, tmp_;
};

void register_perceive(CLI::App& app, Registry& reg) {
  auto* cmd = app.add_subcommand(
      "perceive",
      "Simulate BEV perception of a ground-truth layout (DESIGN §5): range-dependent blur and "
      "confidence, occlusion shadows, broken paint, jitter, false positives. Writes y' as a 6-band "
      "Float32 GeoTIFF (the input of `mapprior refine`) and the visibility beside it. The ego is "
      "the raster's centre. Deterministic for a seed; use it for augmentation too.");
  struct Args {
    std::string preset = "lidar", in, out;
    std::uint64_t seed = 1;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--preset", a->preset, "camera (range smear, fair paint), lidar (sharp near, "
                                         "poor paint, sparse far) or fused")
      ->check(CLI::IsMember(PerceptionParams::preset_names()));
  cmd->add_option("--in", a->in, "Ground-truth layout GeoTIFF (6 bands; from render or generate)")
      ->required();
  cmd->add_option("--out", a->out, "Output y' GeoTIFF (6 bands Float32 in [0, 1]); "
                                   "OUT_visibility.tif is written beside it")
      ->required();
  cmd->add_option("--seed", a->seed, "Seed of the simulated failures");
  reg.push_back({cmd, [a] {
    require_input_file(a->in, "ground-truth GeoTIFF");
    if (same_file(a->in, a->out)) throw InputError("--out would overwrite --in; choose another name");
    const LayoutRaster gt = read_geotiff(a->in);
    std::vector<std::uint8_t> bin(gt.data().size());
    for (std::size_t i = 0; i < bin.size(); ++i) bin[i] = gt.data()[i] >= 128 ? 1 : 0;
    const Perception y = simulate_perception(bin.data(), gt.height(), gt.width(),
                                             PerceptionParams::preset(a->preset), a->seed, -1, -1,
                                             gt.geo.resolution);
    const fs::path out(a->out);
    const fs::path vis = out.parent_path() / (out.stem().string() + "_visibility.tif");
    if (!out.parent_path().empty()) ensure_writable_dir(out.parent_path());
    write_probability_tif(vis, y.visibility.data(), 1, gt.width(), gt.height(), gt.geo, {"visibility"});
    write_probability_tif(out, y.prob.data(), kNumClasses, gt.width(), gt.height(), gt.geo,
                          class_band_names());
    log::info() << "wrote " << out.string() << " (" << a->preset << " perception, seed " << a->seed
                << ") and " << vis.string();
    return 0;
  }});
}

#ifdef MAPPRIOR_HAVE_MODEL
void register_refine_cmd(CLI::App& app, Registry& reg) {
  auto* cmd = app.add_subcommand(
      "refine",
      "Refine a noisy BEV layout y' with the map prior: K realistic samples, their mean "
      "(probabilities) and per-pixel variance (uncertainty). Inputs of any size are tiled into "
      "overlapping 96 m windows and stitched. Input: a 6-band float GeoTIFF in [0, 1] or an .npy "
      "float32 [6, H, W] (classes: drivable, ped_crossing, walkway, stop_line, carpark, divider), "
      "with the ego at the frame's centre.");
  struct Args {
    std::string input, out, prior = (kModels / "prior.safetensors").string(), model, preset = "lidar";
    std::string guide = "auto";
    bool one_step = false, png = true;
    RefineMapOptions map;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--input", a->input, "NOISY.tif or NOISY.npy")->required();
  cmd->add_option("--out", a->out, "Output directory: sample_KK.tif, mean.tif, uncertainty.tif, PNGs")
      ->required();
  cmd->add_option("--samples", a->map.refine.samples, "K samples (autoregressive model)")
      ->check(CLI::Range(1, 256));
  cmd->add_option("--top-p", a->map.refine.sampling.top_p, "Nucleus sampling mass")
      ->check(CLI::Range(0.01, 1.0));
  cmd->add_option("--temperature", a->map.refine.sampling.temperature, "Sampling temperature");
  cmd->add_option("--seed", a->map.refine.seed, "Sampling seed (same seed, same samples)");
  cmd->add_flag("--one-step", a->one_step, "The fast one-step model: one sample from one pass");
  cmd->add_option("--preset", a->preset,
                  "Which shipped model: the one trained on this perception preset")
      ->check(CLI::IsMember({"camera", "lidar"}));
  cmd->add_option("--model", a->model, "A refine sampler .safetensors (overrides --preset/--one-step)");
  cmd->add_option("--guide", a->guide,
                  "A one-step refine model that guides the autoregressive sampling: each token "
                  "is drawn from the product of the two models' probabilities (see "
                  "--guide-weight). auto = the preset's shipped one-step model, unless --model "
                  "is given; none = unguided");
  cmd->add_option("--guide-weight", a->map.refine.guide_weight,
                  "Weight of the guide's log-probabilities (0 = unguided)");
  cmd->add_option("--prior", a->prior, "The prior the model was trained with");
  cmd->add_option("--overlap", a->map.overlap, "Pixels shared by neighbouring tiles");
  cmd->add_option("--ego-col", a->map.ego_col, "Ego column in pixels (default: centre)");
  cmd->add_option("--ego-row", a->map.ego_row, "Ego row in pixels (default: centre)");
  cmd->add_flag("!--no-png", a->png, "Skip the PNG renderings");
  reg.push_back({cmd, [a] {
    reexec_with_passive_omp_wait();
    const fs::path in(a->input);
    require_input_file(in, "BEV input");
    if (same_file(in, fs::path(a->out))) throw InputError("--out is the input file; give a directory");
    const BevProbabilities y = read_bev_input(in);
    fs::path model = a->model;
    if (model.empty())
      model = kModels / ("sampler-refine-" + a->preset + (a->one_step ? "-1step" : "") + ".safetensors");
    if (!fs::exists(model))
      throw ModelError(model.string() + ": no such refine model; train one with `mapprior train "
                       "sampler --mode refine --preset " + a->preset +
                       (a->one_step ? " --one-step" : "") + "` or pass --model");
    if (!fs::exists(a->prior)) throw ModelError(a->prior + ": the prior's weights do not exist");
    Refiner refiner(load_prior(a->prior), load_sampler(model));
    fs::path guide = a->guide == "auto" || a->guide == "none" ? fs::path() : fs::path(a->guide);
    if (a->guide == "auto" && a->model.empty() && !a->one_step &&
        fs::exists(kModels / ("sampler-refine-" + a->preset + "-1step.safetensors")))
      guide = kModels / ("sampler-refine-" + a->preset + "-1step.safetensors");
    if (!guide.empty() && !refiner.one_step() && a->map.refine.guide_weight > 0) {
      if (!fs::exists(guide))
        throw ModelError(guide.string() + ": the guide model does not exist; pass --guide "
                         "PATH or --guide none");
      refiner.set_guide(load_sampler(guide));
    }
    StagedDir out(a->out);
    const auto t0 = std::chrono::steady_clock::now();
    std::unique_ptr<Progress> bar;
    RefineMapResult r = refine_map(refiner, y.data.data(), y.height, y.width, a->map,
                                   [&](int done, int total) {
                                     if (!bar) bar = std::make_unique<Progress>("refining", total, "tiles");
                                     bar->set(static_cast<std::uint64_t>(done));
                                   });
    if (bar) bar->finish();
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::size_t plane = static_cast<std::size_t>(r.width) * r.height;
    const auto names = class_band_names();
    for (int k = 0; k < r.samples; ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "sample_%02d", k);
      const float* s = r.sample.data() + static_cast<std::size_t>(k) * kNumClasses * plane;
      write_probability_tif(out.path(std::string(name) + ".tif"), s, kNumClasses, r.width, r.height, y.geo, names);
      if (a->png) write_png(colorize(probability_raster(s, r.width, r.height, y.geo)), out.path(std::string(name) + ".png"));
    }
    write_probability_tif(out.path("mean.tif"), r.mean.data(), kNumClasses, r.width, r.height, y.geo, names);
    write_probability_tif(out.path("uncertainty.tif"), r.variance.data(), kNumClasses, r.width, r.height, y.geo, names);
    if (a->png) {
      write_png(colorize(probability_raster(y.data.data(), r.width, r.height, y.geo)), out.path("input.png"));
      write_png(colorize(probability_raster(r.mean.data(), r.width, r.height, y.geo)), out.path("mean.png"));
      write_png(uncertainty_image(r.variance.data(), r.width, r.height), out.path("uncertainty.png"));
    }
    nlohmann::json run{{"input", fs::absolute(in).string()},
                       {"model", fs::absolute(model).string()},
                       {"prior", fs::absolute(a->prior).string()},
                       {"guide", refiner.guided() ? fs::absolute(guide).string() : ""},
                       {"guide_weight", refiner.guided() ? a->map.refine.guide_weight : 0.f},
                       {"width", r.width}, {"height", r.height}, {"tiles", r.tiles},
                       {"samples", r.samples}, {"top_p", a->map.refine.sampling.top_p},
                       {"temperature", a->map.refine.sampling.temperature},
                       {"seed", a->map.refine.seed}, {"one_step", refiner.one_step()},
                       {"seconds", secs}};
    write_file_atomic(out.path("run.json"), run.dump(2) + "\n");
    out.commit();
    log::info() << "refined " << r.width << " x " << r.height << " px (" << r.tiles << " tiles, "
                << r.samples << " samples) in " << secs << " s -> " << a->out;
    return 0;
  }});
}

void print_refine_table(const RefineEvalResult& r) {
  std::printf("eval refine: %s preset, %d val windows, %d threads\n\n", r.preset.c_str(), r.windows, r.threads);
  std::printf("%-16s", "row");
  for (int c = 0; c < kNumClasses; ++c) std::printf(" %12.12s", class_name(c).c_str());
  std::printf(" %7s %9s %7s %7s %7s\n", "mIoU", "MMD", "ECE", "AUROC", "FPS");
  for (const auto& row : r.rows) {
    std::printf("%-16s", row.name.c_str());
    for (const auto& c : row.iou.classes) {
      if (!c.present) std::printf(" %12s", "n/a");
      else std::printf(" %12.4f", row.best_threshold ? c.best_iou : c.iou);
    }
    const auto miou = row.best_threshold ? row.iou.miou_best : row.iou.miou;
    std::printf(" %7.4f %9.3f %7.4f", miou.value_or(NAN), row.mmd_linear, row.ece.ece.value_or(NAN));
    if (row.auroc) std::printf(" %7.3f", *row.auroc);
    else std::printf(" %7s", "-");
    std::printf(" %7.2f\n", row.fps);
  }
}

void register_eval_refine_cmd(CLI::App& eval, Registry& reg) {
  auto* cmd = eval.add_subcommand(
      "refine",
      "The paper's refine table on held-out val windows: the simulated perception at its best "
      "threshold (baseline) against refine models, with per-class IoU, mIoU, linear MMD, ECE, "
      "uncertainty AUROC and frames/s.");
  struct Args {
    RefineEvalOptions o;
    std::string data, prior = (kModels / "prior.safetensors").string();
    std::vector<std::string> models;
    bool json = false;
    std::string json_out;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--preset", a->o.preset, "Perception preset")
      ->check(CLI::IsMember(PerceptionParams::preset_names()));
  cmd->add_option("--data", a->data, "Dataset directory with val.mpw")->required();
  cmd->add_option("--prior", a->prior, "The prior's .safetensors");
  cmd->add_option("--model", a->models,
                  "NAME=PATH rows (repeatable), or NAME=AR+GUIDE for an autoregressive model "
                  "guided by a one-step one; default, of the preset's shipped models that exist: "
                  "mapprior (autoregressive guided by one-step, as `refine` runs it), "
                  "mapprior-unguided and mapprior-1step");
  cmd->add_option("--guide-weight", a->o.guide_weight,
                  "Weight of the guide's log-probabilities in guided rows (0 = unguided)");
  cmd->add_option("--windows", a->o.windows, "Val windows, evenly spaced");
  cmd->add_option("--samples", a->o.samples, "K for autoregressive models");
  cmd->add_option("--top-p", a->o.top_p, "Nucleus sampling mass");
  cmd->add_option("--temperature", a->o.temperature, "Sampling temperature");
  cmd->add_option("--seed", a->o.seed, "Perception and sampling seed");
  cmd->add_flag("--json", a->json, "Print JSON instead of the table");
  std::shared_ptr<std::string> figure = std::make_shared<std::string>();
  cmd->add_option("--figure", *figure, "Write a PNG: per window y', ground truth, 3 samples, "
                                       "uncertainty and error of the first model");
  cmd->add_option("--json-out", a->json_out, "Also write the JSON to this file");
  reg.push_back({cmd, [a, figure] {
    reexec_with_passive_omp_wait();
    a->o.figure = *figure;
    a->o.data = a->data;
    a->o.prior = a->prior;
    for (const auto& m : a->models) {
      const auto eq = m.find('=');
      if (eq == std::string::npos || eq == 0)
        throw InputError("--model " + m + ": give NAME=PATH, for example mapprior=sampler.safetensors");
      RefineEvalModel row{m.substr(0, eq), m.substr(eq + 1), {}};
      const std::string path = row.path.string();
      const auto plus = path.rfind('+');
      if (plus != std::string::npos && !fs::exists(row.path)) {
        row.path = path.substr(0, plus);
        row.guide = path.substr(plus + 1);
      }
      a->o.models.push_back(std::move(row));
    }
    if (a->models.empty()) {
      const fs::path ar = kModels / ("sampler-refine-" + a->o.preset + ".safetensors");
      const fs::path one = kModels / ("sampler-refine-" + a->o.preset + "-1step.safetensors");
      if (fs::exists(ar) && fs::exists(one)) a->o.models.push_back({"mapprior", ar, one});
      if (fs::exists(ar)) a->o.models.push_back({fs::exists(one) ? "mapprior-unguided" : "mapprior", ar, {}});
      if (fs::exists(one)) a->o.models.push_back({"mapprior-1step", one, {}});
    }
    RefineEvalResult r = evaluate_refine(a->o);
    const auto j = to_json(r);
    if (!a->json_out.empty()) write_file_atomic(a->json_out, j.dump(2) + "\n");
    if (a->json) std::cout << j.dump(2) << std::endl;
    else print_refine_table(r);
    return 0;
  }});
}
#endif

}  // namespace

void register_refine(CLI::App& app, Registry& reg) {
  register_perceive(app, reg);
#ifdef MAPPRIOR_HAVE_MODEL
  register_refine_cmd(app, reg);
#endif
}

void register_eval_refine(CLI::App& eval, Registry& reg) {
#ifdef MAPPRIOR_HAVE_MODEL
  register_eval_refine_cmd(eval, reg);
#else
  (void)eval, (void)reg;
#endif
}

}  // namespace mapprior::cli
