#include "mapprior/core/layout_raster.h"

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
