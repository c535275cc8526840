// The nuScenes map-expansion reader on a hand-written fixture (tests/fixtures/nuscenes_small.json).
#include "mapprior/data/nuscenes_map.h"

#include <cmath>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior_test/test_paths.h"

namespace mapprior {
namespace {

using mapprior_test::kFixtures;
using mapprior_test::TempDir;

// Fixture (metres, map frame): nodes used span x 100..160, y 200..240 (one unused node at
// (1000, 1000) must not stretch the extent).
//   drivable: square (100,200)-(140,240) with a hole (110,210)-(120,220); square (152,230)-(160,240)
//   ped_crossing (130,205)-(134,235); walkway (145,200)-(150,240); stop_line (126,205)-(128,215)
//   carpark (152,200)-(160,215); road divider y = 230 from x 100 to 140; lane divider x = 105
//   from y 202 to 238.
// Margin 2 m at 0.5 m/px: origin x 98, north edge y 242, 64 m x 44 m = 128 x 88 px.
class NuScenesSmall : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    MapReadOptions o;
    o.margin = 2.0;
    raster_ = new LayoutRaster(read_nuscenes_map(kFixtures / "nuscenes_small.json", o));
  }
  static void TearDownTestSuite() { delete raster_; }
  // Class value at the pixel containing world point (x, y).
  static int at(LayoutClass c, double x, double y) {
    Eigen::Vector2d p = raster_->geo.world_to_pixel(x, y);
    return raster_->at(c, static_cast<int>(std::floor(p.y())), static_cast<int>(std::floor(p.x())));
  }
  static LayoutRaster* raster_;
};
LayoutRaster* NuScenesSmall::raster_ = nullptr;

TEST_F(NuScenesSmall, ExtentAndFrame) {
  EXPECT_EQ(raster_->width(), 128);
  EXPECT_EQ(raster_->height(), 88);
  EXPECT_DOUBLE_EQ(raster_->geo.origin_x, 98.0);
  EXPECT_DOUBLE_EQ(raster_->geo.origin_y, 242.0);
  EXPECT_TRUE(raster_->geo.crs.empty());  // nuScenes maps have no CRS
  EXPECT_EQ(raster_->metadata.at("nuscenes_version"), "1.3");
  EXPECT_EQ(raster_->metadata.at("source_format"), "nuscenes_map");
}

TEST_F(NuScenesSmall, PolygonLayersAndHoles) {
  using C = LayoutClass;
  EXPECT_EQ(at(C::kDrivable, 102, 202), 255);
  EXPECT_EQ(at(C::kDrivable, 125, 225), 255);
  EXPECT_EQ(at(C::kDrivable, 115, 215), 0);  // hole centre
  EXPECT_EQ(at(C::kDrivable, 111, 211), 0);  // inside the hole, near its corner
  EXPECT_EQ(at(C::kDrivable, 109, 215), 255);  // just west of the hole
  EXPECT_EQ(at(C::kDrivable, 142, 220), 0);  // between drivable and walkway
  EXPECT_EQ(at(C::kDrivable, 156, 235), 255);  // second polygon of the same record
  EXPECT_EQ(at(C::kDrivable, 99, 220), 0);     // margin
  EXPECT_EQ(at(C::kPedCrossing, 132, 220), 255);
  EXPECT_EQ(at(C::kPedCrossing, 129, 220), 0);
  EXPECT_EQ(at(C::kWalkway, 147, 220), 255);
  EXPECT_EQ(at(C::kWalkway, 143.5, 220), 0);
  EXPECT_EQ(at(C::kStopLine, 127, 210), 255);
  EXPECT_EQ(at(C::kStopLine, 127, 217), 0);
  EXPECT_EQ(at(C::kCarpark, 156, 210), 255);
  EXPECT_EQ(at(C::kCarpark, 156, 220), 0);
  // Area of the drivable class: 40·40 − 10·10 + 8·10 = 1580 m² = 6320 px (± the outline).
  double px = raster_->class_fraction(0) * raster_->plane_size();
  EXPECT_NEAR(px, 6320, 6320 * 0.03);
}

TEST_F(NuScenesSmall, DividersAreTwoPixelsThick) {
  using C = LayoutClass;
  // Road divider y = 230 lies on the border between rows 23 and 24: both on, rows 21 / 27 off.
  EXPECT_EQ(at(C::kDivider, 120, 230.25), 255);
  EXPECT_EQ(at(C::kDivider, 120, 229.75), 255);
  EXPECT_EQ(at(C::kDivider, 120, 231.6), 0);
  EXPECT_EQ(at(C::kDivider, 120, 228.4), 0);
  // Lane divider x = 105 between cols 13 and 14.
  EXPECT_EQ(at(C::kDivider, 104.75, 220), 255);
  EXPECT_EQ(at(C::kDivider, 105.25, 220), 255);
  EXPECT_EQ(at(C::kDivider, 103.4, 220), 0);
  EXPECT_EQ(at(C::kDivider, 106.6, 220), 0);
  EXPECT_EQ(at(C::kDivider, 125, 220), 0);
  // A column across the road divider has 2 or 3 on pixels (thickness 2 as the devkit draws).
  int on = 0;
  for (int r = 0; r < raster_->height(); ++r) on += raster_->at(C::kDivider, r, 60) != 0;
  EXPECT_GE(on, 2);
  EXPECT_LE(on, 3);
}

std::string write(const TempDir& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return (dir / name).string();
}

std::string error_of(const std::string& path) {
  try {
    read_nuscenes_map(path, {});
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(NuScenesErrors, ClearMessages) {
  using ::testing::HasSubstr;
  TempDir dir;
  EXPECT_THAT(error_of((dir / "missing.json").string()), HasSubstr("no such file"));
  EXPECT_THAT(error_of(write(dir, "empty.json", "")), HasSubstr("empty"));
  EXPECT_THAT(error_of(write(dir, "bad.json", "{\"node\": [")), HasSubstr("not valid JSON"));
  EXPECT_THAT(error_of(write(dir, "list.json", "[1, 2]")), HasSubstr("not a JSON object"));
  EXPECT_THAT(error_of(write(dir, "nonode.json", R"({"polygon": [], "line": []})")),
              HasSubstr("missing table 'node'"));
  const std::string base = R"("node": [{"token": "a", "x": 0, "y": 0}, {"token": "b", "x": 4, "y": 0},
      {"token": "c", "x": 4, "y": 4}],
    "polygon": [{"token": "p", "exterior_node_tokens": ["a", "b", "c"], "holes": []},
                {"token": "q", "exterior_node_tokens": ["a", "b", "zz"], "holes": []},
                {"token": "two", "exterior_node_tokens": ["a", "b"], "holes": []}],
    "line": [{"token": "l", "node_tokens": ["a", "nope"]}])";
  std::string msg = error_of(write(
      dir, "badpoly.json", "{" + base + R"(, "drivable_area": [{"token": "d1", "polygon_tokens": ["p", "ghost"]}]})"));
  EXPECT_THAT(msg, HasSubstr("drivable_area[0] (token d1)"));
  EXPECT_THAT(msg, HasSubstr("'ghost'"));
  msg = error_of(write(dir, "badnode.json",
                       "{" + base + R"(, "walkway": [{"token": "w1", "polygon_token": "q"}]})"));
  EXPECT_THAT(msg, HasSubstr("polygon q"));
  EXPECT_THAT(msg, HasSubstr("'zz'"));
  msg = error_of(write(dir, "badline.json",
                       "{" + base + R"(, "lane_divider": [{"token": "ld", "line_token": "l"}]})"));
  EXPECT_THAT(msg, HasSubstr("line l"));
  EXPECT_THAT(msg, HasSubstr("'nope'"));
  msg = error_of(write(dir, "nolinetok.json",
                       "{" + base + R"(, "road_divider": [{"token": "rd", "line_token": "x9"}]})"));
  EXPECT_THAT(msg, HasSubstr("road_divider[0] (token rd): line token 'x9'"));
  msg = error_of(write(dir, "twonodes.json",
                       "{" + base + R"(, "stop_line": [{"token": "s", "polygon_token": "two"}]})"));
  EXPECT_THAT(msg, HasSubstr("need at least 3"));
  EXPECT_THAT(error_of(write(dir, "nolayers.json", "{" + base + "}")),
              HasSubstr("none of the layers"));
  EXPECT_THAT(error_of(write(dir, "nox.json",
                             R"({"node": [{"token": "a", "y": 0}], "polygon": [], "line": []})")),
              HasSubstr("node[0] (token a) has no field 'x'"));
  // The error names the file.
  EXPECT_THAT(error_of(write(dir, "empty2.json", "  \n")), HasSubstr("empty2.json"));
}

// As in route_io (fuzz/route_geojson_fuzz.cpp found it there): a number too large for a double
// threw the JSON library's out_of_range, which the parse_error handler let escape.
TEST(NuScenesErrors, NumberOverflowIsAnInputError) {
  TempDir dir;
  EXPECT_THAT(error_of(write(dir, "big.json", R"({"node": [{"token": "a", "x": 1e400, "y": 0}]})")),
              ::testing::HasSubstr("big.json: not valid JSON ([json.exception.out_of_range.406]"));
}

TEST(NuScenesErrors, ValidSmallFileWithOneLayer) {
  TempDir dir;
  std::string p = write(dir, "one.json", R"({"node": [{"token": "a", "x": 0, "y": 0},
      {"token": "b", "x": 10, "y": 0}, {"token": "c", "x": 10, "y": 10}, {"token": "d", "x": 0, "y": 10}],
    "polygon": [{"token": "p", "exterior_node_tokens": ["a", "b", "c", "d"], "holes": []}],
    "line": [], "drivable_area": [{"token": "d1", "polygon_tokens": ["p"]}]})");
  MapReadOptions o;
  o.margin = 0;
  LayoutRaster r = read_nuscenes_map(p, o);
  EXPECT_EQ(r.width(), 20);
  EXPECT_EQ(r.height(), 20);
  EXPECT_NEAR(r.class_fraction(0), 1.0, 0.06);
}

}  // namespace
}  // namespace mapprior
