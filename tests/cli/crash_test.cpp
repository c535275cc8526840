// ctest-label: slow
// Crash safety (issue 7): SIGKILL and SIGINT during train prior, train sampler (uncond and
// refine), generate and export leave the last good checkpoint and no half-written output, and
// --resume continues from the saved step. Tiny models on 32 px windows; each process is killed as soon as it has written
// what the case needs (a checkpoint, a staging directory), so nothing waits on a clock.
// With MAPPRIOR_CRASH_TABLE=FILE the measured results are written as the table of
// docs/reliability.md.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <random>
#include <regex>
#include <string>
#include <thread>

#include "cli_run.h"
#include "mapprior/core/classes.h"
#include "mapprior/core/window_dataset.h"

namespace fs = std::filesystem;
using mapprior_test::CliRun;
using mapprior_test::run_cli;
using mapprior_test::TempDir;

namespace {

using Clock = std::chrono::steady_clock;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_dataset(const fs::path& dir) {
  fs::create_directories(dir);
  std::mt19937 rng(5);
  const int size = 32;
  for (auto [name, n] : {std::pair<const char*, int>{"train.mpw", 16}, {"val.mpw", 8}}) {
    mapprior::WindowDatasetWriter w(dir / name, mapprior::kNumClasses, size, size);
    for (int i = 0; i < n; ++i) {
      std::vector<std::uint8_t> v(static_cast<std::size_t>(mapprior::kNumClasses) * size * size, 0);
      const int centre = 8 + static_cast<int>(rng() % 16);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const int d = std::abs(y - centre);
          if (d < 4) v[static_cast<std::size_t>(y) * size + x] = 1;
          if (d >= 4 && d < 6) v[(2 * static_cast<std::size_t>(size) + y) * size + x] = 1;
        }
      w.append(v.data(), {});
    }
    w.close();
  }
}

// A running `mapprior ARGS`, stdout and stderr in dir.
struct Proc {
  pid_t pid = -1;
  fs::path dir;
  Proc(const std::string& args, const fs::path& d) : dir(d) {
    const std::string cmd = "exec " + mapprior_test::cli() + " " + args + " > " +
                            (dir / "stdout").string() + " 2> " + (dir / "stderr").string() +
                            " < /dev/null";
    pid = ::fork();
    if (pid == 0) {
      ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  // Exit status, 128 + signal when killed, -1 after a timeout (then killed).
  int wait(double timeout_s = 120) {
    const auto t0 = Clock::now();
    int st = 0;
    while (::waitpid(pid, &st, WNOHANG) == 0) {
      if (std::chrono::duration<double>(Clock::now() - t0).count() > timeout_s) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &st, 0);
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  // Running (not yet exited); leaves a finished child to wait() (WNOWAIT).
  bool alive() const {
    siginfo_t si{};
    return ::waitid(P_PID, static_cast<id_t>(pid), &si, WEXITED | WNOHANG | WNOWAIT) == 0 &&
           si.si_pid == 0;
  }
  std::string err() const { return slurp(dir / "stderr"); }
  ~Proc() {
    if (pid > 0 && ::waitpid(pid, nullptr, WNOHANG) == 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

// Polls until cond(), the process ends or the timeout; true when cond() held.
bool wait_until(const Proc& p, const std::function<bool()>& cond, double timeout_s = 90) {
  const auto t0 = Clock::now();
  while (std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s) {
    if (cond()) return true;
    if (!p.alive()) return cond();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// Visible files (not the hidden temporaries) directly in dir.
std::vector<std::string> visible(const fs::path& dir) {
  std::vector<std::string> v;
  if (!fs::exists(dir)) return v;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n[0] != '.' && n != "stdout" && n != "stderr") v.push_back(n);
  }
  std::sort(v.begin(), v.end());
  return v;
}

int hidden(const fs::path& dir) {
  int n = 0;
  if (!fs::exists(dir)) return 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string()[0] == '.';
  return n;
}

// "resuming PATH at step N" -> N, or -1.
long resumed_step(const std::string& err) {
  std::smatch m;
  if (std::regex_search(err, m, std::regex("resuming \\S+ at step (\\d+)"))) return std::stol(m[1]);
  return -1;
}
long trained_step(const std::string& err) {
  std::smatch m;
  if (std::regex_search(err, m, std::regex("trained to step (\\d+)"))) return std::stol(m[1]);
  return -1;
}
// The last "step" in metrics.jsonl (lines every 10 steps): a lower bound of the step reached.
long last_logged_step(const fs::path& metrics) {
  std::ifstream in(metrics);
  long s = -1;
  std::string line;
  std::smatch m;
  while (std::getline(in, line))
    if (std::regex_search(line, m, std::regex("\"step\":(\\d+)"))) s = std::max(s, std::stol(m[1]));
  return s;
}

std::ofstream& table() {
  static std::ofstream t;
  static bool init = false;
  if (!init) {
    init = true;
    if (const char* p = std::getenv("MAPPRIOR_CRASH_TABLE")) {
      t.open(p);
      t << "| command | signal | when | exit | kept | left behind | resume |\n"
           "|---|---|---|---:|---|---|---|\n";
    }
  }
  return t;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? "nothing" : s;
}

struct Models {
  TempDir dir;
  std::string error;
  Models() {
    setenv("OMP_WAIT_POLICY", "PASSIVE", 1);  // no re-exec: the pid we signal is the trainer
    write_dataset(dir / "ds");
    std::ofstream(dir / "prior.json")
        << "{\"image_size\":32,\"channels\":[8,16],\"res_blocks\":[1,1],\"groups\":4,"
           "\"codebook_size\":16,\"code_dim\":8,\"restart_every\":5,\"disc_channels\":8,"
           "\"disc_layers\":2}";
    std::ofstream(dir / "sampler.json") << "{\"n_layer\":1,\"n_head\":2,\"n_embd\":32,\"dropout\":0}";
    auto r = run_cli("train prior --out " + (dir / "p").string() + " --config " +
                         (dir / "prior.json").string() + " --data " + (dir / "ds").string() +
                         " --steps 1 --batch-size 2 --val-batch 2",
                     dir);
    if (r.code != 0) error += "train prior: " + r.err;
    r = run_cli("train sampler --prior " + prior().string() + " --out " + (dir / "s").string() +
                    " --config " + (dir / "sampler.json").string() + " --data " +
                    (dir / "ds").string() + " --steps 1 --batch-size 2 --val-batch 8",
                dir);
    if (r.code != 0) error += "train sampler: " + r.err;
  }
  fs::path prior() const { return dir / "p" / "prior.safetensors"; }
  fs::path sampler() const { return dir / "s" / "sampler.safetensors"; }
  std::string train_args(const std::string& what) const {
    const std::string data = " --data " + (dir / "ds").string();
    if (what == "prior")
      return "train prior --config " + (dir / "prior.json").string() + data +
             " --batch-size 2 --val-batch 2 --eval-every 1000000";
    return std::string("train sampler ") + (what == "refine" ? "--mode refine --preset lidar --output-loss-windows 2 " : "") +
           "--prior " + prior().string() + " --config " + (dir / "sampler.json").string() + data +
           " --batch-size 2 --val-batch 8 --eval-every 1000000";
  }
};

Models& models() {
  static Models m;
  return m;
}

// Start training with a checkpoint every ~0.1 s, wait for the second checkpoint, send `sig`;
// then check what is kept and resume twice (to the saved step, then two steps on).
void kill_and_resume(const std::string& what, int sig) {
  ASSERT_EQ(models().error, "");
  TempDir tmp;
  const fs::path run = tmp / "run";
  const fs::path ckpt = run / "checkpoint.pt";
  const std::string weights = what == "prior" ? "prior.safetensors" : "sampler.safetensors";
  Proc p(models().train_args(what) + " --steps 1000000 --checkpoint-minutes 0.002 --out " +
             run.string(),
         tmp.path);
  // Two checkpoint writes seen (the mtime moved), so the kill lands between or during writes.
  fs::file_time_type first{};
  ASSERT_TRUE(wait_until(p, [&] {
    std::error_code ec;
    auto t = fs::last_write_time(ckpt, ec);
    if (ec) return false;
    if (first == fs::file_time_type{}) first = t;
    return t != first;
  })) << p.err();
  const long logged = last_logged_step(run / "metrics.jsonl");
  ::kill(p.pid, sig);
  const int code = p.wait();
  const std::string err = p.err();
  if (sig == SIGKILL) {
    EXPECT_EQ(code, 128 + SIGKILL);
  } else {
    EXPECT_EQ(code, 130) << err;
    EXPECT_NE(err.find("state saved"), std::string::npos) << err;
    EXPECT_TRUE(fs::exists(run / weights));  // the final export of an interrupted run
  }
  const auto kept = visible(run);
  const int temps = hidden(run);
  if (sig == SIGINT) EXPECT_EQ(temps, 0) << "a Ctrl-C leaves no temporary";
  ASSERT_TRUE(fs::exists(ckpt));

  // --resume --steps 1 reads the checkpoint and stops at once: it says which step was saved.
  CliRun r = run_cli(models().train_args(what) + " --resume --steps 1 --out " + run.string(), tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  const long saved = resumed_step(r.err);
  ASSERT_GE(saved, 1) << r.err;
  EXPECT_EQ(trained_step(r.err), saved) << r.err;
  EXPECT_EQ(hidden(run), 0) << "the resumed run removes what the killed one left";
  r = run_cli(models().train_args(what) + " --resume --steps " + std::to_string(saved + 2) +
                  " --out " + run.string(),
              tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(resumed_step(r.err), saved);
  EXPECT_EQ(trained_step(r.err), saved + 2) << r.err;
  CliRun info = run_cli("info --json " + (run / weights).string(), tmp);
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find("\"step\": " + std::to_string(saved + 2)), std::string::npos) << info.out;

  table() << "| train " << (what == "refine" ? "sampler --mode refine" : what) << " | " << (sig == SIGKILL ? "SIGKILL" : "SIGINT")
          << " | after the 2nd checkpoint (every 0.12 s), metrics.jsonl at step "
          << (logged < 0 ? std::string("< 10") : std::to_string(logged))
          << " | " << code << " | " << join(kept) << "; checkpoint at step " << saved << " | "
          << temps << " hidden temporary (removed by --resume) | --resume continued " << saved
          << " -> " << saved + 2 << " |\n"
          << std::flush;
}

}  // namespace

TEST(Crash, TrainPriorSigkillKeepsTheLastCheckpoint) { kill_and_resume("prior", SIGKILL); }
TEST(Crash, TrainPriorSigintSavesAndResumes) { kill_and_resume("prior", SIGINT); }
TEST(Crash, TrainSamplerSigkillKeepsTheLastCheckpoint) { kill_and_resume("sampler", SIGKILL); }
TEST(Crash, TrainSamplerSigintSavesAndResumes) { kill_and_resume("sampler", SIGINT); }
TEST(Crash, TrainRefineSigkillKeepsTheLastCheckpoint) { kill_and_resume("refine", SIGKILL); }
TEST(Crash, TrainRefineSigintSavesAndResumes) { kill_and_resume("refine", SIGINT); }

TEST(Crash, GenerateKilledOrInterruptedLeavesNoOutput) {
  ASSERT_EQ(models().error, "");
  for (int sig : {SIGKILL, SIGINT}) {
    TempDir tmp;
    const fs::path out = tmp / "out";
    Proc p("generate --length 40km --route straight --width 12 --step 8 --unconditional "
           "--formats geotiff,png --prior " + models().prior().string() + " --sampler " +
               models().sampler().string() + " --out " + out.string(),
           tmp.path);
    // The directory appears when the models are loaded; sampling has started then.
    ASSERT_TRUE(wait_until(p, [&] { return fs::exists(out); })) << p.err();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ASSERT_TRUE(p.alive()) << "generate finished before the signal: make the route longer";
    ::kill(p.pid, sig);
    const int code = p.wait();
    const auto left = visible(out);
    EXPECT_TRUE(left.empty()) << join(left);
    if (sig == SIGINT) {
      EXPECT_EQ(code, 130) << p.err();
      EXPECT_NE(p.err().find("interrupted"), std::string::npos) << p.err();
      EXPECT_FALSE(fs::exists(out)) << "the --out directory generate made is removed";
    } else {
      EXPECT_EQ(code, 128 + SIGKILL);
    }
    table() << "| generate | " << (sig == SIGKILL ? "SIGKILL" : "SIGINT")
            << " | 0.3 s into sampling a 40 km route | " << code << " | nothing | "
            << (fs::exists(out) ? "the empty --out directory" : "nothing") << ", "
            << hidden(out) << " hidden temporaries | - |\n"
            << std::flush;
  }
}

TEST(Crash, ExportKilledOrInterruptedLeavesNoOutput) {
  TempDir tmp;
  // 6000 x 3000 px (3 km x 1.5 km) with a grid of roads: a few seconds of GeoTIFF and glTF.
  GDALAllRegister();
  const int w = 6000, h = 3000;
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
      (tmp / "map.tif").c_str(), w, h, 6, GDT_Byte, nullptr);
  ASSERT_NE(ds, nullptr);
  double gt[6] = {0, 0.5, 0, h * 0.5, 0, -0.5};
  ds->SetGeoTransform(gt);
  std::vector<std::uint8_t> v(static_cast<std::size_t>(w) * h, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) v[static_cast<std::size_t>(y) * w + x] = (y % 200 < 20 || x % 200 < 20) ? 255 : 0;
  for (int b = 0; b < 6; ++b) {
    ASSERT_EQ(ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, w, h, b == 0 || b == 5 ? v.data()
                                                 : std::vector<std::uint8_t>(v.size(), 0).data(),
                                                 w, h, GDT_Byte, 0, 0, nullptr),
              CE_None);
  }
  GDALClose(ds);
  const std::string input = slurp(tmp / "map.tif");
  for (int sig : {SIGKILL, SIGINT}) {
    const fs::path out = tmp / (sig == SIGKILL ? "k" : "i");
    Proc p("export --in " + (tmp / "map.tif").string() + " --formats geotiff,png,gltf --out " +
               out.string(),
           tmp.path);
    // Signal as soon as the staging directory exists: the GeoTIFF is being written.
    ASSERT_TRUE(wait_until(p, [&] { return hidden(out) > 0; })) << p.err();
    ::kill(p.pid, sig);
    const int code = p.wait();
    const auto left = visible(out);
    const int temps = hidden(out);
    EXPECT_TRUE(left.empty()) << join(left);
    if (sig == SIGINT) {
      EXPECT_EQ(code, 130) << p.err();
      EXPECT_FALSE(fs::exists(out)) << "staging removed and the --out directory export made too";
    } else {
      EXPECT_EQ(code, 128 + SIGKILL);
      // The next export into the directory removes the dead run's staging directory.
      CliRun r = run_cli("export --in " + (tmp / "map.tif").string() + " --formats geotiff --out " +
                             out.string(),
                         tmp);
      ASSERT_EQ(r.code, 0) << r.err;
      EXPECT_EQ(hidden(out), 0);
      EXPECT_EQ(visible(out), std::vector<std::string>{"map.tif"});
    }
    EXPECT_EQ(slurp(tmp / "map.tif"), input);
    table() << "| export | " << (sig == SIGKILL ? "SIGKILL" : "SIGINT")
            << " | while writing the GeoTIFF of a 6000 x 3000 px map | " << code << " | nothing | "
            << (temps ? std::to_string(temps) + " hidden staging directory (removed by the next export)"
                      : std::string("nothing"))
            << " | - |\n"
            << std::flush;
  }
}
