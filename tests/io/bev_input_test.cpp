// BEV inputs of refine: .npy bytes built by hand, GeoTIFFs made with GDAL's C API, and files
// written by numpy and osgeo.gdal (tests/fixtures/bev/make_outside_inputs.py) when available.
#include "mapprior/io/bev_input.h"

#include "mapprior/core/error.h"
#include "mapprior/io/gdal_util.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <set>

#include "mapprior_test/test_paths.h"
#include <gdal.h>
#include <gtest/gtest.h>
#include <ogr_srs_api.h>

using namespace mapprior;
using mapprior_test::TempDir;

namespace {

// A hand-checkable value per class, row and column: 0.cRX, e.g. class 2 row 1 column 3 = 0.213.
float value(int c, int row, int col) { return (c * 100 + row * 10 + col) / 1000.0f; }

std::vector<float> planes(int h, int w) {
  std::vector<float> v;
  for (int c = 0; c < kNumClasses; ++c)
    for (int r = 0; r < h; ++r)
      for (int x = 0; x < w; ++x) v.push_back(value(c, r, x));
  return v;
}

std::string float_bytes(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
}

// The bytes of a .npy file: magic, version, little-endian header length, the dict padded
// with spaces to end in '\n', then `data`.
std::string npy_bytes(int major, const std::string& dict, const std::string& data) {
  std::string header = dict + std::string(7, ' ') + "\n";
  std::string s = std::string("\x93NUMPY", 6) + static_cast<char>(major) + '\0';
  const std::size_t n = header.size();
  for (int k = 0; k < (major == 1 ? 2 : 4); ++k) s += static_cast<char>((n >> (8 * k)) & 0xff);
  return s + header + data;
}

std::string dict(const std::string& shape, const std::string& descr = "<f4",
                 const std::string& fortran = "False") {
  return "{'descr': '" + descr + "', 'fortran_order': " + fortran + ", 'shape': " + shape + ", }";
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

// read_bev_input(p) must throw InputError whose message names the file and every word; the
// file and its directory must be unchanged afterwards. Returns the message.
std::string expect_rejected(const fs::path& p, const std::vector<std::string>& words) {
  const std::string before = read_bytes(p);
  const std::set<std::string> files = listing(p.parent_path());
  std::string msg;
  try {
    read_bev_input(p);
    ADD_FAILURE() << p << " was accepted";
  } catch (const InputError& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  for (const auto& w : words)
    EXPECT_NE(msg.find(w), std::string::npos) << "'" << w << "' in " << msg;
  EXPECT_EQ(read_bytes(p), before) << "the input was modified";
  EXPECT_EQ(listing(p.parent_path()), files) << "a side file appeared";
  return msg;
}

void expect_planes(const BevProbabilities& y, int h, int w) {
  ASSERT_EQ(y.width, w);
  ASSERT_EQ(y.height, h);
  ASSERT_EQ(y.data.size(), static_cast<std::size_t>(kNumClasses) * h * w);
  for (int c = 0; c < kNumClasses; ++c)
    for (int r = 0; r < h; ++r)
      for (int x = 0; x < w; ++x)
        ASSERT_EQ(y.at(c, r, x), value(c, r, x)) << c << " " << r << " " << x;
}

// A GeoTIFF written with GDAL's C API, as an outside tool would: no band descriptions, no
// mapprior tags. fill(b, row, col) gives band b's (0-based) value.
void write_outside_tif(const fs::path& p, int bands, GDALDataType type, int w, int h,
                       const std::function<double(int, int, int)>& fill,
                       const double* nodata = nullptr) {
  install_gdal_error_handler();
  GDALDriverH drv = GDALGetDriverByName("GTiff");
  ASSERT_NE(drv, nullptr);
  GDALDatasetH ds = GDALCreate(drv, p.c_str(), w, h, bands, type, nullptr);
  ASSERT_NE(ds, nullptr);
  double gt[6] = {389000.0, 0.5, 0.0, 5820100.0, 0.0, -0.5};  // UTM 33N, 0.5 m north-up
  GDALSetGeoTransform(ds, gt);
  OGRSpatialReferenceH srs = OSRNewSpatialReference(nullptr);
  OSRImportFromEPSG(srs, 32633);
  GDALSetSpatialRef(ds, srs);
  OSRDestroySpatialReference(srs);
  std::vector<double> row(w);
  for (int b = 0; b < bands; ++b) {
    GDALRasterBandH band = GDALGetRasterBand(ds, b + 1);
    if (nodata) GDALSetRasterNoDataValue(band, *nodata);
    for (int r = 0; r < h; ++r) {
      for (int x = 0; x < w; ++x) row[x] = fill(b, r, x);
      ASSERT_EQ(GDALRasterIO(band, GF_Write, 0, r, w, 1, row.data(), w, 1, GDT_Float64, 0, 0),
                CE_None);
    }
  }
  GDALClose(ds);
}

// --------------------------------------------------------------------------- .npy

TEST(BevNpy, RoundTripThroughWriteNpy) {
  TempDir tmp;
  const std::vector<float> v = planes(4, 5);
  write_npy(tmp / "y.npy", v.data(), {6, 4, 5});
  const std::string bytes = read_bytes(tmp / "y.npy");
  // np.save's layout: format 1.0, the data starts 64-byte aligned.
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  EXPECT_EQ(bytes.size(), 128u + v.size() * 4);
  EXPECT_NE(bytes.find("'shape': (6, 4, 5), }"), std::string::npos);
  EXPECT_EQ(bytes[127], '\n');

  BevProbabilities y = read_bev_input(tmp / "y.npy");
  expect_planes(y, 4, 5);
  EXPECT_FALSE(y.georeferenced);
  // A local frame at 0.5 m/px whose south-west corner is (0, 0): 4 rows = 2 m.
  EXPECT_DOUBLE_EQ(y.geo.origin_x, 0.0);
  EXPECT_DOUBLE_EQ(y.geo.origin_y, 2.0);
  EXPECT_DOUBLE_EQ(y.geo.resolution, 0.5);
  EXPECT_TRUE(y.geo.crs.empty());
  EXPECT_EQ(listing(tmp.path), std::set<std::string>{"y.npy"});  // no temporary left behind
}

TEST(BevNpy, WriteNpyShapesAsPythonWritesThem) {
  TempDir tmp;
  float one = 0.5f;
  write_npy(tmp / "a.npy", &one, {1});
  EXPECT_NE(read_bytes(tmp / "a.npy").find("'shape': (1,), }"), std::string::npos);
  write_npy(tmp / "s.npy", &one, {});
  EXPECT_NE(read_bytes(tmp / "s.npy").find("'shape': (), }"), std::string::npos);
  EXPECT_THROW(write_npy(tmp / "n.npy", nullptr, {6, 2, 2}), InputError);
  EXPECT_THROW(write_npy(tmp / "no" / "dir.npy", &one, {1}), OutputError);
}

TEST(BevNpy, HandBuiltVersion1Header) {
  TempDir tmp;
  write_bytes(tmp / "v1.npy", npy_bytes(1, dict("(6, 2, 3)"), float_bytes(planes(2, 3))));
  BevProbabilities y = read_bev_input(tmp / "v1.npy");
  expect_planes(y, 2, 3);
  EXPECT_FLOAT_EQ(y.at(LayoutClass::kWalkway, 1, 2), 0.212f);
}

TEST(BevNpy, HandBuiltVersion2And3Headers) {
  TempDir tmp;
  // Double quotes, another key order, no trailing comma, Python 2 longs: all valid literals.
  const std::string d = "{\"shape\": (6L, 3L, 2L), \"fortran_order\": False, \"descr\": \"<f4\"}";
  write_bytes(tmp / "v2.npy", npy_bytes(2, d, float_bytes(planes(3, 2))));
  expect_planes(read_bev_input(tmp / "v2.npy"), 3, 2);
  write_bytes(tmp / "v3.npy", npy_bytes(3, dict("(6, 3, 2)"), float_bytes(planes(3, 2))));
  expect_planes(read_bev_input(tmp / "v3.npy"), 3, 2);
}

TEST(BevNpy, BatchOfOneIsAccepted) {
  TempDir tmp;
  write_bytes(tmp / "b.npy", npy_bytes(1, dict("(1, 6, 2, 4)"), float_bytes(planes(2, 4))));
  expect_planes(read_bev_input(tmp / "b.npy"), 2, 4);
  // A bigger batch is not one frame.
  write_bytes(tmp / "b2.npy", npy_bytes(1, dict("(2, 6, 1, 1)"), std::string(48, '\0')));
  expect_rejected(tmp / "b2.npy", {"(2, 6, 1, 1)", "[1, 6, H, W]"});
}

TEST(BevNpy, ClampsWithinToleranceOnly) {
  TempDir tmp;
  std::vector<float> v(6, 0.25f);
  v[0] = 1.0f + 5e-7f;
  v[1] = -5e-7f;
  write_npy(tmp / "t.npy", v.data(), {6, 1, 1});
  BevProbabilities y = read_bev_input(tmp / "t.npy");
  EXPECT_EQ(y.data[0], 1.0f);
  EXPECT_EQ(y.data[1], 0.0f);
  EXPECT_EQ(y.data[2], 0.25f);
}

TEST(BevNpy, WrongDtypeNamesItAndTheConversion) {
  TempDir tmp;
  write_bytes(tmp / "f8.npy", npy_bytes(1, dict("(6, 1, 1)", "<f8"), std::string(48, '\0')));
  expect_rejected(tmp / "f8.npy", {"'<f8'", "float64", "float32", "arr.astype(np.float32)"});
  write_bytes(tmp / "be.npy", npy_bytes(1, dict("(6, 1, 1)", ">f4"), std::string(24, '\0')));
  expect_rejected(tmp / "be.npy", {"big-endian float32", "astype('<f4')"});
  write_bytes(tmp / "u1.npy", npy_bytes(1, dict("(6, 1, 1)", "|u1"), std::string(6, '\0')));
  expect_rejected(tmp / "u1.npy", {"uint8", "/ 255"});
  write_bytes(tmp / "rec.npy",
              npy_bytes(1, "{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (6,), }",
                        std::string(24, '\0')));
  expect_rejected(tmp / "rec.npy", {"structured"});
}

// Found by fuzz/npy_fuzz.cpp: describing a dtype such as '<f501283891' for the message computed
// 501283891 * 8 in int (UBSan: signed overflow).
TEST(BevNpy, AbsurdDtypeSizeIsNamedWithoutOverflow) {
  TempDir tmp;
  write_bytes(tmp / "big.npy",
              npy_bytes(1, dict("(6, 1, 1)", "<f501283891"), std::string(24, '\0')));
  expect_rejected(tmp / "big.npy", {"'<f501283891'"});
}

TEST(BevNpy, FortranOrderRejected) {
  TempDir tmp;
  write_bytes(tmp / "f.npy",
              npy_bytes(1, dict("(6, 2, 3)", "<f4", "True"), float_bytes(planes(2, 3))));
  expect_rejected(tmp / "f.npy", {"Fortran", "np.ascontiguousarray"});
}

TEST(BevNpy, WrongBandCountOrLayoutRejected) {
  TempDir tmp;
  std::vector<float> three(3 * 200 * 200, 0.5f);
  write_npy(tmp / "rgb.npy", three.data(), {3, 200, 200});
  expect_rejected(tmp / "rgb.npy",
                  {"expected 6 class planes [6, H, W]", "found shape (3, 200, 200)"});
  std::vector<float> hwc(4 * 5 * 6, 0.5f);
  write_npy(tmp / "hwc.npy", hwc.data(), {4, 5, 6});
  expect_rejected(tmp / "hwc.npy", {"(4, 5, 6)", "channels-last", "transpose(2, 0, 1)"});
  write_npy(tmp / "2d.npy", hwc.data(), {6, 20});
  expect_rejected(tmp / "2d.npy", {"(6, 20)"});
}

TEST(BevNpy, MalformedFilesRejected) {
  TempDir tmp;
  write_bytes(tmp / "empty.npy", "");
  expect_rejected(tmp / "empty.npy", {"empty", "0 bytes"});
  write_bytes(tmp / "magic.npy", "not a numpy file at all, just text\n");
  expect_rejected(tmp / "magic.npy", {"bad magic", "np.save"});
  write_bytes(tmp / "short.npy", std::string("\x93NUMPY\x01", 7));
  expect_rejected(tmp / "short.npy", {"truncated", "header"});
  std::string head = npy_bytes(1, dict("(6, 2, 3)"), "");
  write_bytes(tmp / "cut_header.npy", head.substr(0, 30));
  expect_rejected(tmp / "cut_header.npy", {"truncated", "header"});
  const std::string data = float_bytes(planes(2, 3));
  write_bytes(tmp / "cut_data.npy", npy_bytes(1, dict("(6, 2, 3)"), data.substr(0, 100)));
  expect_rejected(tmp / "cut_data.npy", {"truncated", "144 bytes", "100"});
  write_bytes(tmp / "extra.npy", npy_bytes(1, dict("(6, 2, 3)"), data + "junk"));
  expect_rejected(tmp / "extra.npy", {"4 bytes after the data"});
  write_bytes(tmp / "dict.npy", npy_bytes(1, "{'descr': '<f4', 'shape': (6, 2, 3)", data));
  expect_rejected(tmp / "dict.npy", {"malformed .npy header"});
  write_bytes(tmp / "key.npy", npy_bytes(1, "{'descr': '<f4', 'shape': (6, 2, 3), }", data));
  expect_rejected(tmp / "key.npy", {"malformed .npy header", "fortran_order"});
  write_bytes(tmp / "v9.npy", std::string("\x93NUMPY\x09\x00\x10\x00", 10) + std::string(16, ' '));
  expect_rejected(tmp / "v9.npy", {"version 9.0", "not supported"});
  write_bytes(tmp / "a.npz", std::string("PK\x03\x04", 4) + std::string(60, '\0'));
  expect_rejected(tmp / "a.npz", {"np.savez", "np.save"});
}

TEST(BevNpy, SizesRejected) {
  TempDir tmp;
  write_bytes(tmp / "h0.npy", npy_bytes(1, dict("(6, 0, 200)"), ""));
  expect_rejected(tmp / "h0.npy", {"empty plane", "H = 0"});
  write_bytes(tmp / "w0.npy", npy_bytes(1, dict("(6, 200, 0)"), ""));
  expect_rejected(tmp / "w0.npy", {"W = 0"});
  // Rejected from the header alone: the data is never allocated.
  write_bytes(tmp / "big.npy", npy_bytes(1, dict("(6, 30000, 10)"), ""));
  expect_rejected(tmp / "big.npy", {"10 x 30000 px", "limit of 20000 x 20000 px"});
  write_bytes(tmp / "huge.npy", npy_bytes(1, dict("(6, 4294967296, 4294967296)"), ""));
  expect_rejected(tmp / "huge.npy", {"20000 x 20000"});
  write_bytes(tmp / "ovf.npy", npy_bytes(1, dict("(6, 99999999999999999999999, 1)"), ""));
  expect_rejected(tmp / "ovf.npy", {"overflows"});
}

TEST(BevNpy, NanAndInfNameClassAndPixel) {
  TempDir tmp;
  std::vector<float> v = planes(3, 4);
  v[2 * 12 + 1 * 4 + 3] = std::numeric_limits<float>::quiet_NaN();  // walkway, row 1, col 3
  v[4 * 12 + 2 * 4 + 0] = std::numeric_limits<float>::quiet_NaN();
  write_npy(tmp / "nan.npy", v.data(), {6, 3, 4});
  expect_rejected(tmp / "nan.npy", {"plane [2] (walkway)", "NaN", "row 1, column 3",
                                    "2 NaN/Inf values in all", "nan_to_num"});
  v = planes(3, 4);
  v[5 * 12 + 0 * 4 + 2] = -std::numeric_limits<float>::infinity();
  write_npy(tmp / "inf.npy", v.data(), {1, 6, 3, 4});
  expect_rejected(tmp / "inf.npy", {"plane [0, 5] (divider)", "-Inf", "row 0, column 2"});
}

TEST(BevNpy, OutOfRangeNamesClassPixelAndValue) {
  TempDir tmp;
  std::vector<float> v = planes(3, 4);
  v[1 * 12 + 2 * 4 + 1] = 1.5f;  // ped_crossing, row 2, column 1
  write_npy(tmp / "hi.npy", v.data(), {6, 3, 4});
  expect_rejected(tmp / "hi.npy",
                  {"ped_crossing", "value 1.5 at row 2, column 1", "outside [0, 1]", "sigmoid"});
  v = planes(3, 4);
  v[0] = -1e-5f;  // beyond the tolerance
  write_npy(tmp / "lo.npy", v.data(), {6, 3, 4});
  expect_rejected(tmp / "lo.npy", {"drivable_area", "row 0, column 0", "[0, 1]"});
}

TEST(BevNpy, MissingFileRejected) {
  TempDir tmp;
  EXPECT_THROW(read_bev_input(tmp / "nope.npy"), InputError);
  EXPECT_THROW(read_bev_input(tmp.path), InputError);
}

// --------------------------------------------------------------------------- GeoTIFF

TEST(BevTif, RoundTripKeepsValuesAndGeoreference) {
  TempDir tmp;
  GeoReference g = GeoReference::local(-10.0, 7.5);
  g.crs = crs_to_wkt("EPSG:32633");
  g.crs_offset = {389000.0, 5820000.0};
  const std::vector<float> v = planes(3, 5);
  write_probability_tif(tmp / "y.tif", v.data(), 6, 5, 3, g, class_band_names());
  EXPECT_EQ(listing(tmp.path), std::set<std::string>{"y.tif"});

  BevProbabilities y = read_bev_input(tmp / "y.tif");
  expect_planes(y, 3, 5);
  EXPECT_TRUE(y.georeferenced);
  EXPECT_DOUBLE_EQ(y.geo.origin_x, -10.0);
  EXPECT_DOUBLE_EQ(y.geo.origin_y, 7.5);
  EXPECT_DOUBLE_EQ(y.geo.resolution, 0.5);
  EXPECT_DOUBLE_EQ(y.geo.crs_offset.x(), 389000.0);
  EXPECT_DOUBLE_EQ(y.geo.crs_offset.y(), 5820000.0);
  EXPECT_TRUE(same_crs(y.geo.crs, "EPSG:32633"));

  // What other tools see: Float32, DEFLATE, class names, the CRS geotransform.
  GDALDatasetH ds = GDALOpen((tmp / "y.tif").c_str(), GA_ReadOnly);
  ASSERT_NE(ds, nullptr);
  EXPECT_EQ(GDALGetRasterCount(ds), 6);
  EXPECT_EQ(GDALGetRasterDataType(GDALGetRasterBand(ds, 1)), GDT_Float32);
  EXPECT_STREQ(GDALGetDescription(GDALGetRasterBand(ds, 3)), "walkway");
  const char* comp = GDALGetMetadataItem(ds, "COMPRESSION", "IMAGE_STRUCTURE");
  ASSERT_NE(comp, nullptr);
  EXPECT_STREQ(comp, "DEFLATE");
  double gt[6];
  ASSERT_EQ(GDALGetGeoTransform(ds, gt), CE_None);
  EXPECT_DOUBLE_EQ(gt[0], 388990.0);
  EXPECT_DOUBLE_EQ(gt[3], 5820007.5);
  EXPECT_DOUBLE_EQ(gt[1], 0.5);
  EXPECT_DOUBLE_EQ(gt[5], -0.5);
  GDALClose(ds);
}

TEST(BevTif, BandsMatchedByDescriptionWhenNamed) {
  TempDir tmp;
  std::vector<std::string> names = class_band_names();
  std::swap(names[0], names[5]);  // band 1 holds the divider
  const std::vector<float> v = planes(2, 2);
  write_probability_tif(tmp / "s.tif", v.data(), 6, 2, 2, GeoReference::local(0, 1), names);
  BevProbabilities y = read_bev_input(tmp / "s.tif");
  EXPECT_EQ(y.at(LayoutClass::kDivider, 1, 1), value(0, 1, 1));
  EXPECT_EQ(y.at(LayoutClass::kDrivable, 1, 1), value(5, 1, 1));
}

TEST(BevTif, OutsideFloat32GeoTiffReads) {
  TempDir tmp;
  // 6 bands 200 x 200 made with GDAL's C API: p = 0.cRX scaled into [0, 1].
  auto fill = [](int b, int r, int x) { return (b * 40000 + r * 200 + x) / 240000.0; };
  write_outside_tif(tmp / "outside.tif", 6, GDT_Float32, 200, 200, fill);
  BevProbabilities y = read_bev_input(tmp / "outside.tif");
  ASSERT_EQ(y.width, 200);
  ASSERT_EQ(y.height, 200);
  EXPECT_TRUE(y.georeferenced);
  EXPECT_FLOAT_EQ(y.at(LayoutClass::kDrivable, 0, 0), 0.0f);
  EXPECT_FLOAT_EQ(y.at(LayoutClass::kWalkway, 10, 20), static_cast<float>(fill(2, 10, 20)));
  EXPECT_FLOAT_EQ(y.at(LayoutClass::kDivider, 199, 199), static_cast<float>(fill(5, 199, 199)));
  for (int c = 0; c < kNumClasses; ++c)
    for (int i = 0; i < 200 * 200; i += 997)
      ASSERT_FLOAT_EQ(y.plane(c)[i], static_cast<float>(fill(c, i / 200, i % 200)));
  // No MAPPRIOR_CRS_OFFSET: the local frame is the CRS itself.
  EXPECT_DOUBLE_EQ(y.geo.origin_x, 389000.0);
  EXPECT_DOUBLE_EQ(y.geo.origin_y, 5820100.0);
  EXPECT_DOUBLE_EQ(y.geo.resolution, 0.5);
  EXPECT_TRUE(y.geo.crs_offset.isZero());
  EXPECT_TRUE(same_crs(y.geo.crs, "EPSG:32633"));
}

TEST(BevTif, Float64Accepted) {
  TempDir tmp;
  write_outside_tif(tmp / "f64.tif", 6, GDT_Float64, 5, 3,
                    [](int b, int r, int x) { return value(b, r, x); });
  expect_planes(read_bev_input(tmp / "f64.tif"), 3, 5);
}

TEST(BevTif, NodataPixelsReadAsZero) {
  TempDir tmp;
  const double nodata = -9999.0;
  write_outside_tif(
      tmp / "nd.tif", 6, GDT_Float32, 4, 4,
      [&](int, int r, int x) { return r == 0 && x == 1 ? nodata : 0.5; }, &nodata);
  BevProbabilities y = read_bev_input(tmp / "nd.tif");
  EXPECT_EQ(y.at(LayoutClass::kCarpark, 0, 1), 0.0f);
  EXPECT_EQ(y.at(LayoutClass::kCarpark, 0, 2), 0.5f);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  write_outside_tif(
      tmp / "ndnan.tif", 6, GDT_Float32, 4, 4, [&](int, int r, int) { return r == 3 ? nan : 0.5; },
      &nan);
  EXPECT_EQ(read_bev_input(tmp / "ndnan.tif").at(LayoutClass::kStopLine, 3, 0), 0.0f);
}

TEST(BevTif, ByteAndThreeBandRejected) {
  TempDir tmp;
  write_outside_tif(tmp / "mask.tif", 6, GDT_Byte, 4, 4, [](int, int, int) { return 255; });
  expect_rejected(tmp / "mask.tif", {"Byte", "wrong dtype", "float in [0, 1]",
                                     "gdal_translate -ot Float32 -scale 0 255 0 1"});
  write_outside_tif(tmp / "u16.tif", 6, GDT_UInt16, 4, 4, [](int, int, int) { return 1; });
  expect_rejected(tmp / "u16.tif", {"UInt16", "wrong dtype", "-scale <min> <max> 0 1"});
  write_outside_tif(tmp / "rgb.tif", 3, GDT_Float32, 4, 4, [](int, int, int) { return 0.5; });
  expect_rejected(tmp / "rgb.tif", {"has 3 bands", "need 6"});
}

TEST(BevTif, NanAndRangeRejected) {
  TempDir tmp;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  write_outside_tif(tmp / "nan.tif", 6, GDT_Float32, 4, 4,
                    [&](int b, int r, int x) { return b == 3 && r == 2 && x == 1 ? nan : 0.5; });
  expect_rejected(tmp / "nan.tif", {"band 4 (stop_line)", "NaN", "row 2, column 1",
                                    "1 NaN/Inf value in all", "gdal_edit.py -a_nodata nan"});
  write_outside_tif(tmp / "hi.tif", 6, GDT_Float32, 4, 4,
                    [](int b, int r, int x) { return b == 1 && r == 3 && x == 3 ? 255.0 : 0.5; });
  expect_rejected(tmp / "hi.tif",
                  {"band 2 (ped_crossing)", "value 255", "row 3, column 3", "[0, 1]"});
}

TEST(BevTif, NotARasterRejected) {
  TempDir tmp;
  write_bytes(tmp / "junk.tif", "this is not a tiff");
  expect_rejected(tmp / "junk.tif", {"neither a NumPy .npy array nor a raster", "6-band"});
}

// ------------------------------------------------------- files made by numpy and osgeo.gdal

bool python_has_numpy_and_gdal() {
  return std::system("/usr/bin/python3 -c 'import numpy; from osgeo import gdal' 2>/dev/null") == 0;
}

TEST(BevOutside, FilesWrittenByNumpyAndGdalRead) {
  if (!python_has_numpy_and_gdal()) GTEST_SKIP() << "no /usr/bin/python3 with numpy and osgeo";
  TempDir tmp;
  const fs::path script = mapprior_test::kFixtures / "bev" / "make_outside_inputs.py";
  ASSERT_EQ(std::system(
                ("/usr/bin/python3 '" + script.string() + "' '" + tmp.path.string() + "'").c_str()),
            0);
  BevProbabilities n = read_bev_input(tmp / "outside.npy");
  BevProbabilities t = read_bev_input(tmp / "outside.tif");
  ASSERT_EQ(n.width, 200);
  ASSERT_EQ(n.height, 200);
  EXPECT_EQ(n.data, t.data);
  EXPECT_FALSE(n.georeferenced);
  EXPECT_TRUE(t.georeferenced);
  EXPECT_TRUE(same_crs(t.geo.crs, "EPSG:32633"));
  EXPECT_DOUBLE_EQ(t.geo.origin_x, 389000.0);
  // The layout the script describes: road in the middle, walkway beside it, nothing far away.
  EXPECT_GT(n.at(LayoutClass::kDrivable, 100, 30), 0.8f);
  EXPECT_LT(n.at(LayoutClass::kDrivable, 10, 30), 0.2f);
  EXPECT_GT(n.at(LayoutClass::kWalkway, 74, 30), 0.6f);
  EXPECT_GT(n.at(LayoutClass::kDivider, 100, 100), 0.7f);
}

TEST(BevOutside, NumpyLoadsWhatWriteNpyWrites) {
  if (!python_has_numpy_and_gdal()) GTEST_SKIP() << "no /usr/bin/python3 with numpy and osgeo";
  TempDir tmp;
  const std::vector<float> v = planes(4, 5);
  write_npy(tmp / "y.npy", v.data(), {6, 4, 5});
  const std::string check =
      "/usr/bin/python3 -c \"import numpy as np, sys; a = np.load(sys.argv[1]); "
      "assert a.shape == (6, 4, 5) and a.dtype == np.float32, a.shape; "
      "assert abs(float(a[2, 1, 3]) - 0.213) < 1e-6\" '" +
      (tmp / "y.npy").string() + "'";
  EXPECT_EQ(std::system(check.c_str()), 0);
}

}  // namespace
