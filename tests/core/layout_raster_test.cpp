#include "mapprior/core/layout_raster.h"
#include "mapprior/core/route.h"

#include <gtest/gtest.h>

using namespace mapprior;

TEST(LayoutRaster, GeoreferenceMapsCornersAndCentres) {
  GeoReference g = GeoReference::local(100.0, 50.0);
  Eigen::Vector2d p = g.pixel_to_world(0.5, 0.5);
  EXPECT_DOUBLE_EQ(p.x(), 100.25);
  EXPECT_DOUBLE_EQ(p.y(), 49.75);  // row 0 is north: y falls with rows
  Eigen::Vector2d q = g.world_to_pixel(p.x(), p.y());
  EXPECT_DOUBLE_EQ(q.x(), 0.5);
  EXPECT_DOUBLE_EQ(q.y(), 0.5);
  g.crs_offset = {1000, 2000};
  auto gt = g.geotransform();
  EXPECT_DOUBLE_EQ(gt[0], 1100.0);
  EXPECT_DOUBLE_EQ(gt[3], 2050.0);
  EXPECT_DOUBLE_EQ(gt[5], -0.5);
}

TEST(LayoutRaster, CropCopiesAndMarksOutsideAsNodata) {
  LayoutRaster r(4, 3, GeoReference::local(0, 1.5));
  r.at(LayoutClass::kWalkway, 1, 2) = 255;
  LayoutRaster c = r.crop(1, 0, 4, 2);  // one column hangs off the east edge
  EXPECT_EQ(c.width(), 4);
  EXPECT_EQ(c.at(LayoutClass::kWalkway, 1, 1), 255);
  EXPECT_TRUE(c.is_valid(0, 2));
  EXPECT_FALSE(c.is_valid(0, 3));
  EXPECT_DOUBLE_EQ(c.geo.origin_x, 0.5);
  // 1 of the 6 valid pixels holds walkway.
  EXPECT_DOUBLE_EQ(c.class_fraction(static_cast<int>(LayoutClass::kWalkway)), 1.0 / 6.0);
}

TEST(LayoutRaster, RouteOnClassFractionByHand) {
  // 20 x 4 px (10 m x 2 m), origin (0, 2): drivable in columns 0..9 (x 0..5 m) of every row.
  LayoutRaster r(20, 4, GeoReference::local(0.0, 2.0));
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 10; ++col) r.at(0, row, col) = 255;
  // A route along y = 1 from x = 0 to 10: half of it on drivable area.
  Route half(Polyline{{0.0, 1.0}, {10.0, 1.0}});
  EXPECT_DOUBLE_EQ(route_on_class_fraction(r, half, 0), 0.5);
  // From x = 0 to 4: all on; off the raster (x 10..20) counts as off.
  EXPECT_DOUBLE_EQ(route_on_class_fraction(r, Route(Polyline{{0.0, 1.0}, {4.0, 1.0}}), 0), 1.0);
  EXPECT_DOUBLE_EQ(route_on_class_fraction(r, Route(Polyline{{0.0, 1.0}, {20.0, 1.0}}), 0), 0.25);
  // Nodata counts as off: mark columns 0..4 invalid.
  r.valid().assign(r.plane_size(), 1);
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 5; ++col) r.valid()[row * 20 + col] = 0;
  EXPECT_DOUBLE_EQ(route_on_class_fraction(r, half, 0), 0.25);
}
