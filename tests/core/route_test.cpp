// Route arc length, sampling and resampling, checked against hand-computed values.
#include "mapprior/core/route.h"

#include <cmath>

#include <gtest/gtest.h>

#include "mapprior/core/error.h"

using namespace mapprior;

TEST(Route, ArcLengthAndPoints) {
  Route r({{0, 0}, {100, 0}, {100, 50}});
  EXPECT_DOUBLE_EQ(r.length(), 150.0);
  ASSERT_EQ(r.arc_lengths().size(), 3u);
  EXPECT_DOUBLE_EQ(r.arc_lengths()[1], 100.0);
  EXPECT_TRUE(r.point_at(120.0).isApprox(Vec2(100, 20)));
  EXPECT_TRUE(r.point_at(30.0).isApprox(Vec2(30, 0)));
  EXPECT_TRUE(r.point_at(-5.0).isApprox(Vec2(0, 0)));     // clamped
  EXPECT_TRUE(r.point_at(500.0).isApprox(Vec2(100, 50)));  // clamped
  EXPECT_TRUE(r.point_at(100.0).isApprox(Vec2(100, 0)));
}

TEST(Route, HeadingAndSmoothedDirection) {
  Route r({{0, 0}, {100, 0}, {100, 50}});
  EXPECT_NEAR(r.heading_at(50.0), 0.0, 1e-12);
  EXPECT_NEAR(r.heading_at(120.0), M_PI / 2, 1e-12);
  // At the corner, a 20 m window spans (90, 0) -> (100, 10): 45 degrees.
  EXPECT_NEAR(r.heading_at(100.0, 20.0), M_PI / 4, 1e-12);
  Vec2 d = r.direction_at(100.0, 20.0);
  EXPECT_NEAR(d.norm(), 1.0, 1e-12);
}

TEST(Route, ResampleKeepsShapeAndEnd) {
  Route r({{0, 0}, {10, 0}, {10, 5.5}});
  Route e = r.resampled(2.0);
  // 0, 2, ..., 14 (8 points) plus the end at 15.5.
  ASSERT_EQ(e.points().size(), 9u);
  EXPECT_TRUE(e.points()[5].isApprox(Vec2(10, 0)));
  EXPECT_TRUE(e.points()[6].isApprox(Vec2(10, 2)));
  EXPECT_TRUE(e.points().back().isApprox(Vec2(10, 5.5)));
  EXPECT_NEAR(e.length(), 15.5, 1e-12);
  EXPECT_THROW(r.resampled(0.0), InputError);
}

TEST(Route, TooFewPointsIsAnInputError) {
  try {
    Route r({{1, 1}, {1, 1}}, "route.geojson");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("route.geojson: the route has 1 distinct point, need at "
                                         "least 2"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(Route(Polyline{}), InputError);
}
