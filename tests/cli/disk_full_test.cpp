// A full disk (issue 7): outputs written to a small tmpfs give exit 4, a message naming the path
// and "no space", and leave no partial file; generate checks the space it needs before it
// starts. Mounting needs root with CAP_SYS_ADMIN: without it the tmpfs cases skip, and the
// free-space check is still tested through MAPPRIOR_FREE_BYTES.
#include <sys/mount.h>

#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <string>

#include "cli_run.h"
#include "mapprior/core/classes.h"
#include "mapprior/core/window_dataset.h"

namespace fs = std::filesystem;
using mapprior_test::CliRun;
using mapprior_test::kFixtures;
using mapprior_test::run_cli;
using mapprior_test::TempDir;

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool has(const std::string& text, const std::string& part) {
  return lower(text).find(lower(part)) != std::string::npos;
}

// A tmpfs of `bytes` at tmp/mnt, unmounted at the end; mounted() false when not allowed.
struct SmallDisk {
  fs::path dir;
  bool ok = false;
  std::string why;
  SmallDisk(const TempDir& tmp, std::size_t bytes) : dir(tmp / "mnt") {
    fs::create_directories(dir);
    const std::string opt = "size=" + std::to_string(bytes) + ",mode=0755";
    ok = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, opt.c_str()) == 0;
    if (!ok) why = std::string("cannot mount a tmpfs (") + std::strerror(errno) + "); needs root with CAP_SYS_ADMIN";
  }
  ~SmallDisk() {
    if (ok) ::umount2(dir.c_str(), MNT_DETACH);
  }
  // Fills the disk up to `leave` free bytes.
  void fill(std::size_t leave) {
    std::ofstream f(dir / "filler", std::ios::binary);
    std::string block(4096, 'x');
    while (free() > leave + block.size() && f.write(block.data(), block.size())) {
      f.flush();
    }
  }
  std::uintmax_t free() const { return fs::space(dir).available; }
  // Everything on the disk except the filler.
  std::vector<std::string> files() const {
    std::vector<std::string> v;
    for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it)
      if (it->path().filename() != "filler") v.push_back(it->path().string());
    return v;
  }
};

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + " ";
  return s;
}

void write_dataset(const fs::path& dir) {
  fs::create_directories(dir);
  for (const char* name : {"train.mpw", "val.mpw"}) {
    mapprior::WindowDatasetWriter w(dir / name, mapprior::kNumClasses, 32, 32);
    std::vector<std::uint8_t> v(mapprior::kNumClasses * 32 * 32, 0);
    for (int i = 0; i < 8; ++i) {
      std::fill(v.begin(), v.end(), 0);
      for (int r = 10 + i % 4; r < 20 + i % 4; ++r)
        for (int c = 0; c < 32; ++c) v[r * 32 + c] = 1;
      w.append(v.data(), {});
    }
    w.close();
  }
}

std::ofstream& table() {
  static std::ofstream t;
  static bool init = false;
  if (!init) {
    init = true;
    if (const char* p = std::getenv("MAPPRIOR_DISK_FULL_TABLE")) {
      t.open(p);
      t << "| command | disk | exit | message (abridged) | left on the disk |\n|---|---|---:|---|---|\n";
    }
  }
  return t;
}

void record(const std::string& cmd, const std::string& disk, const CliRun& r, const SmallDisk* d) {
  const std::size_t at = r.err.find("error: ");
  std::string msg = at == std::string::npos ? r.err : r.err.substr(at + 7);
  msg = msg.substr(0, msg.find('\n'));
  for (std::size_t p; (p = msg.find(d ? d->dir.parent_path().string() + "/" : "/tmp/")) != std::string::npos;)
    msg.erase(p, (d ? d->dir.parent_path().string() + "/" : std::string("/tmp/")).size());
  if (msg.size() > 160) msg = msg.substr(0, 157) + "...";
  table() << "| " << cmd << " | " << disk << " | " << r.code << " | " << msg << " | "
          << (d && !d->files().empty() ? join(d->files()) : "nothing") << " |\n"
          << std::flush;
}

// The common checks: exit 4, the path and "no space" named, nothing but the filler left.
void expect_no_space(const CliRun& r, const SmallDisk& d, const std::string& path) {
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_TRUE(has(r.err, "no space")) << r.err;
  EXPECT_TRUE(has(r.err, path)) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  EXPECT_TRUE(d.files().empty() || d.files() == std::vector<std::string>{(d.dir / "out").string()})
      << join(d.files());
}

}  // namespace

TEST(DiskFull, RenderToAFullDisk) {
  TempDir tmp;
  SmallDisk d(tmp, 1 << 20);
  if (!d.ok) GTEST_SKIP() << d.why;
  d.fill(0);
  CliRun r = run_cli("render " + (kFixtures / "tiny_crossing.net.xml").string() + " --out " +
                         (d.dir / "out").string(),
                     tmp);
  expect_no_space(r, d, (d.dir / "out").string());
  EXPECT_FALSE(fs::exists(d.dir / "out"));
  record("render", "1 MB tmpfs, < 4 KB free", r, &d);
}

TEST(DiskFull, ExportToAFullDisk) {
  TempDir tmp;
  CliRun made = run_cli("render " + (kFixtures / "tiny_crossing.net.xml").string() + " --out " +
                            (tmp / "m").string(),
                        tmp);
  ASSERT_EQ(made.code, 0) << made.err;
  SmallDisk d(tmp, 1 << 20);
  if (!d.ok) GTEST_SKIP() << d.why;
  d.fill(24 << 10);
  CliRun r = run_cli("export --in " + (tmp / "m" / "map.tif").string() +
                         " --formats geotiff,png,gltf --out " + (d.dir / "out").string(),
                     tmp);
  expect_no_space(r, d, (d.dir / "out").string());
  EXPECT_FALSE(fs::exists(d.dir / "out"));
  record("export (geotiff, png, gltf)", "1 MB tmpfs, 24 KB free", r, &d);
}

TEST(DiskFull, TrainPriorCheckpointToAFullDisk) {
  TempDir tmp;
  write_dataset(tmp / "ds");
  std::ofstream(tmp / "prior.json")
      << "{\"image_size\":32,\"channels\":[8,16],\"res_blocks\":[1,1],\"groups\":4,"
         "\"codebook_size\":16,\"code_dim\":8,\"restart_every\":5,\"disc_channels\":8,"
         "\"disc_layers\":2}";
  SmallDisk d(tmp, 1 << 20);
  if (!d.ok) GTEST_SKIP() << d.why;
  d.fill(48 << 10);
  CliRun r = run_cli("train prior --data " + (tmp / "ds").string() + " --config " +
                         (tmp / "prior.json").string() +
                         " --steps 1 --batch-size 2 --val-batch 2 --out " + (d.dir / "out").string(),
                     tmp);
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_TRUE(has(r.err, "no space")) << r.err;
  EXPECT_TRUE(has(r.err, (d.dir / "out").string())) << r.err;
  // The run directory holds at most metrics.jsonl: no checkpoint or weights, complete or not.
  for (const auto& f : d.files()) {
    const std::string n = fs::path(f).filename().string();
    EXPECT_TRUE(n == "out" || n == "metrics.jsonl") << f;
  }
  record("train prior", "1 MB tmpfs, 48 KB free", r, &d);
}

TEST(DiskFull, GenerateChecksTheSpaceItNeedsBeforeItStarts) {
  TempDir tmp;
  // Without a mount: the measured free space replaced through MAPPRIOR_FREE_BYTES. The check
  // runs before any model is loaded, so no model is needed.
  const std::string no_model = " --prior " + (tmp / "none.safetensors").string();
  CliRun r = run_cli("generate --length 30km --route straight" + no_model + " --out " +
                         (tmp / "out").string(),
                     tmp);
  ::setenv("MAPPRIOR_FREE_BYTES", "1000000", 1);
  CliRun small = run_cli("generate --length 30km --route straight" + no_model + " --out " +
                             (tmp / "out").string(),
                         tmp);
  ::unsetenv("MAPPRIOR_FREE_BYTES");
  EXPECT_EQ(small.code, 4) << small.err;
  EXPECT_TRUE(has(small.err, "no space")) << small.err;
  EXPECT_TRUE(has(small.err, (tmp / "out").string())) << small.err;
  EXPECT_TRUE(has(small.err, "30.0 km")) << small.err;
  EXPECT_FALSE(fs::exists(tmp / "out"));
  record("generate --length 30km", "MAPPRIOR_FREE_BYTES=1000000", small, nullptr);
  // With the real free space the check passes (and the missing model is what fails).
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_FALSE(has(r.err, "no space")) << r.err;

  SmallDisk d(tmp, 4 << 20);
  if (!d.ok) GTEST_SKIP() << d.why;
  CliRun t = run_cli("generate --length 30km --route straight" + no_model + " --out " +
                         (d.dir / "out").string(),
                     tmp);
  EXPECT_EQ(t.code, 4) << t.err;
  EXPECT_TRUE(has(t.err, "no space")) << t.err;
  EXPECT_TRUE(d.files().empty()) << join(d.files());
  record("generate --length 30km", "4 MB tmpfs", t, &d);
}
