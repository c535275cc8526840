#include "mapprior/core/geometry.h"

#include <gtest/gtest.h>

using namespace mapprior;

TEST(Geometry, LengthAndArea) {
  Polyline l = {{0, 0}, {3, 0}, {3, 4}};
  EXPECT_DOUBLE_EQ(polyline_length(l), 7.0);
  Ring sq = {{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  EXPECT_DOUBLE_EQ(ring_area(sq), 4.0);  // counter-clockwise: positive
  Ring cw(sq.rbegin(), sq.rend());
  EXPECT_DOUBLE_EQ(ring_area(cw), -4.0);
  EXPECT_TRUE(point_in_ring(sq, {1, 1}));
  EXPECT_FALSE(point_in_ring(sq, {3, 1}));
}

TEST(Geometry, BufferStraightLineIsARectangle) {
  auto polys = buffer_polyline({{0, 0}, {10, 0}}, 1.5);
  ASSERT_EQ(polys.size(), 1u);
  EXPECT_NEAR(std::abs(ring_area(polys[0].outer)), 10 * 3.0, 1e-9);  // flat ends: no caps
}

TEST(Geometry, OffsetIsToTheLeft) {
  Polyline l = {{0, 0}, {10, 0}};
  Polyline left = offset_polyline(l, 2.0);
  ASSERT_EQ(left.size(), 2u);
  EXPECT_NEAR(left[0].y(), 2.0, 1e-12);
  EXPECT_NEAR(left[1].x(), 10.0, 1e-12);
  // A right-angle bend: the mitred corner lies at (10 - 2, 2) for a left turn.
  Polyline bend = {{0, 0}, {10, 0}, {10, 10}};
  Polyline ob = offset_polyline(bend, 2.0);
  EXPECT_NEAR(ob[1].x(), 8.0, 1e-9);
  EXPECT_NEAR(ob[1].y(), 2.0, 1e-9);
}

TEST(Geometry, PointAtAndTail) {
  Polyline l = {{0, 0}, {10, 0}, {10, 10}};
  Vec2 p, t;
  point_at(l, 15, &p, &t);
  EXPECT_NEAR(p.x(), 10, 1e-12);
  EXPECT_NEAR(p.y(), 5, 1e-12);
  EXPECT_NEAR(t.y(), 1, 1e-12);
  Polyline end = tail(l, 2.0);
  ASSERT_EQ(end.size(), 2u);
  EXPECT_NEAR(end[0].y(), 8, 1e-12);
  EXPECT_NEAR(polyline_length(end), 2.0, 1e-12);
}

TEST(Geometry, SimplifyDropsCollinearPoints) {
  Polyline l = {{0, 0}, {1, 0.01}, {2, 0}, {3, 0}, {3, 5}};
  Polyline s = simplify(l, 0.1);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[1], Vec2(3, 0));
}
