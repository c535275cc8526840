// SUMO net reader and rasterizer: pixel checks on a hand-written net, bad input, real Berlin.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior/data/netconvert.h"
#include "mapprior/data/sumo_net.h"
#include "mapprior_test/test_paths.h"

namespace mapprior {
namespace {

using mapprior_test::kFixtures;
using mapprior_test::kSumoTools;

// Class value at world point (x, y) metres in the net's local frame.
int at(const LayoutRaster& r, LayoutClass c, double x, double y) {
  Eigen::Vector2d p = r.geo.world_to_pixel(x, y);
  int col = static_cast<int>(std::floor(p.x())), row = static_cast<int>(std::floor(p.y()));
  if (col < 0 || row < 0 || col >= r.width() || row >= r.height()) return -1;
  return r.at(c, row, col);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

class TinyNet : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    raster_ = new LayoutRaster(read_sumo_net(kFixtures / "tiny_crossing.net.xml"));
  }
  static void TearDownTestSuite() { delete raster_; }
  static LayoutRaster* raster_;
};
LayoutRaster* TinyNet::raster_ = nullptr;

TEST(SumoNetParse, LanesWidthsClassesAndLocation) {
  SumoNet net = parse_sumo_net(kFixtures / "tiny_crossing.net.xml");
  EXPECT_EQ(net.version, "1.9");
  EXPECT_DOUBLE_EQ(net.default_lane_width, 3.2);
  EXPECT_EQ(net.crs, "+proj=utm +zone=33 +ellps=WGS84 +datum=WGS84 +units=m +no_defs");
  EXPECT_DOUBLE_EQ(net.crs_offset.x(), 1000.0);  // -netOffset
  EXPECT_DOUBLE_EQ(net.crs_offset.y(), 2000.0);
  EXPECT_EQ(net.lane_count(), 14u);
  const SumoEdge* wc = nullptr;
  const SumoEdge* t1 = nullptr;
  const SumoEdge* ec = nullptr;
  for (const auto& e : net.edges) {
    if (e.id == "WC") wc = &e;
    if (e.id == "T1") t1 = &e;
    if (e.id == "EC") ec = &e;
  }
  ASSERT_TRUE(wc && t1 && ec);
  EXPECT_FALSE(wc->lanes[0].motor);
  EXPECT_TRUE(wc->lanes[0].pedestrian);
  EXPECT_DOUBLE_EQ(wc->lanes[0].width, 2.0);
  EXPECT_TRUE(wc->lanes[1].motor);          // disallow="pedestrian"
  EXPECT_FALSE(wc->lanes[1].pedestrian);
  EXPECT_DOUBLE_EQ(wc->lanes[1].width, 3.2);  // no width attribute
  ASSERT_EQ(wc->lanes[1].shape.size(), 2u);   // z dropped
  EXPECT_DOUBLE_EQ(wc->lanes[1].shape[1].x(), 85.0);
  EXPECT_TRUE(ec->lanes[1].motor);   // old class name "private"
  EXPECT_FALSE(t1->lanes[0].motor);  // old class name "lightrail"
  EXPECT_TRUE(t1->lanes[0].rail);
  EXPECT_TRUE(sumo_is_motor_class("transport"));
  EXPECT_TRUE(sumo_is_motor_class("truck"));
  EXPECT_FALSE(sumo_is_motor_class("bicycle"));
  EXPECT_FALSE(sumo_is_motor_class("tram"));
}

TEST(SumoNetParse, PreOneNetsTakeLaneWidthFromSpacing) {
  SumoNet net = parse_sumo_net(kFixtures / "old_spacing.net.xml");
  EXPECT_EQ(net.version, "0.13");
  EXPECT_NEAR(net.default_lane_width, 3.3, 1e-6);
  EXPECT_TRUE(net.crs.empty());  // projParameter="!"
  LayoutRaster r = rasterize_sumo_net(net);
  // Lanes 3.3 m apart and 3.3 m wide: no gap between them, and one centre line at y = 0.
  for (double y : {-6.35, -4.95, -3.25, -0.25, 0.25, 3.25, 6.35})
    EXPECT_EQ(at(r, LayoutClass::kDrivable, 50.1, y), 255) << "y=" << y;
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 50.1, 7.2), 0);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 50.1, 0.25), 255);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 50.1, -0.25), 255);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 50.1, 3.55), 255);   // lane divider AB_0 | AB_1 at 3.3
  EXPECT_EQ(at(r, LayoutClass::kDivider, 50.1, 1.75), 0);
  // Outer road edges (right of lane 0) are not dividers.
  EXPECT_EQ(at(r, LayoutClass::kDivider, 50.1, 6.35), 0);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 50.1, -6.35), 0);
}

TEST_F(TinyNet, GeoreferenceAndCrop) {
  const LayoutRaster& r = *raster_;
  EXPECT_DOUBLE_EQ(r.geo.resolution, 0.5);
  EXPECT_EQ(r.geo.crs, "+proj=utm +zone=33 +ellps=WGS84 +datum=WGS84 +units=m +no_defs");
  EXPECT_DOUBLE_EQ(r.geo.crs_offset.x(), 1000.0);
  // Drawn extent x in [-5, 205], y in [-5.2, 125], plus the default 8 m margin. The tram line at
  // x 300..400 is not drawn and must not widen the raster.
  EXPECT_DOUBLE_EQ(r.geo.origin_x, -13.0);
  EXPECT_DOUBLE_EQ(r.geo.origin_y, 133.0);  // footway junction P2 reaches y 125
  EXPECT_EQ(r.width(), 452);   // (213 - -13) / 0.5
  EXPECT_EQ(r.height(), 293);  // (133 - -13.2) / 0.5 rounded up
  EXPECT_EQ(r.class_fraction(static_cast<int>(LayoutClass::kCarpark)), 0.0);
}

TEST_F(TinyNet, DrivableAndDividers) {
  const LayoutRaster& r = *raster_;
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 40.1, -1.6), 255);  // lane centres
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 40.1, 1.6), 255);
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 100.1, 0.1), 255);   // junction C
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 40.1, 3.7), 0);      // sidewalk side of the kerb
  // Centre line between the two directions, not at the kerbs.
  EXPECT_EQ(at(r, LayoutClass::kDivider, 40.1, 0.25), 255);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 40.1, -0.25), 255);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 40.1, -1.6), 0);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 40.1, -3.45), 0);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 40.1, 3.45), 0);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 150.1, 0.25), 255);
  EXPECT_EQ(at(r, LayoutClass::kDivider, 100.1, 0.25), 0);  // none inside the junction
}

TEST_F(TinyNet, RoadWidthInPixelsMatchesLaneWidths) {
  // Two 3.2 m lanes: 6.4 m = 12.8 px across; pixels are in when their centre is inside.
  const LayoutRaster& r = *raster_;
  int n = 0;
  for (double y = -10.25; y < 10; y += 0.5) n += at(r, LayoutClass::kDrivable, 40.1, y) == 255;
  EXPECT_NEAR(n, 12.8, 0.9);
  int w = 0;  // sidewalk: 2 m = 4 px
  for (double y = -10.25; y < 10; y += 0.5) w += at(r, LayoutClass::kWalkway, 40.1, y) == 255;
  EXPECT_NEAR(w, 8, 0.9);
}

TEST_F(TinyNet, StopLinesAtSignalsAndYieldLinksOnly) {
  const LayoutRaster& r = *raster_;
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 84.1, -1.6), 255);   // WC before the light at C
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 83.1, -1.6), 255);   // 2 m deep
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 82.6, -1.6), 0);
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 84.1, -4.2), 0);     // not across the sidewalk
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 115.9, 1.6), 255);   // EC before the light
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 0.6, 1.6), 255);     // CW: link state m at W
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 199.1, -1.6), 0);    // right_before_left at E
  EXPECT_EQ(at(r, LayoutClass::kStopLine, 40.1, -1.6), 0);
}

TEST_F(TinyNet, CrossingAndWalkways) {
  const LayoutRaster& r = *raster_;
  EXPECT_EQ(at(r, LayoutClass::kPedCrossing, 87.1, 0.1), 255);
  EXPECT_EQ(at(r, LayoutClass::kPedCrossing, 85.4, 4.0), 255);  // 4 m wide: x 85..89
  EXPECT_EQ(at(r, LayoutClass::kPedCrossing, 89.6, 0.1), 0);
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 40.1, -4.2), 255);   // sidewalks
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 40.1, 4.2), 255);
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 40.1, -4.2), 0);
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 40.1, -1.6), 0);
  // The walkingarea corner of junction C is walkway, cut out of the junction's drivable area.
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 90.1, -4.2), 255);
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 90.1, -4.2), 0);
  // E's walkingarea covers the whole junction (shared space): skipped.
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 202.6, -4.6), 0);
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 202.6, -4.6), 255);
}

TEST_F(TinyNet, NoRoadInTheParkFootwayJunctions) {
  const LayoutRaster& r = *raster_;
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 100.1, 60.1), 0);   // footway junction P1
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 100.1, 120.1), 0);  // P2
  // Footway-only junctions are path nodes: walkway, so the path has no gap there.
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 103.1, 60.1), 255);
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 103.1, 120.1), 255);
  EXPECT_EQ(at(r, LayoutClass::kWalkway, 100.1, 90.1), 255);  // the footway
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 100.1, 90.1), 0);
}

TEST_F(TinyNet, ResolutionOptionScalesTheRaster) {
  MapReadOptions opt;
  opt.resolution = 1.0;
  opt.margin = 0.0;
  LayoutRaster r = read_sumo_net(kFixtures / "tiny_crossing.net.xml", opt);
  EXPECT_EQ(r.width(), 210);  // x -5 .. 205
  EXPECT_EQ(r.height(), 131);  // y -5.2 .. 125 -> origin 125, 131 rows reach -6
  EXPECT_EQ(at(r, LayoutClass::kDrivable, 40.5, -1.5), 255);
}

TEST(SumoNetErrors, MissingPath) {
  std::string msg = error_of([] { parse_sumo_net(kFixtures / "does_not_exist.net.xml"); });
  EXPECT_NE(msg.find("does_not_exist.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no such file"), std::string::npos) << msg;
}

TEST(SumoNetErrors, MalformedXml) {
  std::string msg = error_of([] { parse_sumo_net(kFixtures / "malformed.net.xml"); });
  EXPECT_NE(msg.find("malformed.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("malformed XML"), std::string::npos) << msg;
}

TEST(SumoNetErrors, NotANet) {
  mapprior_test::TempDir tmp;
  std::ofstream(tmp / "routes.net.xml") << "<routes><vehicle id=\"a\"/></routes>\n";
  std::string msg = error_of([&] { parse_sumo_net(tmp / "routes.net.xml"); });
  EXPECT_NE(msg.find("routes.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no <net> root"), std::string::npos) << msg;
}

TEST(SumoNetErrors, NoLanes) {
  std::string msg = error_of([] { read_sumo_net(kFixtures / "no_lanes.net.xml"); });
  EXPECT_NE(msg.find("no_lanes.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no lanes"), std::string::npos) << msg;
}

TEST(SumoNetErrors, MalformedShape) {
  mapprior_test::TempDir tmp;
  std::ofstream(tmp / "bad_shape.net.xml")
      << "<net version=\"1.9\"><edge id=\"e\" from=\"a\" to=\"b\">"
         "<lane id=\"e_0\" index=\"0\" shape=\"0,0 10;0\"/></edge></net>\n";
  std::string msg = error_of([&] { parse_sumo_net(tmp / "bad_shape.net.xml"); });
  EXPECT_NE(msg.find("bad_shape.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("e_0"), std::string::npos) << msg;
}

TEST(SumoNetErrors, OnlyRailLanes) {
  mapprior_test::TempDir tmp;
  std::ofstream(tmp / "rail.net.xml")
      << "<net version=\"1.9\"><edge id=\"e\" from=\"a\" to=\"b\">"
         "<lane id=\"e_0\" index=\"0\" allow=\"rail\" shape=\"0,0 10,0\"/></edge></net>\n";
  std::string msg = error_of([&] { read_sumo_net(tmp / "rail.net.xml"); });
  EXPECT_NE(msg.find("rail.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("no drivable or walkable"), std::string::npos) << msg;
}

// Found by fuzz/sumo_net_fuzz.cpp: the "too large" message cast the size in metres to long,
// undefined behaviour (UBSan) for a net spanning more than 9.2e18 m (a corrupt coordinate).
TEST(SumoNetErrors, AbsurdExtentIsAClearError) {
  mapprior_test::TempDir tmp;
  std::ofstream(tmp / "huge.net.xml")
      << "<net version=\"1.9\"><edge id=\"e\" from=\"a\" to=\"b\">"
         "<lane id=\"e_0\" index=\"0\" shape=\"0,0 1e20,0\"/></edge></net>\n";
  std::string msg = error_of([&] { read_sumo_net(tmp / "huge.net.xml"); });
  EXPECT_NE(msg.find("huge.net.xml: the map is 1e+20 m x 2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("too large"), std::string::npos) << msg;
}

TEST(Netconvert, MissingNetconvertIsAClearError) {
  std::string old_path = std::getenv("PATH") ? std::getenv("PATH") : "";
  const char* home = std::getenv("SUMO_HOME");
  std::string old_home = home ? home : "";
  setenv("PATH", "/nonexistent", 1);
  unsetenv("SUMO_HOME");
  EXPECT_TRUE(find_netconvert().empty());
  std::string msg = error_of([] {
    MapReadOptions opt;
    opt.rebuild_sidewalks = true;
    read_sumo_net(kFixtures / "old_spacing.net.xml", opt);
  });
  setenv("PATH", old_path.c_str(), 1);
  if (home) setenv("SUMO_HOME", old_home.c_str(), 1);
  EXPECT_NE(msg.find("old_spacing.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("netconvert"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not installed"), std::string::npos) << msg;
}

TEST(Netconvert, RebuildAddsSidewalksAndLeavesTheInputAlone) {
  if (find_netconvert().empty()) GTEST_SKIP() << "netconvert not installed";
  const auto in = kFixtures / "old_spacing.net.xml";
  auto before = std::filesystem::last_write_time(in);
  auto size = std::filesystem::file_size(in);
  MapReadOptions opt;
  LayoutRaster plain = read_sumo_net(in, opt);
  opt.rebuild_sidewalks = true;
  LayoutRaster rebuilt = read_sumo_net(in, opt);
  EXPECT_EQ(plain.class_fraction(static_cast<int>(LayoutClass::kWalkway)), 0.0);
  EXPECT_GT(rebuilt.class_fraction(static_cast<int>(LayoutClass::kWalkway)), 0.05);
  EXPECT_GT(rebuilt.class_fraction(static_cast<int>(LayoutClass::kDrivable)), 0.2);
  EXPECT_EQ(std::filesystem::last_write_time(in), before);
  EXPECT_EQ(std::filesystem::file_size(in), size);
}

TEST(Netconvert, FailureShowsItsMessage) {
  if (find_netconvert().empty()) GTEST_SKIP() << "netconvert not installed";
  std::string msg = error_of([] { netconvert_rebuild_sidewalks(kFixtures / "malformed.net.xml"); });
  EXPECT_NE(msg.find("malformed.net.xml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("netconvert failed"), std::string::npos) << msg;
}

TEST(SumoNetReal, BerlinDrtClassFractionsArePlausible) {
  const auto path = kSumoTools / "game/DRT/osm.net.xml";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not installed (sumo-tools)";
  LayoutRaster r = read_sumo_net(path);
  // convBoundary is 2.6 x 3.3 km, but rail lines stretch it: roads and paths span
  // x 465..2422 m, y -5..1711 m, plus the 8 m margin.
  EXPECT_EQ(r.width(), 3951);
  EXPECT_EQ(r.height(), 3466);
  EXPECT_NE(r.geo.crs.find("+proj=utm +zone=33"), std::string::npos);
  EXPECT_NEAR(r.geo.crs_offset.x(), 398790.46, 1e-6);
  double frac[kNumClasses];
  for (int c = 0; c < kNumClasses; ++c) frac[c] = r.class_fraction(c);
  EXPECT_GT(frac[0], 0.06);  // drivable (measured 0.080): a city, not empty, not solid road
  EXPECT_LT(frac[0], 0.35);
  EXPECT_GT(frac[1], 0.001);  // crossings
  EXPECT_LT(frac[1], 0.03);
  EXPECT_GT(frac[2], 0.03);  // walkways
  EXPECT_LT(frac[2], 0.30);
  EXPECT_GT(frac[3], 0.0003);  // stop lines: thin
  EXPECT_LT(frac[3], 0.01);
  EXPECT_EQ(frac[4], 0.0);  // no car parks in SUMO nets
  EXPECT_GT(frac[5], 0.003);  // dividers: thin lines
  EXPECT_LT(frac[5], 0.05);
  EXPECT_LT(frac[3], frac[0] / 10);
  EXPECT_LT(frac[5], frac[0] / 2);
}

}  // namespace
}  // namespace mapprior
