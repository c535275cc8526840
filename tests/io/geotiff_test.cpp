// GeoTIFF layer stacks: written by us, checked by reading back with GDAL itself.
#include "mapprior/io/geotiff.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <ogr_spatialref.h>

#include "mapprior/core/error.h"
#include "mapprior/core/version.h"
#include "mapprior/io/gdal_util.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {

const char* kUtm33 = "EPSG:25833";

// 40 x 30 px with one known pixel per class and the last column unmapped.
LayoutRaster sample_raster() {
  GeoReference g = GeoReference::local(-10.0, 7.5);
  g.crs = kUtm33;
  g.crs_offset = {390000.0, 5820000.0};
  LayoutRaster r(40, 30, g);
  for (int c = 0; c < kNumClasses; ++c) r.at(c, 2 + c, 3 + 2 * c) = 255;
  for (int y = 0; y < 30; ++y)
    for (int x = 10; x < 20; ++x) r.at(LayoutClass::kDrivable, y, x) = 255;
  r.valid().assign(r.plane_size(), 1);
  for (int y = 0; y < 30; ++y) r.valid()[y * 40 + 39] = 0;
  r.metadata["model"] = "mapprior-vq-v1";
  r.metadata["seed"] = "42";
  r.metadata["route"] = "berlin.geojson";
  r.metadata["MAPPRIOR_TOKEN_PX"] = "16";  // generate's tags use the prefix too
  r.metadata["MAPPRIOR_VERSION"] = "0.0.0-stale";  // reserved: the writer's own value wins
  return r;
}

struct Closer {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
std::unique_ptr<GDALDataset, Closer> open(const fs::path& p) {
  install_gdal_error_handler();
  return std::unique_ptr<GDALDataset, Closer>(
      GDALDataset::Open(p.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
}

std::vector<std::uint8_t> read_band(GDALDataset* ds, int b) {
  int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  std::vector<std::uint8_t> v(static_cast<std::size_t>(w) * h);
  EXPECT_EQ(ds->GetRasterBand(b)->RasterIO(GF_Read, 0, 0, w, h, v.data(), w, h, GDT_Byte, 0, 0,
                                           nullptr),
            CE_None);
  return v;
}

// Writes a GeoTIFF with GDAL directly, for reader tests on foreign files.
void write_foreign(const fs::path& p, int bands, GDALDataType type,
                   const std::function<double(int b, int x, int y)>& value,
                   const std::vector<std::string>& names = {}) {
  install_gdal_error_handler();
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
  GDALDataset* ds = drv->Create(p.c_str(), 8, 4, bands, type, nullptr);
  ASSERT_NE(ds, nullptr);
  double gt[6] = {1000.0, 0.5, 0.0, 2000.0, 0.0, -0.5};
  ds->SetGeoTransform(gt);
  for (int b = 0; b < bands; ++b) {
    std::vector<double> v(32);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 8; ++x) v[y * 8 + x] = value(b, x, y);
    ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, 8, 4, v.data(), 8, 4, GDT_Float64, 0, 0,
                                       nullptr);
    if (b < static_cast<int>(names.size())) ds->GetRasterBand(b + 1)->SetDescription(names[b].c_str());
  }
  GDALClose(ds);
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path());
  return out;
}

}  // namespace

TEST(GeoTiff, WrittenFileReadsBackWithGdal) {
  TempDir tmp;
  LayoutRaster r = sample_raster();
  write_geotiff(r, tmp / "map.tif");
  auto ds = open(tmp / "map.tif");
  ASSERT_TRUE(ds);
  EXPECT_EQ(ds->GetRasterXSize(), 40);
  EXPECT_EQ(ds->GetRasterYSize(), 30);
  ASSERT_EQ(ds->GetRasterCount(), 6);
  for (int b = 1; b <= 6; ++b) {
    EXPECT_EQ(ds->GetRasterBand(b)->GetDescription(), class_name(b - 1));
    EXPECT_EQ(ds->GetRasterBand(b)->GetRasterDataType(), GDT_Byte);
    int has = 0;
    EXPECT_EQ(ds->GetRasterBand(b)->GetNoDataValue(&has), 0.0);
    EXPECT_TRUE(has);
  }
  // Geotransform: west edge = -10 + 390000, north edge = 7.5 + 5820000, 0.5 m pixels.
  double gt[6];
  ASSERT_EQ(ds->GetGeoTransform(gt), CE_None);
  EXPECT_DOUBLE_EQ(gt[0], 389990.0);
  EXPECT_DOUBLE_EQ(gt[1], 0.5);
  EXPECT_DOUBLE_EQ(gt[3], 5820007.5);
  EXPECT_DOUBLE_EQ(gt[5], -0.5);
  ASSERT_NE(ds->GetSpatialRef(), nullptr);
  EXPECT_STREQ(ds->GetSpatialRef()->GetAuthorityCode(nullptr), "25833");
  // Layout and compression.
  int bx = 0, by = 0;
  ds->GetRasterBand(1)->GetBlockSize(&bx, &by);
  EXPECT_EQ(bx, 256);
  EXPECT_EQ(by, 256);
  EXPECT_STREQ(ds->GetMetadataItem("COMPRESSION", "IMAGE_STRUCTURE"), "DEFLATE");
  // Metadata tags.
  EXPECT_STREQ(ds->GetMetadataItem("model"), "mapprior-vq-v1");
  EXPECT_STREQ(ds->GetMetadataItem("seed"), "42");
  EXPECT_STREQ(ds->GetMetadataItem("route"), "berlin.geojson");
  EXPECT_STREQ(ds->GetMetadataItem("MAPPRIOR_VERSION"), MAPPRIOR_VERSION);
  EXPECT_STREQ(ds->GetMetadataItem("MAPPRIOR_PROBABILITY"), "0");
  // Values: the marked pixels, and nodata 0 plus mask 0 in the unmapped column.
  for (int c = 0; c < kNumClasses; ++c) {
    auto v = read_band(ds.get(), c + 1);
    EXPECT_EQ(v[(2 + c) * 40 + 3 + 2 * c], 255) << class_name(c);
    int on = 0;
    for (auto x : v) on += x == 255;
    EXPECT_EQ(on, c == 0 ? 1 + 300 : 1) << class_name(c);
  }
  EXPECT_EQ(ds->GetRasterBand(1)->GetMaskFlags(), GMF_PER_DATASET);
  std::vector<std::uint8_t> m(1200);
  ds->GetRasterBand(1)->GetMaskBand()->RasterIO(GF_Read, 0, 0, 40, 30, m.data(), 40, 30, GDT_Byte,
                                                0, 0, nullptr);
  EXPECT_EQ(m[5 * 40 + 39], 0);
  EXPECT_EQ(m[5 * 40 + 38], 255);
  EXPECT_EQ(m[0], 255);  // an absent-class pixel is still mapped
}

TEST(GeoTiff, RoundTripKeepsEverything) {
  TempDir tmp;
  LayoutRaster r = sample_raster();
  write_geotiff(r, tmp / "map.tif");
  LayoutRaster b = read_geotiff(tmp / "map.tif");
  ASSERT_EQ(b.width(), 40);
  ASSERT_EQ(b.height(), 30);
  EXPECT_EQ(b.data(), r.data());
  EXPECT_EQ(b.valid(), r.valid());
  EXPECT_FALSE(b.is_probability);
  EXPECT_DOUBLE_EQ(b.geo.origin_x, -10.0);
  EXPECT_DOUBLE_EQ(b.geo.origin_y, 7.5);
  EXPECT_DOUBLE_EQ(b.geo.crs_offset.x(), 390000.0);
  EXPECT_DOUBLE_EQ(b.geo.resolution, 0.5);
  EXPECT_TRUE(same_crs(b.geo.crs, kUtm33));
  EXPECT_EQ(b.metadata.at("model"), "mapprior-vq-v1");
  EXPECT_EQ(b.metadata.count("MAPPRIOR_VERSION"), 0u);
  EXPECT_EQ(b.metadata.at("MAPPRIOR_TOKEN_PX"), "16");
}

TEST(GeoTiff, ProbabilityRasterIsFlaggedAndKeepsValues) {
  TempDir tmp;
  LayoutRaster r(16, 16, GeoReference::local(0, 8));
  r.is_probability = true;
  for (std::size_t i = 0; i < r.data().size(); ++i) r.data()[i] = static_cast<std::uint8_t>(i % 256);
  write_geotiff(r, tmp / "p.tif");
  auto ds = open(tmp / "p.tif");
  EXPECT_STREQ(ds->GetMetadataItem("MAPPRIOR_PROBABILITY"), "1");
  EXPECT_EQ(ds->GetRasterBand(1)->GetMaskFlags(), GMF_ALL_VALID);  // no mask: all mapped
  ds.reset();
  LayoutRaster b = read_geotiff(tmp / "p.tif");
  EXPECT_TRUE(b.is_probability);
  EXPECT_EQ(b.data(), r.data());
  EXPECT_TRUE(b.valid().empty());
}

TEST(GeoTiff, ProjStringCrsIsWritten) {
  TempDir tmp;
  LayoutRaster r(8, 8, GeoReference::local(0, 4));
  r.geo.crs = "+proj=tmerc +lat_0=52.52 +lon_0=13.40 +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m";
  write_geotiff(r, tmp / "t.tif");
  auto ds = open(tmp / "t.tif");
  ASSERT_NE(ds->GetSpatialRef(), nullptr);
  EXPECT_NEAR(ds->GetSpatialRef()->GetProjParm(SRS_PP_CENTRAL_MERIDIAN), 13.40, 1e-9);
  EXPECT_NEAR(ds->GetSpatialRef()->GetProjParm(SRS_PP_LATITUDE_OF_ORIGIN), 52.52, 1e-9);
}

TEST(GeoTiff, BadCrsIsAnInputError) {
  TempDir tmp;
  LayoutRaster r(8, 8);
  r.geo.crs = "not a crs";
  EXPECT_THROW(write_geotiff(r, tmp / "t.tif"), InputError);
  EXPECT_TRUE(files_in(tmp.path).empty());
}

TEST(GeoTiff, SeparateWritesOneFilePerClass) {
  TempDir tmp;
  LayoutRaster r = sample_raster();
  GeoTiffOptions o;
  o.separate = true;
  write_geotiff(r, tmp / "map.tif", o);
  auto paths = separate_geotiff_paths(tmp / "map.tif");
  ASSERT_EQ(paths.size(), 6u);
  EXPECT_EQ(paths[2].filename(), "map_walkway.tif");
  EXPECT_EQ(files_in(tmp.path).size(), 6u);  // no temporaries, no stack file
  for (int c = 0; c < kNumClasses; ++c) {
    auto ds = open(paths[c]);
    ASSERT_TRUE(ds) << paths[c];
    ASSERT_EQ(ds->GetRasterCount(), 1);
    EXPECT_EQ(ds->GetRasterBand(1)->GetDescription(), class_name(c));
    EXPECT_STREQ(ds->GetMetadataItem("MAPPRIOR_CLASS"), class_name(c).c_str());
    auto v = read_band(ds.get(), 1);
    EXPECT_EQ(v[(2 + c) * 40 + 3 + 2 * c], 255);
  }
}

TEST(GeoTiff, CogPassesGdalValidator) {
  TempDir tmp;
  // Big enough for overviews (COG makes them down to one tile).
  LayoutRaster r(1100, 700, GeoReference::local(0, 350));
  r.geo.crs = kUtm33;
  for (int y = 0; y < 700; ++y)
    for (int x = 0; x < 1100; ++x) {
      r.at(LayoutClass::kDrivable, y, x) = (x / 37 + y / 53) % 2 ? 255 : 0;
      r.at(LayoutClass::kDivider, y, x) = (x % 100 == 0) ? 255 : 0;
    }
  r.valid().assign(r.plane_size(), 1);
  for (int y = 0; y < 50; ++y)  // unmapped rows hold no classes (read_geotiff zeroes them)
    for (int x = 0; x < 1100; ++x) {
      r.valid()[y * 1100 + x] = 0;
      for (int c = 0; c < kNumClasses; ++c) r.at(c, y, x) = 0;
    }
  GeoTiffOptions o;
  o.cog = true;
  write_geotiff(r, tmp / "cog.tif", o);
  EXPECT_EQ(files_in(tmp.path).size(), 1u);  // the intermediate GTiff is gone
  auto ds = open(tmp / "cog.tif");
  ASSERT_TRUE(ds);
  EXPECT_STREQ(ds->GetMetadataItem("LAYOUT", "IMAGE_STRUCTURE"), "COG");
  EXPECT_GE(ds->GetRasterBand(1)->GetOverviewCount(), 1);
  EXPECT_EQ(ds->GetRasterBand(2)->GetDescription(), class_name(1));
  EXPECT_STREQ(ds->GetMetadataItem("MAPPRIOR_VERSION"), MAPPRIOR_VERSION);
  ds.reset();
  LayoutRaster b = read_geotiff(tmp / "cog.tif");
  EXPECT_EQ(b.data(), r.data());
  EXPECT_EQ(b.valid(), r.valid());

  if (std::system("/usr/bin/python3 -c 'import osgeo_utils.samples."
                  "validate_cloud_optimized_geotiff' 2>/dev/null") != 0)
    GTEST_SKIP() << "python3-gdal is not installed; COG validator not run";
  std::string cmd = "/usr/bin/python3 -m osgeo_utils.samples.validate_cloud_optimized_geotiff " +
                    (tmp / "cog.tif").string() + " > " + (tmp / "v.txt").string() + " 2>&1";
  int rc = std::system(cmd.c_str());
  std::ifstream in(tmp / "v.txt");
  std::string report((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(rc, 0) << report;
  EXPECT_NE(report.find("is a valid cloud optimized GeoTIFF"), std::string::npos) << report;
}

TEST(GeoTiff, WrongBandCountNamesFileAndClasses) {
  TempDir tmp;
  write_foreign(tmp / "rgb.tif", 3, GDT_Byte, [](int, int, int) { return 0.0; });
  try {
    read_geotiff(tmp / "rgb.tif");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("rgb.tif"), std::string::npos) << m;
    EXPECT_NE(m.find("has 3 bands, need 6 (drivable_area, ped_crossing, walkway"),
              std::string::npos)
        << m;
  }
}

TEST(GeoTiff, MissingFileIsAnInputError) {
  TempDir tmp;
  EXPECT_THROW(read_geotiff(tmp / "nope.tif"), InputError);
  std::ofstream(tmp / "junk.tif") << "not a tiff";
  EXPECT_THROW(read_geotiff(tmp / "junk.tif"), InputError);
}

TEST(GeoTiff, FloatProbabilitiesAreScaled) {
  TempDir tmp;
  write_foreign(tmp / "f.tif", 6, GDT_Float32,
                [](int b, int x, int y) { return (b == 2 && x == 1 && y == 2) ? 0.5 : 0.0; });
  LayoutRaster r = read_geotiff(tmp / "f.tif");
  EXPECT_TRUE(r.is_probability);
  EXPECT_EQ(r.at(LayoutClass::kWalkway, 2, 1), 128);  // round(0.5 * 255)
  EXPECT_DOUBLE_EQ(r.geo.origin_x, 1000.0);
  EXPECT_DOUBLE_EQ(r.geo.origin_y, 2000.0);
}

TEST(GeoTiff, FloatOutOfRangeOrNanIsAnInputError) {
  TempDir tmp;
  write_foreign(tmp / "big.tif", 6, GDT_Float32,
                [](int b, int x, int) { return (b == 4 && x == 3) ? 1.5 : 0.0; });
  try {
    read_geotiff(tmp / "big.tif");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("carpark_area"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[0, 1]"), std::string::npos) << e.what();
  }
  write_foreign(tmp / "nan.tif", 6, GDT_Float32,
                [](int b, int, int) { return b == 0 ? std::nan("") : 0.0; });
  EXPECT_THROW(read_geotiff(tmp / "nan.tif"), InputError);
}

TEST(GeoTiff, BandsAreMatchedByDescription) {
  TempDir tmp;
  // Bands in reverse class order, each holding its band number * 40.
  std::vector<std::string> names;
  for (int c = 5; c >= 0; --c) names.push_back(class_name(c));
  write_foreign(tmp / "rev.tif", 6, GDT_Byte, [](int b, int, int) { return b == 0 ? 255 : 0; },
                names);
  LayoutRaster r = read_geotiff(tmp / "rev.tif");
  EXPECT_EQ(r.at(LayoutClass::kDivider, 0, 0), 255);  // band 1 is described "divider"
  EXPECT_EQ(r.at(LayoutClass::kDrivable, 0, 0), 0);
  // Without descriptions: by order.
  write_foreign(tmp / "ord.tif", 6, GDT_Byte, [](int b, int, int) { return b == 0 ? 255 : 0; });
  LayoutRaster o = read_geotiff(tmp / "ord.tif");
  EXPECT_EQ(o.at(LayoutClass::kDrivable, 0, 0), 255);
  EXPECT_FALSE(o.is_probability);
}

TEST(GeoTiff, ZeroOneMasksAreScaled) {
  TempDir tmp;
  write_foreign(tmp / "01.tif", 6, GDT_Byte, [](int b, int x, int) { return b == 1 && x < 2; });
  LayoutRaster r = read_geotiff(tmp / "01.tif");
  EXPECT_FALSE(r.is_probability);
  EXPECT_EQ(r.at(LayoutClass::kPedCrossing, 0, 1), 255);
  EXPECT_EQ(r.at(LayoutClass::kPedCrossing, 0, 2), 0);
}

TEST(GeoTiff, UnwritableDirectoryLeavesNoFile) {
  if (::geteuid() == 0) {
    // root ignores permissions: use a path under a regular file instead.
    TempDir tmp;
    std::ofstream(tmp / "file") << "x";
    EXPECT_THROW(write_geotiff(sample_raster(), tmp / "file" / "map.tif"), OutputError);
    EXPECT_EQ(files_in(tmp.path).size(), 1u);
    return;
  }
  TempDir tmp;
  fs::create_directories(tmp / "ro");
  ::chmod((tmp / "ro").c_str(), 0555);
  EXPECT_THROW(write_geotiff(sample_raster(), tmp / "ro" / "map.tif"), OutputError);
  EXPECT_TRUE(files_in(tmp / "ro").empty());
  ::chmod((tmp / "ro").c_str(), 0755);
}

TEST(GeoTiff, FailedWriteKeepsTheOldFile) {
  TempDir tmp;
  LayoutRaster r = sample_raster();
  write_geotiff(r, tmp / "map.tif");
  auto before = fs::file_size(tmp / "map.tif");
  LayoutRaster bad = r;
  bad.geo.crs = "garbage";
  EXPECT_THROW(write_geotiff(bad, tmp / "map.tif"), InputError);
  EXPECT_EQ(fs::file_size(tmp / "map.tif"), before);
  EXPECT_EQ(files_in(tmp.path).size(), 1u);
}

TEST(GeoTiff, EmptyRasterAndBadOptionsAreInputErrors) {
  TempDir tmp;
  EXPECT_THROW(write_geotiff(LayoutRaster(), tmp / "e.tif"), InputError);
  GeoTiffOptions o;
  o.tile_size = 100;
  EXPECT_THROW(write_geotiff(sample_raster(), tmp / "e.tif", o), InputError);
  EXPECT_TRUE(files_in(tmp.path).empty());
}
