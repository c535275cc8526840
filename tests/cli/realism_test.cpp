// mapprior eval realism end to end on a small synthetic "generated" map (a 200 m strip with a
// road, route.geojson beside it) and a tiny dataset of 32 px windows; and each bad input of the
// brief: missing map, a map without 6 bands, no route, a route too short, no dataset.
#include "mapprior/core/classes.h"
#include "mapprior/core/window_dataset.h"

#include <fstream>

#include "cli_run.h"
#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
using mapprior_test::TempDir;

namespace {

const char* kNames[6] = {"drivable_area", "ped_crossing", "walkway",
                         "stop_line",     "carpark_area", "divider"};

// 400 x 100 px, local frame (no CRS), origin (0, 50) m: the road is rows 45..54 (y = 25 m).
void write_map(const fs::path& p, int bands = 6) {
  GDALAllRegister();
  char** opts = CSLSetNameValue(nullptr, "MAPPRIOR_TOKEN_PX", "16");
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
      p.c_str(), 400, 100, bands, GDT_Byte, nullptr);
  ASSERT_NE(ds, nullptr);
  double gt[6] = {0, 0.5, 0, 50, 0, -0.5};
  ds->SetGeoTransform(gt);
  ds->SetMetadata(opts);
  CSLDestroy(opts);
  std::vector<std::uint8_t> v(400 * 100, 0);
  for (int b = 0; b < bands; ++b) {
    std::fill(v.begin(), v.end(), 0);
    if (b == 0)
      for (int y = 45; y <= 54; ++y)
        for (int x = 0; x < 400; ++x) v[y * 400 + x] = 255;
    ASSERT_EQ(ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, 400, 100, v.data(), 400, 100,
                                                 GDT_Byte, 0, 0, nullptr),
              CE_None);
    if (b < 6) ds->GetRasterBand(b + 1)->SetDescription(kNames[b]);
  }
  GDALClose(ds);
}

void write_route(const fs::path& p, double length = 200) {
  std::ofstream(p) << "{\"type\":\"LineString\",\"coordinates\":[[0,25],[" << length << ",25]]}";
}

void write_dataset(const fs::path& dir) {
  fs::create_directories(dir);
  for (const char* name : {"train.mpw", "val.mpw"}) {
    mapprior::WindowDatasetWriter w(dir / name, mapprior::kNumClasses, 32, 32);
    std::vector<std::uint8_t> v(mapprior::kNumClasses * 32 * 32, 0);
    for (int i = 0; i < 12; ++i) {
      std::fill(v.begin(), v.end(), 0);
      for (int r = 10 + i % 4; r < 20 + i % 4; ++r)
        for (int c = 0; c < 32; ++c) v[r * 32 + c] = 1;
      w.append(v.data(), {});
    }
    w.close();
  }
}

struct Fixture {
  TempDir tmp;
  Fixture() {
    fs::create_directories(tmp / "gen");
    write_map(tmp / "gen" / "map.tif");
    write_route(tmp / "gen" / "route.geojson");
    write_dataset(tmp / "ds");
  }
  std::string map() const { return (tmp / "gen" / "map.tif").string(); }
  std::string data() const { return (tmp / "ds").string(); }
};

const char* kSmall = " --stride 16 --segment 100 --max-windows 0";

TEST(CliRealism, JsonAlongTheRouteBesideTheMap) {
  Fixture f;
  auto r = mapprior_test::run_cli(
      "eval realism --generated " + f.map() + " --data " + f.data() + kSmall + " --json", f.tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* k : {"mmd_linear", "mmd_rbf", "stats", "seam_score", "seam_interior", "floor",
                        "per_5km", "windows"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["mode"], "route");
  EXPECT_EQ(j["windows"]["generated"], 12);  // s0 = 0, 16, ..., 184
  EXPECT_EQ(j["windows"]["real"], 12);
  EXPECT_EQ(j["token_px"], 16);
  EXPECT_EQ(j["per_5km"].size(), 2u);
  EXPECT_EQ(j["floor"]["windows"]["train"], 12);
  EXPECT_TRUE(j["stats"]["generated"].contains("junctions_per_km"));
  // A binary map whose only edges run along rows 45 and 55, off the 16-px token rows: no jump
  // across any seam.
  EXPECT_DOUBLE_EQ(j["seam_score"].get<double>(), 0.0);

  auto t = mapprior_test::run_cli(
      "eval realism --generated " + f.map() + " --data " + f.data() + kSmall, f.tmp);
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("linear MMD"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("floor"), std::string::npos);
  EXPECT_NE(t.out.find("junctions per road km"), std::string::npos);

  auto g = mapprior_test::run_cli("eval realism --generated " + f.map() + " --data " + f.data() +
                                      " --grid --max-windows 0 --json",
                                  f.tmp);
  ASSERT_EQ(g.code, 0) << g.err;
  EXPECT_EQ(nlohmann::json::parse(g.out)["mode"], "grid");
}

TEST(CliRealism, BadInputsExitThreeWithAClearMessage) {
  Fixture f;
  auto expect_input_error = [&](const std::string& args, const std::string& says) {
    auto r = mapprior_test::run_cli("eval realism " + args + kSmall, f.tmp);
    EXPECT_EQ(r.code, 3) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << args << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  };
  expect_input_error("--generated " + (f.tmp / "nope.tif").string() + " --data " + f.data(),
                     "no such map");
  write_map(f.tmp / "three.tif", 3);
  write_route(f.tmp / "route.geojson");
  expect_input_error("--generated " + (f.tmp / "three.tif").string() + " --data " + f.data(),
                     "has 3 bands");
  fs::create_directories(f.tmp / "lonely");
  write_map(f.tmp / "lonely" / "map.tif");
  expect_input_error(
      "--generated " + (f.tmp / "lonely" / "map.tif").string() + " --data " + f.data(), "no route");
  write_route(f.tmp / "short.geojson", 10);
  expect_input_error("--generated " + f.map() + " --route " + (f.tmp / "short.geojson").string() +
                         " --data " + f.data(),
                     "shorter than one");
  expect_input_error("--generated " + f.map() + " --data " + (f.tmp / "nods").string(),
                     "no val.mpw");
  // Nothing was written beside the inputs.
  EXPECT_EQ(mapprior_test::count_entries(f.tmp / "gen"), 2);
}

}  // namespace
