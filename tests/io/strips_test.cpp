// Route-straightened strips: a curved road becomes a straight band along the strip.
#include "mapprior/io/strips.h"

#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "mapprior/core/error.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {
// A 6 m wide road along a circular arc of radius 150 m centred at (0, 0), from 0 to 90 degrees,
// with a divider on its centre line.
LayoutRaster arc_road() {
  LayoutRaster m(440, 440, GeoReference::local(-10, 210));
  for (int row = 0; row < 440; ++row)
    for (int col = 0; col < 440; ++col) {
      Vec2 p = m.geo.pixel_to_world(col + 0.5, row + 0.5);
      double d = std::abs(p.norm() - 150.0);
      if (p.x() < -2 || p.y() < -2) continue;
      if (d <= 3.0) m.at(LayoutClass::kDrivable, row, col) = 255;
      if (d <= 0.3) m.at(LayoutClass::kDivider, row, col) = 255;
    }
  return m;
}
Route arc_route() {
  Polyline pts;
  for (int k = 0; k <= 90; ++k)
    pts.emplace_back(150 * std::cos(k * M_PI / 180), 150 * std::sin(k * M_PI / 180));
  return Route(pts);
}
}  // namespace

TEST(Strips, CurvedRoadRunsAlongTheStrip) {
  LayoutRaster m = arc_road();
  Route r = arc_route();  // ~235.6 m
  StripOptions o;
  o.half_width = 20;
  LayoutRaster s = straighten(m, r, 0, 200, o);
  ASSERT_EQ(s.width(), 400);
  ASSERT_EQ(s.height(), 80);
  // In every column away from the ends: road on rows within 3 m of the centre (rows 34..45),
  // none at 8 m or more to either side.
  int bad = 0;
  for (int col = 10; col < 390; ++col) {
    bad += s.at(LayoutClass::kDrivable, 40, col) != 255;
    bad += s.at(LayoutClass::kDrivable, 35, col) != 255;
    bad += s.at(LayoutClass::kDrivable, 44, col) != 255;
    bad += s.at(LayoutClass::kDrivable, 20, col) != 0;
    bad += s.at(LayoutClass::kDrivable, 60, col) != 0;
  }
  EXPECT_EQ(bad, 0);
}

TEST(Strips, StripFilesHaveLegendAndCount) {
  TempDir tmp;
  StripOptions o;
  o.strip_length = 100;
  auto files = write_route_strips(arc_road(), arc_route(), tmp / "strips", o);
  ASSERT_EQ(files.size(), 3u);  // 100 + 100 + 35.6 m
  cv::Mat a = cv::imread(files[0].string());
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a.rows, 192 + 46);        // 96 m + footer
  EXPECT_EQ(a.cols, 780);             // 200 px strip on a canvas wide enough for the legend
  // The legend has a drivable_area swatch at x 4..16 below the strip.
  cv::Vec3b sw = a.at<cv::Vec3b>(192 + 28, 10);
  EXPECT_EQ(sw[2], class_color(0).r);
  EXPECT_EQ(sw[0], class_color(0).b);
  if (const char* keep = std::getenv("MAPPRIOR_KEEP_FRAMES"))
    for (const auto& f : files)
      fs::copy_file(f, fs::path(keep) / f.filename(), fs::copy_options::overwrite_existing);
}

TEST(Strips, TilesWithoutRoute) {
  TempDir tmp;
  StripOptions o;
  o.strip_length = 100;  // 200 px tiles over 440 px: 3 x 3
  auto files = write_tiles(arc_road(), tmp / "tiles", o);
  EXPECT_EQ(files.size(), 9u);
  EXPECT_EQ(files[0].filename(), "tile_r00_c00.png");
}

TEST(Strips, BadLengthIsAnInputError) {
  StripOptions o;
  o.strip_length = 0;
  EXPECT_THROW(o.check(), InputError);
}
