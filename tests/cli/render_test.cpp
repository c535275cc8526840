// mapprior render end to end: outputs, georeference, options, and for each bad input the exit
// code, a message naming the file and the problem, and no output left behind.
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include <gdal_priv.h>
#include <gtest/gtest.h>

#include "cli_run.h"

namespace fs = std::filesystem;
using mapprior_test::kFixtures;
using mapprior_test::TempDir;

namespace {

using mapprior_test::CliRun;
CliRun run(const std::string& args, const TempDir& tmp) { return mapprior_test::run_cli(args, tmp); }
int entries(const fs::path& dir) { return mapprior_test::count_entries(dir); }

TEST(CliRender, WritesOverviewAndGeoTiff) {
  TempDir tmp;
  fs::path out = tmp / "out";
  CliRun r = run("render " + (kFixtures / "tiny_crossing.net.xml").string() + " --out " +
                  out.string() + " --json",
              tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(out / "overview.png"));
  EXPECT_TRUE(fs::is_regular_file(out / "map.tif"));
  EXPECT_EQ(entries(out), 2);  // no temporaries left
  EXPECT_NE(r.out.find("\"class_fractions\""), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("wrote"), std::string::npos) << r.err;  // timings per stage

  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen((out / "map.tif").c_str(), GA_ReadOnly));
  ASSERT_NE(ds, nullptr);
  EXPECT_EQ(ds->GetRasterCount(), 6);
  EXPECT_EQ(ds->GetRasterXSize(), 452);
  EXPECT_EQ(ds->GetRasterYSize(), 293);
  EXPECT_STREQ(ds->GetRasterBand(1)->GetDescription(), "drivable_area");
  EXPECT_STREQ(ds->GetRasterBand(6)->GetDescription(), "divider");
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  EXPECT_DOUBLE_EQ(gt[0], -13.0 + 1000.0);  // local origin + crs_offset (-netOffset)
  EXPECT_DOUBLE_EQ(gt[3], 133.0 + 2000.0);
  EXPECT_DOUBLE_EQ(gt[1], 0.5);
  ASSERT_NE(ds->GetSpatialRef(), nullptr);
  EXPECT_NE(std::string(ds->GetProjectionRef()).find("UTM"), std::string::npos);
  // Drivable at the WC lane centre (40.1, -1.6): col (40.1+13)/0.5, row (133+1.6)/0.5.
  std::uint8_t v = 0;
  ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Read, 106, 269, 1, 1, &v, 1, 1, GDT_Byte, 0, 0,
                                           nullptr),
            CE_None);
  EXPECT_EQ(v, 255);
  GDALClose(ds);
}

TEST(CliRender, ResolutionAndRebuildOptions) {
  TempDir tmp;
  CliRun r = run("render " + (kFixtures / "old_spacing.net.xml").string() + " --out " +
                  (tmp / "o").string() + " --resolution 1 --rebuild-sidewalks --max-side 64",
              tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen((tmp / "o/map.tif").c_str(), GA_ReadOnly));
  ASSERT_NE(ds, nullptr);
  double gt[6];
  ds->GetGeoTransform(gt);
  EXPECT_DOUBLE_EQ(gt[1], 1.0);
  EXPECT_TRUE(ds->GetProjectionRef() == nullptr || std::string(ds->GetProjectionRef()).empty());
  // The rebuilt net has sidewalks: band 3 (walkway) is not empty.
  int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h);
  ds->GetRasterBand(3)->RasterIO(GF_Read, 0, 0, w, h, px.data(), w, h, GDT_Byte, 0, 0, nullptr);
  EXPECT_GT(std::count(px.begin(), px.end(), 255), 100);
  GDALClose(ds);
  GDALDataset* png =
      static_cast<GDALDataset*>(GDALOpen((tmp / "o/overview.png").c_str(), GA_ReadOnly));
  ASSERT_NE(png, nullptr);
  EXPECT_LE(std::max(png->GetRasterXSize(), png->GetRasterYSize()), 64);
  GDALClose(png);
}

TEST(CliRender, MissingInput) {
  TempDir tmp;
  CliRun r = run("render " + (tmp / "nothere.net.xml").string() + " --out " + (tmp / "o").string(),
              tmp);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("nothere.net.xml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o"));
}

TEST(CliRender, MalformedXmlLeavesNoOutput) {
  TempDir tmp;
  CliRun r = run("render " + (kFixtures / "malformed.net.xml").string() + " --out " +
                  (tmp / "o").string(),
              tmp);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("malformed.net.xml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("malformed XML"), std::string::npos) << r.err;
  EXPECT_EQ(entries(tmp / "o"), 0);
}

TEST(CliRender, NetWithNoLanes) {
  TempDir tmp;
  CliRun r = run("render " + (kFixtures / "no_lanes.net.xml").string() + " --out " +
                  (tmp / "o").string(),
              tmp);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("no_lanes.net.xml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no lanes"), std::string::npos) << r.err;
  EXPECT_EQ(entries(tmp / "o"), 0);
}

TEST(CliRender, UnwritableOutputDirectory) {
  TempDir tmp;
  std::ofstream(tmp / "a_file") << "not a directory";
  fs::path out = tmp / "a_file" / "out";
  CliRun r = run("render " + (kFixtures / "tiny_crossing.net.xml").string() + " --out " +
                  out.string(),
              tmp);
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_NE(r.err.find("a_file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliRender, BadOptionValue) {
  TempDir tmp;
  CliRun r = run("render " + (kFixtures / "tiny_crossing.net.xml").string() + " --out " +
                  (tmp / "o").string() + " --resolution -1",
              tmp);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("resolution"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o/map.tif"));
}

}  // namespace

namespace {
TEST(CliRender, GeoTiffWithWrongBandCount) {
  TempDir tmp;
  GDALAllRegister();
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
      (tmp / "rgb.tif").c_str(), 64, 64, 3, GDT_Byte, nullptr);
  ASSERT_NE(ds, nullptr);
  GDALClose(ds);
  auto before = fs::file_size(tmp / "rgb.tif");
  CliRun r = run("render " + (tmp / "rgb.tif").string() + " --out " + (tmp / "o").string(), tmp);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("rgb.tif"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("3 bands"), std::string::npos) << r.err;
  EXPECT_EQ(entries(tmp / "o"), 0);
  EXPECT_EQ(fs::file_size(tmp / "rgb.tif"), before);  // input untouched
}
}  // namespace

namespace {
// --route-chain: DIR/route.geojson along the net's longest straight-on road chain (lon/lat, as
// the net has a CRS), beside map.tif, for eval realism; a source that is no SUMO net is refused
// before anything is written.
TEST(CliRender, RouteChainBesideTheMap) {
  TempDir tmp;
  fs::path out = tmp / "out";
  CliRun r = run("render " + (kFixtures / "tiny_crossing.net.xml").string() + " --out " +
                     out.string() + " --route-chain --json",
                 tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(entries(out), 3);
  std::ifstream in(out / "route.geojson");
  const std::string geojson((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(geojson.find("LineString"), std::string::npos) << geojson;
  EXPECT_NE(r.out.find("\"route_length_m\""), std::string::npos) << r.out;

  CliRun t = run("render " + (out / "map.tif").string() + " --out " + (tmp / "o2").string() +
                     " --route-chain",
                 tmp);
  EXPECT_EQ(t.code, 3) << t.err;
  EXPECT_NE(t.err.find("--route-chain needs a SUMO"), std::string::npos) << t.err;
  EXPECT_EQ(entries(tmp / "o2"), 0);
}
}  // namespace
