// Benchmark of refine on 192 x 192 frames (issue 6's speed targets): frames per second of the
// one-step model, of the autoregressive model with K samples, and of the autoregressive model
// guided by the one-step one (what `refine` runs by default), and of their stages (condition
// encoding, decoding), in the same run. The input is the lidar perception of a
// synthetic crossroads, so the numbers do not depend on a dataset. LibTorch + model only.
//
//   mapprior_bench_refine --prior assets/models/prior.safetensors
//       --ar assets/models/sampler-refine-lidar.safetensors
//       --one-step assets/models/sampler-refine-lidar-1step.safetensors
//       [--samples 15] [--frames 5] [--threads 2] [--json]
#include <chrono>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "mapprior/core/perception.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/refine.h"

using namespace mapprior;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

torch::Tensor crossroads_perception(int S) {
  std::vector<std::uint8_t> g(kNumClasses * S * S, 0);
  for (int r = 0; r < S; ++r)
    for (int c = 0; c < S; ++c) {
      const bool road = std::abs(r - S / 2) < 18 || std::abs(c - S / 2) < 18;
      const bool walk = !road && (std::abs(r - S / 2) < 24 || std::abs(c - S / 2) < 24);
      g[static_cast<std::size_t>(r) * S + c] = road;
      g[2 * static_cast<std::size_t>(S) * S + static_cast<std::size_t>(r) * S + c] = walk;
    }
  Perception p = simulate_perception(g.data(), S, S, PerceptionParams::preset("lidar"), 1);
  return torch::from_blob(p.prob.data(), {1, kNumClasses, S, S}, torch::kFloat).clone();
}

}  // namespace

int main(int argc, char** argv) {
  reexec_with_passive_omp_wait();
  std::string prior_path, ar_path, one_path;
  int samples = 15, frames = 5, threads = 2;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--prior" && i + 1 < argc) prior_path = argv[++i];
    else if (a == "--ar" && i + 1 < argc) ar_path = argv[++i];
    else if (a == "--one-step" && i + 1 < argc) one_path = argv[++i];
    else if (a == "--samples" && i + 1 < argc) samples = std::stoi(argv[++i]);
    else if (a == "--frames" && i + 1 < argc) frames = std::stoi(argv[++i]);
    else if (a == "--threads" && i + 1 < argc) threads = std::stoi(argv[++i]);
    else if (a == "--json") json = true;
    else {
      std::cerr << "usage: mapprior_bench_refine --prior P [--ar S] [--one-step S] [--samples K] "
                   "[--frames N] [--threads T] [--json]\n";
      return 2;
    }
  }
  if (prior_path.empty() || (ar_path.empty() && one_path.empty())) {
    std::cerr << "give --prior and at least one of --ar, --one-step\n";
    return 2;
  }
  torch::set_num_threads(threads);
  torch::NoGradGuard ng;
  VQAutoencoder prior = load_prior(prior_path);
  const int S = prior->config().image_size;
  auto x = crossroads_perception(S);
  auto range = refine_range(S, 0, 0, S / 2.0, S / 2.0);

  nlohmann::json out{{"threads", threads}, {"frames", frames}, {"frame_px", S}};
  // Stages: the encoder (condition tokens) and the decoder of one window.
  {
    prior->eval();
    auto t0 = Clock::now();
    for (int f = 0; f < frames; ++f) prior->encode((x >= 0.5).to(torch::kFloat));
    out["encode_ms"] = since(t0) / frames * 1000;
    auto idx = prior->encode((x >= 0.5).to(torch::kFloat));
    t0 = Clock::now();
    for (int f = 0; f < frames; ++f) prior->decode_indices(idx);
    out["decode_ms_per_window"] = since(t0) / frames * 1000;
  }
  const std::string guided = !ar_path.empty() && !one_path.empty() ? ar_path : std::string();
  for (const auto& [name, path] : {std::pair<std::string, std::string>{"one_step", one_path},
                                   {"autoregressive", ar_path}, {"guided", guided}}) {
    if (path.empty()) continue;
    Refiner r(prior, load_sampler(path));
    if (name == "guided") r.set_guide(load_sampler(one_path));
    RefineOptions ro;
    ro.samples = samples;
    r.refine(x, range, ro);  // warm-up
    auto t0 = Clock::now();
    for (int f = 0; f < frames; ++f) {
      ro.seed = static_cast<std::uint64_t>(f + 1);
      r.refine(x, range, ro);
    }
    const double s = since(t0) / frames;
    out[name] = {{"samples", r.one_step() ? 1 : samples}, {"seconds_per_frame", s}, {"fps", 1.0 / s}};
  }
  if (out.contains("one_step") && out.contains("autoregressive"))
    out["one_step_speedup"] = out["autoregressive"]["seconds_per_frame"].get<double>() /
                              out["one_step"]["seconds_per_frame"].get<double>();
  if (json) {
    std::cout << out.dump(2) << std::endl;
  } else {
    std::cout << "refine on " << S << " x " << S << " frames, " << threads << " threads, " << frames << " frames\n";
    std::cout << "  encode (condition) " << out["encode_ms"].get<double>() << " ms, decode "
              << out["decode_ms_per_window"].get<double>() << " ms per window\n";
    for (const char* k : {"one_step", "autoregressive", "guided"})
      if (out.contains(k))
        std::cout << "  " << k << " (K = " << out[k]["samples"] << "): " << out[k]["fps"].get<double>()
                  << " FPS\n";
  }
  return 0;
}
