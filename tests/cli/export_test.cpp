// mapprior export end to end: the outputs, and for each bad input named in issue 4 the exit code,
// the message and that no output files are left.
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>

#include <gdal_priv.h>
#include <gtest/gtest.h>

#include "cli_run.h"

namespace fs = std::filesystem;
using mapprior_test::TempDir;

namespace {

const char* kNames[6] = {"drivable_area", "ped_crossing", "walkway",
                         "stop_line",     "carpark_area", "divider"};

// A 300 x 200 px (150 m x 100 m) map in UTM 33N with a road along row 100; `bands` bands.
void write_map(const fs::path& p, int bands = 6, bool empty = false) {
  GDALAllRegister();
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
      p.c_str(), 300, 200, bands, GDT_Byte, nullptr);
  ASSERT_NE(ds, nullptr);
  double gt[6] = {390000, 0.5, 0, 5820100, 0, -0.5};
  ds->SetGeoTransform(gt);
  OGRSpatialReference srs;
  srs.importFromEPSG(25833);
  ds->SetSpatialRef(&srs);
  std::vector<std::uint8_t> v(300 * 200, 0);
  for (int b = 0; b < bands; ++b) {
    std::fill(v.begin(), v.end(), 0);
    if (!empty && b == 0)
      for (int y = 90; y < 110; ++y)
        for (int x = 0; x < 300; ++x) v[y * 300 + x] = 255;
    ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, 300, 200, v.data(), 300, 200, GDT_Byte, 0,
                                       0, nullptr);
    if (b < 6) ds->GetRasterBand(b + 1)->SetDescription(kNames[b]);
  }
  GDALClose(ds);
}

// Route along the road, in map CRS metres.
void write_route(const fs::path& p, double dx = 0) {
  std::ofstream(p) << "{\"type\":\"LineString\",\"coordinates\":[[" << 390010 + dx
                   << ",5820050],[" << 390140 + dx << ",5820050]]}";
}

using CliResult = mapprior_test::CliRun;
CliResult run(const std::string& args, const TempDir& tmp) {
  return mapprior_test::run_cli(args, tmp);
}

// Walks GIF blocks (no giflib here): frame count and the delay of every frame, in 1/100 s.
std::vector<int> gif_delays(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<unsigned char> b((std::istreambuf_iterator<char>(in)), {});
  std::vector<int> delays;
  if (b.size() < 13 || std::string(b.begin(), b.begin() + 6) != "GIF89a") return delays;
  std::size_t i = 13;
  if (b[10] & 0x80) i += 3u << ((b[10] & 7) + 1);  // global colour table
  int delay = -1;
  auto skip_blocks = [&] {
    while (i < b.size() && b[i]) i += b[i] + 1u;
    ++i;
  };
  while (i < b.size()) {
    if (b[i] == 0x3B) break;  // trailer
    if (b[i] == 0x21) {       // extension
      if (b[i + 1] == 0xF9) delay = b[i + 4] | (b[i + 5] << 8);
      i += 2;
      skip_blocks();
    } else if (b[i] == 0x2C) {  // image
      unsigned char flags = b[i + 9];
      i += 10;
      if (flags & 0x80) i += 3u << ((flags & 7) + 1);
      ++i;  // LZW minimum code size
      skip_blocks();
      delays.push_back(delay);
    } else {
      break;
    }
  }
  return delays;
}

int count_entries(const fs::path& d) {
  if (!fs::exists(d)) return 0;
  int n = 0;
  for (auto it = fs::recursive_directory_iterator(d); it != fs::recursive_directory_iterator(); ++it)
    ++n;
  return n;
}

}  // namespace

TEST(ExportCli, WritesAllFormats) {
  TempDir tmp;
  write_map(tmp / "map.tif");
  write_route(tmp / "route.geojson");
  CliResult r = run("export --in " + (tmp / "map.tif").string() + " --route " +
                  (tmp / "route.geojson").string() +
                  " --formats geotiff,png,gif,gltf --cog --strip-length 50 --frame-step 10 "
                  "--frame-delay 5 --max-frames 8 --frame-size 64 --json --out " +
                  (tmp / "out").string(),
              tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"map.tif", "overview.png", "flythrough.gif", "map.glb", "route.geojson",
                        "strips/strip_000.png", "strips/strip_002.png"})
    EXPECT_TRUE(fs::exists(tmp / "out" / f)) << f;
  EXPECT_FALSE(fs::exists(tmp / "out" / "strips" / "strip_003.png"));  // 130 m / 50 m = 3 strips
  // GIF: 130 m every 10 m = 14 positions, capped to 8, 5 cs each.
  std::vector<int> delays = gif_delays(tmp / "out" / "flythrough.gif");
  EXPECT_EQ(delays, std::vector<int>(8, 5));
  // No staging directory left behind.
  for (const auto& e : fs::directory_iterator(tmp / "out"))
    EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
  GDALDataset* ds = GDALDataset::Open((tmp / "out" / "map.tif").c_str(), GDAL_OF_RASTER);
  ASSERT_NE(ds, nullptr);
  EXPECT_STREQ(ds->GetMetadataItem("LAYOUT", "IMAGE_STRUCTURE"), "COG");
  EXPECT_STREQ(ds->GetMetadataItem("route"), "route.geojson");
  GDALClose(ds);
}

TEST(ExportCli, UnknownFormat) {
  TempDir tmp;
  write_map(tmp / "map.tif");
  CliResult r = run("export --in " + (tmp / "map.tif").string() + " --formats geotiff,obj --out " +
                  (tmp / "out").string(),
              tmp);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("unknown export format 'obj'"), std::string::npos) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
}

TEST(ExportCli, RouteOutsideTheRaster) {
  TempDir tmp;
  write_map(tmp / "map.tif");
  write_route(tmp / "far.geojson", 50000);
  CliResult r = run("export --in " + (tmp / "map.tif").string() + " --route " +
                  (tmp / "far.geojson").string() + " --formats geotiff,png --out " +
                  (tmp / "out").string(),
              tmp);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("far.geojson: the route lies outside the map"), std::string::npos) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
}

TEST(ExportCli, EmptyRaster) {
  TempDir tmp;
  write_map(tmp / "empty.tif", 6, true);
  CliResult r = run("export --in " + (tmp / "empty.tif").string() + " --formats geotiff --out " +
                  (tmp / "out").string(),
              tmp);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("empty.tif: the map is empty"), std::string::npos) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
}

TEST(ExportCli, WrongBandCount) {
  TempDir tmp;
  write_map(tmp / "rgb.tif", 3);
  CliResult r = run("export --in " + (tmp / "rgb.tif").string() + " --formats geotiff --out " +
                  (tmp / "out").string(),
              tmp);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("rgb.tif: has 3 bands, need 6 (drivable_area"), std::string::npos) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
}

TEST(ExportCli, UnwritableDirectory) {
  TempDir tmp;
  write_map(tmp / "map.tif");
  std::ofstream(tmp / "file") << "x";  // a path under a regular file cannot be created, even by root
  CliResult r = run("export --in " + (tmp / "map.tif").string() + " --formats geotiff,png --out " +
                  (tmp / "file" / "out").string(),
              tmp);
  EXPECT_EQ(r.code, 4);
  EXPECT_NE(r.err.find("cannot create output directory"), std::string::npos) << r.err;
  EXPECT_EQ(fs::file_size(tmp / "file"), 1u);
}

TEST(ExportCli, FailureMidwayLeavesNothing) {
  TempDir tmp;
  write_map(tmp / "map.tif");
  // gif without a route fails after the options pass: nothing may appear.
  CliResult r = run("export --in " + (tmp / "map.tif").string() + " --formats geotiff,gif --out " +
                  (tmp / "out").string(),
              tmp);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("needs a route"), std::string::npos) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
  EXPECT_FALSE(fs::exists(tmp / "out"));
}
