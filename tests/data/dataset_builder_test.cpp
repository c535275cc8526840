#include "mapprior/data/dataset_builder.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
namespace fs = std::filesystem;

namespace {
// A 400 x 400 raster (200 m) with a vertical drivable band: columns 180..219.
LayoutRaster band_raster() {
  LayoutRaster r(400, 400, GeoReference::local(0, 200));
  for (int y = 0; y < 400; ++y)
    for (int x = 180; x < 220; ++x) r.at(LayoutClass::kDrivable, y, x) = 255;
  r.at(LayoutClass::kStopLine, 100, 300) = 255;  // a marker north-east of the centre
  return r;
}
int count_on(const std::vector<std::uint8_t>& w, int c, int size) {
  int n = 0;
  for (int i = 0; i < size * size; ++i) n += w[static_cast<std::size_t>(c) * size * size + i];
  return n;
}
}  // namespace

TEST(CutWindow, UnrotatedWindowIsACrop) {
  LayoutRaster r = band_raster();
  const int s = 64;
  std::vector<std::uint8_t> w(kNumClasses * s * s);
  cut_window(r, 100.0, 100.0, 0.0, 0, s, w.data());  // centre pixel (200, 200)
  // Band columns 180..219 map to window columns 12..51.
  EXPECT_EQ(w[12], 1);
  EXPECT_EQ(w[51], 1);
  EXPECT_EQ(w[11], 0);
  EXPECT_EQ(w[52], 0);
  EXPECT_EQ(count_on(w, 0, s), 40 * s);
}

TEST(CutWindow, RotationBy90TurnsTheBandHorizontal) {
  LayoutRaster r = band_raster();
  const int s = 64;
  std::vector<std::uint8_t> w(kNumClasses * s * s);
  cut_window(r, 100.0, 100.0, 90.0, 0, s, w.data());
  // Every column now crosses the band in rows 12..51.
  for (int x = 0; x < s; ++x) {
    EXPECT_EQ(w[static_cast<std::size_t>(30) * s + x], 1) << x;
    EXPECT_EQ(w[static_cast<std::size_t>(5) * s + x], 0) << x;
  }
  EXPECT_NEAR(count_on(w, 0, s), 40 * s, s);
}

TEST(CutWindow, DihedralTransformsKeepAreaAndMoveTheMarker) {
  LayoutRaster r(64, 64, GeoReference::local(0, 32));
  r.at(LayoutClass::kWalkway, 0, 63) = 255;  // top-right corner
  std::vector<std::uint8_t> w(kNumClasses * 64 * 64);
  const std::size_t plane = static_cast<std::size_t>(2) * 64 * 64;
  cut_window(r, 16, 16, 0, 0, 64, w.data());
  EXPECT_EQ(w[plane + 63], 1);
  cut_window(r, 16, 16, 0, 4, 64, w.data());  // flip columns: top-left
  EXPECT_EQ(w[plane + 0], 1);
  cut_window(r, 16, 16, 0, 2, 64, w.data());  // flip rows: bottom-right
  EXPECT_EQ(w[plane + 63 * 64 + 63], 1);
  cut_window(r, 16, 16, 0, 1, 64, w.data());  // transpose: bottom-left
  EXPECT_EQ(w[plane + 63 * 64 + 0], 1);
}

TEST(DatasetBuild, RejectsBadOptionsBeforeWriting) {
  mapprior_test::TempDir tmp;
  DatasetBuildOptions o;
  o.out = tmp / "ds";
  o.sources = {{"missing", tmp / "nope.net.xml", false, 1.0}};
  try {
    build_dataset(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nope.net.xml"), std::string::npos);
  }
  EXPECT_FALSE(fs::exists(tmp / "ds" / "manifest.json"));
  o.sources = DatasetBuildOptions::default_sources();
  o.holdout_x0 = 0.9;
  o.holdout_x1 = 0.5;
  EXPECT_THROW(build_dataset(o), InputError);
}

// Real data: a small Berlin build, twice, must be byte-identical, and no train window may touch
// the hold-out block.
TEST(DatasetBuild, BerlinIsDeterministicAndSplitsDoNotTouch) {
  const fs::path berlin = mapprior_test::kSumoTools / "game/DRT/osm.net.xml";
  if (!fs::exists(berlin)) GTEST_SKIP() << "sumo-tools not installed";
  mapprior_test::TempDir tmp;
  DatasetBuildOptions o;
  o.sources = {{"berlin_drt", berlin, false, 1.0}};
  o.train_windows = 96;
  o.val_windows = 24;
  o.seed = 5;
  o.out = tmp / "a";
  DatasetManifest m = build_dataset(o);
  o.out = tmp / "b";
  build_dataset(o);
  for (const char* f : {"train.mpw", "val.mpw"}) {
    std::ifstream a(tmp / "a" / f, std::ios::binary), b(tmp / "b" / f, std::ios::binary);
    std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
    EXPECT_FALSE(sa.empty());
    EXPECT_TRUE(sa == sb) << f << " differs between two builds with the same seed";
  }
  EXPECT_EQ(m.json["splits"]["train"]["windows"], 96);
  EXPECT_EQ(m.json["splits"]["val"]["windows"], 24);
  const auto& blk = m.json["blocks"][0];
  double x0 = blk["x0"], x1 = blk["x1"], y0 = blk["y0"], y1 = blk["y1"];
  const double radius = 0.5 * 192 * 0.5 * std::sqrt(2.0);  // any rotation fits in this circle
  WindowDataset train(tmp / "a" / "train.mpw"), val(tmp / "a" / "val.mpw");
  for (std::uint64_t i = 0; i < train.size(); ++i) {
    const auto& r = train.record(i);
    double dx = std::max({x0 - r.center_x, 0.0, r.center_x - x1});
    double dy = std::max({y0 - r.center_y, 0.0, r.center_y - y1});
    EXPECT_GE(std::hypot(dx, dy), radius) << "train window " << i << " touches the val block";
  }
  std::vector<std::uint8_t> w(val.values_per_window());
  for (std::uint64_t i = 0; i < val.size(); ++i) {
    const auto& r = val.record(i);
    EXPECT_GE(r.center_x - radius, x0);
    EXPECT_LE(r.center_x + radius, x1);
    val.unpack(i, w.data());
    EXPECT_GE(count_on(w, 0, 192), 0.05 * 192 * 192);
  }
  double drivable = m.json["splits"]["train"]["class_fractions"]["drivable_area"];
  EXPECT_GT(drivable, 0.1);
  EXPECT_LT(drivable, 0.9);
}

// acosta and pasubio cover overlapping ground: one block, in their shared frame, must be held
// out of both, or pasubio's train windows would show acosta's validation streets.
TEST(DatasetBuild, OverlappingBolognaNetsShareOneHoldoutBlock) {
  auto defaults = DatasetBuildOptions::default_sources();
  if (!fs::exists(defaults[1].path) || !fs::exists(defaults[2].path))
    GTEST_SKIP() << "sumo-tools not installed";
  mapprior_test::TempDir tmp;
  DatasetBuildOptions o;
  o.sources = {defaults[1], defaults[2]};
  o.train_windows = 60;
  o.val_windows = 12;
  o.out = tmp / "ds";
  DatasetManifest m = build_dataset(o);
  const auto& a = m.json["blocks"][0];
  const auto& p = m.json["blocks"][1];
  EXPECT_EQ(a["frame"], p["frame"]);
  for (const char* k : {"x0", "x1"}) {
    double ax = a[k].get<double>() + a["frame_offset"][0].get<double>();
    double px = p[k].get<double>() + p["frame_offset"][0].get<double>();
    EXPECT_NEAR(ax, px, 1e-6) << k;
  }
  // Every train window, in the shared frame, keeps clear of the block.
  const double radius = 0.5 * 192 * 0.5 * std::sqrt(2.0);
  double bx0 = a["x0"].get<double>() + a["frame_offset"][0].get<double>();
  double bx1 = a["x1"].get<double>() + a["frame_offset"][0].get<double>();
  WindowDataset train(tmp / "ds" / "train.mpw");
  for (std::uint64_t i = 0; i < train.size(); ++i) {
    const auto& r = train.record(i);
    double fx = r.center_x + m.json["blocks"][r.source]["frame_offset"][0].get<double>();
    EXPECT_TRUE(fx <= bx0 - radius || fx >= bx1 + radius) << "train window " << i;
  }
}
