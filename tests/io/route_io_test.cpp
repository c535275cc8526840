// Reading routes: GeoJSON in the map CRS or lon/lat, GPX, and the errors named in issue 4.
#include "mapprior/io/gdal_util.h"
#include "mapprior/io/route_io.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "mapprior/core/error.h"
#include "mapprior/core/map_source.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {
// A map in UTM 33N (Berlin), local frame offset by (390000, 5820000).
GeoReference utm() {
  GeoReference g = GeoReference::local(0, 1000);
  g.crs = "EPSG:25833";
  g.crs_offset = {390000, 5820000};
  return g;
}
void write(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }
std::string what(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST(RouteIo, GeoJsonInMapCrs) {
  TempDir tmp;
  write(tmp / "r.geojson",
        R"({"type":"Feature","geometry":{"type":"LineString","coordinates":)"
        R"([[390010,5820500],[390110,5820500],[390110,5820600,33.0]]}})");
  Route r = read_route(tmp / "r.geojson", utm());
  ASSERT_EQ(r.points().size(), 3u);
  EXPECT_TRUE(r.points()[0].isApprox(Vec2(10, 500)));
  EXPECT_DOUBLE_EQ(r.length(), 200.0);
}

TEST(RouteIo, LonLatIsTransformed) {
  TempDir tmp;
  // 13.5 E on the UTM 33 central meridian (15 E is the meridian: x = 500000 there).
  write(tmp / "r.geojson",
        R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{},)"
        R"("geometry":{"type":"LineString","coordinates":[[15.0,52.5],[15.0,52.51]]}}]})");
  Route r = read_route(tmp / "r.geojson", utm());
  EXPECT_NEAR(r.points()[0].x() + 390000, 500000.0, 0.01);
  EXPECT_NEAR(r.length(), 1112.0, 2.0);  // 0.01 degrees of latitude ~ 1.112 km
}

TEST(RouteIo, WriteAndReadBack) {
  TempDir tmp;
  Route r({{10, 20}, {300, 40}, {500, 400}});
  write_route_geojson(r, utm(), tmp / "route.geojson");
  auto j = nlohmann::json::parse(std::ifstream(tmp / "route.geojson"));
  double lon = j["features"][0]["geometry"]["coordinates"][0][0];
  EXPECT_GT(lon, 13.0);  // WGS 84 degrees, RFC 7946
  EXPECT_LT(lon, 14.0);
  Route b = read_route(tmp / "route.geojson", utm());
  ASSERT_EQ(b.points().size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_LT((b.points()[i] - r.points()[i]).norm(), 1e-3);
}

TEST(RouteIo, GpxTrack) {
  TempDir tmp;
  write(tmp / "t.gpx", R"(<?xml version="1.0"?>
<gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">
 <trk><name>t</name><trkseg>
  <trkpt lat="52.5" lon="15.0"></trkpt><trkpt lat="52.51" lon="15.0"></trkpt>
 </trkseg></trk></gpx>)");
  Route r = read_route(tmp / "t.gpx", utm());
  EXPECT_NEAR(r.points()[0].x() + 390000, 500000.0, 0.01);
  EXPECT_NEAR(r.length(), 1112.0, 2.0);
}

TEST(RouteIo, LocalMapTakesCoordinatesAsMetres) {
  TempDir tmp;
  write(tmp / "r.geojson", R"({"type":"LineString","coordinates":[[1,2],[30,2]]})");
  Route r = read_route(tmp / "r.geojson", GeoReference::local(0, 100));
  EXPECT_DOUBLE_EQ(r.length(), 29.0);
}

TEST(RouteIo, ClearErrors) {
  TempDir tmp;
  EXPECT_NE(what([&] { read_route(tmp / "missing.geojson", utm()); }).find("does not exist"),
            std::string::npos);
  write(tmp / "one.geojson", R"({"type":"LineString","coordinates":[[1,2]]})");
  EXPECT_NE(what([&] { read_route(tmp / "one.geojson", utm()); })
                .find("one.geojson: LineString has 1 point, need at least 2"),
            std::string::npos);
  write(tmp / "pt.geojson", R"({"type":"Feature","geometry":{"type":"Point","coordinates":[1,2]}})");
  EXPECT_NE(what([&] { read_route(tmp / "pt.geojson", utm()); })
                .find("no LineString found (found Point)"),
            std::string::npos);
  write(tmp / "bad.geojson", "{not json");
  EXPECT_NE(what([&] { read_route(tmp / "bad.geojson", utm()); }).find("not valid JSON"),
            std::string::npos);
}

// Found by fuzz/route_geojson_fuzz.cpp: a number too large for a double made the JSON library
// throw out_of_range, not parse_error, and the uncaught exception terminated the program.
TEST(RouteIo, NumberOverflowIsAnInputError) {
  TempDir tmp;
  write(tmp / "big.geojson", R"({"type":"LineString","coordinates":[[1e400,0],[1,1]]})");
  EXPECT_NE(what([&] { read_route(tmp / "big.geojson", utm()); })
                .find("big.geojson: not valid JSON ([json.exception.out_of_range.406] number "
                      "overflow"),
            std::string::npos);
}

// The share of a route on the map's mapped area (what export checks before it draws).
TEST(RouteIo, FractionInside) {
  LayoutRaster m(200, 200, GeoReference::local(0, 100));  // 100 m square
  const RasterSource src(m);
  EXPECT_NEAR(route_on_class_fraction(src, Route({{10, 50}, {90, 50}}), -1, 1.0), 1.0, 1e-9);
  EXPECT_NEAR(route_on_class_fraction(src, Route({{500, 50}, {600, 50}}), -1, 1.0), 0.0, 1e-9);
  EXPECT_NEAR(route_on_class_fraction(src, Route({{50, 50}, {150, 50}}), -1, 1.0), 0.5, 0.02);
}

// Issue 7: a GeoJSON's CRS name goes to GDAL with file and network access off. Before, a name
// that was a path made GDAL read that file as the CRS definition.
TEST(RouteIo, CrsNameIsNeverAFileOrUrl) {
  TempDir tmp;
  write(tmp / "crs.txt", crs_to_wkt("EPSG:25833"));  // a definition GDAL would accept
  auto route_with_crs = [&](const std::string& name) {
    write(tmp / "r.geojson", R"({"type":"LineString","crs":{"type":"name","properties":{"name":")" +
                                 name +
                                 R"("}},"coordinates":[[390010,5820500],[390110,5820500]]})");
    return tmp / "r.geojson";
  };
  for (const std::string& name :
       {(tmp / "crs.txt").string(), std::string("http://127.0.0.1:9/crs.wkt")}) {
    const std::string msg = what([&] { read_route(route_with_crs(name), utm()); });
    EXPECT_NE(msg.find("r.geojson: its CRS"), std::string::npos) << name << ": " << msg;
    EXPECT_NE(msg.find("cannot be parsed"), std::string::npos) << msg;
  }
  // The forms a GeoJSON uses still work.
  for (const char* ok : {"EPSG:25833", "urn:ogc:def:crs:EPSG::25833"}) {
    Route r = read_route(route_with_crs(ok), utm());
    EXPECT_TRUE(r.points()[0].isApprox(Vec2(10, 500))) << ok;
  }
}

TEST(RouteIo, RouteFileOverTheSizeLimit) {
  TempDir tmp;
  write(tmp / "big.geojson", "{");
  fs::resize_file(tmp / "big.geojson", 300ull << 20);  // sparse
  const std::string msg = what([&] { read_route(tmp / "big.geojson", utm()); });
  EXPECT_NE(msg.find("big.geojson: route file is 314.6 MB, more than the limit"), std::string::npos)
      << msg;
}
