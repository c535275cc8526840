// Benchmark of the frontier-expansion sampler's stages: autoregressive sampling (ms per token,
// km/s) and overlapped tile decoding (km/s), along a curvy route, with the shipped prior and a
// transformer of the given config (random weights: speed does not depend on the values).
// LibTorch + model only. Sizes the sampler for the "30 km in 120 s on 2 cores" target.
//
//   mapprior_bench_sampler --prior assets/models/prior.safetensors [--config cfg.json]
//                          [--sampler S.safetensors] [--km 1] [--segment M] [--batch B]
//                          [--width M] [--threads 2] [--json]
#include <chrono>
#include <iostream>
#include <string>

#include <torch/torch.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/procedural_route.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/frontier_sampler.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/sampling.h"

using namespace mapprior;
using Clock = std::chrono::steady_clock;

namespace {
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

int main(int argc, char** argv) {
  reexec_with_passive_omp_wait();
  int threads = 2;
  double km = 1;
  bool json = false;
  std::string prior_path, config_path, sampler_path;
  FrontierOptions opt;
  opt.seed = 7;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--threads" && i + 1 < argc) threads = std::stoi(argv[++i]);
    else if (a == "--km" && i + 1 < argc) km = std::stod(argv[++i]);
    else if (a == "--prior" && i + 1 < argc) prior_path = argv[++i];
    else if (a == "--config" && i + 1 < argc) config_path = argv[++i];
    else if (a == "--sampler" && i + 1 < argc) sampler_path = argv[++i];
    else if (a == "--segment" && i + 1 < argc) opt.segment = std::stod(argv[++i]);
    else if (a == "--batch" && i + 1 < argc) opt.batch = std::stoi(argv[++i]);
    else if (a == "--width" && i + 1 < argc) opt.width = std::stod(argv[++i]);
    else if (a == "--json") json = true;
    else {
      std::cerr << "usage: mapprior_bench_sampler --prior P [--config FILE | --sampler S] [--km K] "
                   "[--segment M] [--batch B] [--width M] [--threads N] [--json]\n";
      return 2;
    }
  }
  try {
    if (prior_path.empty()) throw InputError("--prior: give the prior's .safetensors");
    torch::set_num_threads(threads);
    torch::manual_seed(1);
    VQAutoencoder prior = load_prior(prior_path);
    TokenTransformer gpt{nullptr};
    if (!sampler_path.empty()) {
      gpt = load_sampler(sampler_path);
    } else {
      TransformerConfig cfg;
      cfg.vocab_size = prior->config().codebook_size;
      cfg.window = prior->config().latent_size();
      if (!config_path.empty()) {
        auto j = nlohmann::json::parse(read_file(config_path));
        j["vocab_size"] = cfg.vocab_size;
        j["window"] = cfg.window;
        cfg = TransformerConfig::from_json(j);
      }
      gpt = TokenTransformer(cfg);
    }
    long params = 0;
    for (const auto& p : gpt->parameters()) params += p.numel();
    FrontierSampler fs(prior, gpt);
    Route route = curvy_route(km * 1000.0, CurvyRouteOptions{});
    TokenCanvas canvas;
    auto t = Clock::now();
    FrontierStats st = fs.sample(route, canvas, opt);
    const double sample_s = seconds_since(t);
    TokenStrip strip = strip_tokens(route, sampled_strip_width(opt.width, fs.token_size()),
                                    fs.token_size());
    long tiles = 0;
    t = Clock::now();
    fs.decode_tiles(canvas, strip, opt, [&](const DecodedTile&) { ++tiles; });
    const double decode_s = seconds_since(t);
    nlohmann::json r = {{"threads", threads},
                        {"km", km},
                        {"transformer", gpt->config().to_json()},
                        {"parameters", params},
                        {"width_m", opt.width},
                        {"segment_m", opt.segment},
                        {"lanes", st.lanes},
                        {"passes", st.passes},
                        {"windows", st.windows},
                        {"cleanup_windows", st.cleanup_windows},
                        {"tokens_sampled", st.sampled},
                        {"tokens_fed", st.fed},
                        {"sampling_s", sample_s},
                        {"ms_per_token", 1000.0 * sample_s / std::max(1L, st.sampled)},
                        {"sampling_km_per_s", km / sample_s},
                        {"tiles", tiles},
                        {"decoding_s", decode_s},
                        {"decoding_km_per_s", km / decode_s},
                        {"projected_30km_s", 30.0 / km * (sample_s + decode_s)}};
    if (json) {
      std::cout << r.dump(2) << "\n";
    } else {
      for (auto it = r.begin(); it != r.end(); ++it)
        if (it.key() != "transformer") std::cout << it.key() << ": " << it.value() << "\n";
    }
    return 0;
  } catch (const Error& e) {
    std::cerr << e.what() << "\n";
    return e.exit_code();
  }
}
