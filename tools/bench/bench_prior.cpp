// Benchmark of the map prior: encode + decode windows/s (batch 1 and 16) and training samples/s
// (without and with the GAN loss), on synthetic 192 x 192 layouts. LibTorch + model only.
//
//   mapprior_bench_prior [--threads 2] [--config cfg.json] [--seconds 10] [--json]
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <string>

#include <torch/torch.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/model/discriminator.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/vq_autoencoder.h"

using namespace mapprior;
using Clock = std::chrono::steady_clock;

namespace {
// Road-like synthetic layouts: crossing bands of drivable with dividers, walkways beside them.
torch::Tensor synthetic(long n, int size, torch::Generator& gen) {
  auto x = torch::zeros({n, kNumClasses, size, size});
  auto r = torch::randint(0, size, {n, 4}, gen, torch::kLong);
  auto a = x.accessor<float, 4>();
  auto ra = r.accessor<long, 2>();
  for (long b = 0; b < n; ++b) {
    const long cy = ra[b][0], cx = ra[b][1], w = 8 + ra[b][2] % 16;
    for (int y = 0; y < size; ++y)
      for (int xx = 0; xx < size; ++xx) {
        const long dy = std::abs(y - cy), dx = std::abs(xx - cx);
        if (dy < w || dx < w) a[b][0][y][xx] = 1;
        if ((dy >= w && dy < w + 4) || (dx >= w && dx < w + 4)) a[b][2][y][xx] = 1;
        if (dy < 1 || dx < 1) a[b][5][y][xx] = 1;
      }
  }
  return x;
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

int main(int argc, char** argv) {
  reexec_with_passive_omp_wait();  // see omp_env.h; export OMP_WAIT_POLICY=ACTIVE to compare
  int threads = 2;
  double budget = 10;
  bool json = false;
  std::string config_path;
  int train_batch = 8;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--threads" && i + 1 < argc) threads = std::stoi(argv[++i]);
    else if (a == "--seconds" && i + 1 < argc) budget = std::stod(argv[++i]);
    else if (a == "--config" && i + 1 < argc) config_path = argv[++i];
    else if (a == "--train-batch" && i + 1 < argc) train_batch = std::stoi(argv[++i]);
    else if (a == "--json") json = true;
    else {
      std::cerr << "usage: mapprior_bench_prior [--threads N] [--config FILE] [--seconds S] "
                   "[--train-batch B] [--json]\n";
      return 2;
    }
  }
  try {
    torch::set_num_threads(threads);
    PriorConfig cfg;
    if (!config_path.empty())
      cfg = PriorConfig::from_json(nlohmann::json::parse(read_file(config_path)));
    cfg.check();
    torch::manual_seed(1);
    at::Generator gen = at::detail::createCPUGenerator(1);
    VQAutoencoder prior(cfg);
    PatchDiscriminator disc(cfg);
    if (!std::getenv("MAPPRIOR_NCHW")) {
      use_channels_last(*prior);
      use_channels_last(*disc);
    }
    long params = 0;
    for (const auto& p : prior->parameters()) params += p.numel();
    nlohmann::json result = {{"threads", threads},
                             {"config", cfg.to_json()},
                             {"parameters", params},
                             {"window", cfg.image_size}};

    // Encode + decode, inference mode.
    prior->eval();
    for (int batch : {1, 16}) {
      auto x = synthetic(batch, cfg.image_size, gen);
      torch::NoGradGuard ng;
      for (int w = 0; w < 2; ++w) prior->decode_indices(prior->encode(x));  // warm-up
      long windows = 0;
      auto t = Clock::now();
      while (seconds_since(t) < budget / 4) {
        auto y = prior->decode_indices(prior->encode(x)).sigmoid();
        windows += batch;
      }
      result["encode_decode_windows_per_s_batch" + std::to_string(batch)] =
          windows / seconds_since(t);
    }

    // Training steps (the trainer's step: reconstruction + VQ loss, optionally the GAN).
    prior->train();
    auto adam = torch::optim::AdamOptions(4e-4).betas({0.5, 0.9});
    torch::optim::Adam opt_g(prior->parameters(), adam);
    torch::optim::Adam opt_d(disc->parameters(), adam);
    auto x = synthetic(train_batch, cfg.image_size, gen);
    for (bool gan : {false, true}) {
      long samples = 0;
      Clock::time_point t = Clock::now();
      // The first steps are warm-up (oneDNN primitive creation, optimizer state allocation).
      const int warmup = 3;
      for (int it = 0; it < warmup || seconds_since(t) < budget / 4; ++it) {
        if (it == warmup) {
          t = Clock::now();
          samples = 0;
        }
        auto out = prior->forward(x);
        auto rec = reconstruction_loss(out.logits, x, cfg);
        auto loss = rec + out.vq_loss;
        torch::Tensor fake;
        if (gan) {
          fake = out.logits.sigmoid();
          auto g = -disc->forward(fake).mean();
          loss = loss + cfg.disc_weight *
                            adaptive_gan_weight(rec, g, prior->decoder->last_layer_weight()) * g;
        }
        opt_g.zero_grad();
        loss.backward();
        opt_g.step();
        if (gan) {
          opt_d.zero_grad();
          hinge_d_loss(disc->forward(x), disc->forward(fake.detach())).backward();
          opt_d.step();
        }
        samples += train_batch;
      }
      result[gan ? "train_samples_per_s_gan" : "train_samples_per_s"] = samples / seconds_since(t);
    }
    result["train_batch"] = train_batch;
    if (json) {
      std::cout << result.dump(2) << "\n";
    } else {
      for (auto it = result.begin(); it != result.end(); ++it)
        if (it.key() != "config") std::cout << it.key() << ": " << it.value() << "\n";
    }
    return 0;
  } catch (const Error& e) {
    std::cerr << e.what() << "\n";
    return e.exit_code();
  }
}
