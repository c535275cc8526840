// Where does the prior's reconstruction error come from: the 512-entry codebook, or the 12 x 12
// latent grid and the networks around it? This probe fine-tunes a trained prior for a fixed wall
// time in one of two modes and reports validation IoU before and after:
//
//   vq          encoder, codebook and decoder trained as usual (the control: what more training
//               alone buys);
//   continuous  the quantizer is skipped, so the decoder sees the encoder's 12 x 12 x d output
//               itself (an upper bound for any codebook on this grid and these networks).
//
// If continuous reaches a target that vq does not, a larger codebook is the way; if neither does,
// the grid or the network is the limit. `--codes K` (vq only) first grows the codebook to K
// entries: the trained codes are kept and the new ones start as encoder outputs, as dead-code
// restarts (every 200 steps, as in training) place them. The probe writes nothing but its report.
//
//   mapprior_probe_bottleneck --model assets/models/prior.safetensors --data data/ds \
//       --mode continuous --minutes 25 [--codes K] [--lr 2e-4] [--val 2400] [--threads 2] [--json]
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "mapprior/core/error.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/vq_autoencoder.h"

using namespace mapprior;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

torch::Tensor batch(const WindowDataset& ds, std::int64_t first, std::int64_t n) {
  auto x = torch::empty({n, ds.classes(), ds.height(), ds.width()});
  for (std::int64_t b = 0; b < n; ++b)
    ds.unpack(static_cast<std::uint64_t>(first + b), x.data_ptr<float>() + b * ds.values_per_window());
  return x;
}

torch::Tensor reconstruct(VQAutoencoder& m, const torch::Tensor& x, bool continuous) {
  auto z = m->encoder(x);
  return m->decoder(continuous ? z : m->quantizer(z).z_q);
}

struct Eval {
  IouCounts iou;
  double usage = -1;  // fraction of the codebook used on the windows (vq only)
};

Eval evaluate(VQAutoencoder& m, const WindowDataset& val, long windows, bool continuous) {
  torch::NoGradGuard ng;
  m->eval();
  Eval e;
  auto used = torch::zeros({m->config().codebook_size}, torch::kBool);
  for (long i = 0; i < windows; i += 16) {
    const long n = std::min<long>(16, windows - i);
    auto x = batch(val, i, n);
    auto z = m->encoder(x);
    if (continuous) {
      e.iou.add(m->decoder(z), x);
    } else {
      auto q = m->quantizer(z);
      used.index_fill_(0, q.indices.flatten(), true);
      e.iou.add(m->decoder(q.z_q), x);
    }
  }
  if (!continuous) e.usage = used.to(torch::kDouble).mean().item<double>();
  m->train();
  return e;
}

// A prior like m with a codebook of k entries: every other tensor, and the first rows of the
// codebook, copied from m; the new rows are marked unused, so the first restart fills them.
VQAutoencoder grow_codebook(VQAutoencoder& m, int k) {
  PriorConfig c = m->config();
  if (k <= c.codebook_size) throw InputError("--codes must exceed the prior's codebook size");
  const int k0 = c.codebook_size;
  c.codebook_size = k;
  VQAutoencoder g(c);
  torch::NoGradGuard ng;
  auto src = m->named_parameters(true);
  for (auto& p : g->named_parameters(true)) {
    const torch::Tensor& from = src[p.key()];
    if (p.key() == "quantizer.codebook") p.value().slice(0, 0, k0).copy_(from);
    else p.value().copy_(from);
  }
  auto bsrc = m->named_buffers(true);
  for (auto& b : g->named_buffers(true)) {
    if (b.key() == "quantizer.usage") {
      b.value().fill_(1);
      b.value().slice(0, k0).zero_();
    } else {
      b.value().copy_(bsrc[b.key()]);
    }
  }
  return g;
}

void report(const char* when, long step, double minutes, const Eval& e, bool json) {
  const IouCounts& c = e.iou;
  static const char* names[kNumClasses] = {"drivable_area", "ped_crossing", "walkway",
                                           "stop_line",     "carpark_area", "divider"};
  if (json) {
    std::cout << "{\"at\":\"" << when << "\",\"step\":" << step << ",\"minutes\":" << minutes
              << ",\"iou\":{";
    bool first = true;
    for (int k = 0; k < kNumClasses; ++k) {
      if (c.iou(k) < 0) continue;
      std::cout << (first ? "" : ",") << "\"" << names[k] << "\":" << c.iou(k);
      first = false;
    }
    std::cout << "},\"miou\":" << c.miou() << ",\"codebook_usage\":" << e.usage << "}\n";
    return;
  }
  std::cout << when << " (step " << step << ", " << std::fixed << std::setprecision(1) << minutes
            << " min):" << std::setprecision(3);
  for (int k = 0; k < kNumClasses; ++k)
    if (c.iou(k) >= 0) std::cout << " " << names[k] << " " << c.iou(k);
  std::cout << "  mIoU " << c.miou();
  if (e.usage >= 0) std::cout << "  codebook usage " << e.usage;
  std::cout << "\n" << std::flush;
}

int usage(const char* why) {
  std::cerr << "mapprior_probe_bottleneck: " << why << "\n"
            << "usage: mapprior_probe_bottleneck --model PRIOR --data DIR --mode vq|continuous "
               "--minutes M [--codes K] [--lr 2e-4] [--val 2400] [--threads 2] [--seed 1] [--json]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) try {
  reexec_with_passive_omp_wait();
  std::string model_path, data, mode;
  double minutes = 0, lr = 2e-4;
  int codes = 0;
  long val_windows = 2400;
  int threads = 2;
  std::uint64_t seed = 1;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw InputError(a + " needs a value");
      return argv[++i];
    };
    if (a == "--model") model_path = next();
    else if (a == "--data") data = next();
    else if (a == "--mode") mode = next();
    else if (a == "--minutes") minutes = std::stod(next());
    else if (a == "--lr") lr = std::stod(next());
    else if (a == "--codes") codes = std::stoi(next());
    else if (a == "--val") val_windows = std::stol(next());
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--seed") seed = std::stoull(next());
    else if (a == "--json") json = true;
    else if (a == "-h" || a == "--help") return usage("probe the prior's bottleneck");
    else return usage(("unknown option '" + a + "'").c_str());
  }
  if (model_path.empty() || data.empty()) return usage("give --model and --data");
  if (mode != "vq" && mode != "continuous") return usage("--mode must be vq or continuous");
  if (!(minutes > 0)) return usage("--minutes must be > 0");
  const bool continuous = mode == "continuous";

  torch::set_num_threads(threads);
  torch::manual_seed(seed);
  VQAutoencoder m = load_prior(model_path);
  if (codes > 0) {
    if (continuous) return usage("--codes goes with --mode vq");
    m = grow_codebook(m, codes);
  }
  use_channels_last(*m);
  const PriorConfig cfg = m->config();
  WindowDataset train(fs::path(data) / "train.mpw"), val(fs::path(data) / "val.mpw");
  val_windows = std::min<long>(val_windows, static_cast<long>(val.size()));

  auto gen = at::detail::createCPUGenerator(seed);
  if (codes > 0) {  // the new codes start as encoder outputs of 64 random train windows
    torch::NoGradGuard ng;
    auto pick = torch::randint(static_cast<int64_t>(train.size()), {1}, gen, torch::kLong);
    const long first = std::min<long>(pick.item<int64_t>(), static_cast<long>(train.size()) - 64);
    m->quantizer->restart_dead_codes(m->encoder(batch(train, first, 64)), gen);
  }
  const auto t0 = Clock::now();
  report("before", 0, 0, evaluate(m, val, val_windows, continuous), json);

  // Adam as in training (betas 0.5, 0.9); the rate falls on a cosine over the wall-time budget.
  auto params = m->parameters();
  torch::optim::Adam opt(params, torch::optim::AdamOptions(lr).betas({0.5, 0.9}));
  const auto t_train = Clock::now();
  long step = 0;
  double acc = 0;
  m->train();
  while (seconds_since(t_train) < minutes * 60) {
    const double frac = seconds_since(t_train) / (minutes * 60);
    const double rate = lr * (0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * frac)));
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(rate);
    auto pick = torch::randint(static_cast<int64_t>(train.size()), {8}, gen, torch::kLong);
    auto x = torch::empty({8, train.classes(), train.height(), train.width()});
    for (int b = 0; b < 8; ++b)
      train.unpack(static_cast<std::uint64_t>(pick[b].item<int64_t>()),
                   x.data_ptr<float>() + b * train.values_per_window());
    torch::Tensor loss;
    if (continuous) {
      loss = reconstruction_loss(m->decoder(m->encoder(x)), x, cfg);
    } else {
      auto out = m->forward(x);
      loss = reconstruction_loss(out.logits, x, cfg) + out.vq_loss;
      if (codes > 0 && (step + 1) % cfg.restart_every == 0)
        m->quantizer->restart_dead_codes(out.z_e, gen);
    }
    opt.zero_grad();
    loss.backward();
    opt.step();
    acc += loss.item<double>();
    if (++step % 500 == 0 && !json) {
      std::cout << "  step " << step << ", " << std::fixed << std::setprecision(1)
                << seconds_since(t_train) / 60 << " min, loss " << std::setprecision(4)
                << acc / 500 << "\n" << std::flush;
      acc = 0;
    }
  }
  report("after", step, seconds_since(t0) / 60, evaluate(m, val, val_windows, continuous), json);
  return 0;
} catch (const std::exception& e) {
  std::cerr << "mapprior_probe_bottleneck: " << e.what() << "\n";
  return 1;
}
