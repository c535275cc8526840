// Procedural routes: lengths, smoothness bounds, determinism, length parsing and side streets.
#include <gtest/gtest.h>

#include <cmath>

#include "mapprior/core/error.h"
#include "mapprior/core/procedural_route.h"

using namespace mapprior;

TEST(ProceduralRoute, StraightGoesEast) {
  Route r = straight_route(500.0);
  EXPECT_DOUBLE_EQ(r.length(), 500.0);
  EXPECT_DOUBLE_EQ(r.point_at(250).x(), 250.0);
  EXPECT_DOUBLE_EQ(r.point_at(250).y(), 0.0);
  EXPECT_THROW(straight_route(0.0), InputError);
  EXPECT_THROW(straight_route(-3.0), InputError);
}

TEST(ProceduralRoute, CurvyIsSmoothBoundedAndSeeded) {
  CurvyRouteOptions opt;
  opt.seed = 7;
  Route a = curvy_route(5000.0, opt), b = curvy_route(5000.0, opt);
  opt.seed = 8;
  Route c = curvy_route(5000.0, opt);
  ASSERT_EQ(a.points().size(), b.points().size());
  for (std::size_t i = 0; i < a.points().size(); ++i) EXPECT_EQ(a.points()[i], b.points()[i]);
  EXPECT_GT((a.points().back() - c.points().back()).norm(), 1.0);
  // Unit-speed integration: the polyline is as long as asked (chords shorten it a hair).
  EXPECT_NEAR(a.length(), 5000.0, 0.5);
  EXPECT_EQ(a.points().front(), Vec2(0, 0));
  // Turning per vertex: |delta heading| <= spacing / min_radius (plus the chord's rounding).
  const auto& p = a.points();
  double max_turn = 0;
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    Vec2 u = p[i] - p[i - 1], v = p[i + 1] - p[i];
    double turn = std::abs(std::atan2(u.x() * v.y() - u.y() * v.x(), u.dot(v)));
    double spacing = (u.norm() + v.norm()) / 2;
    max_turn = std::max(max_turn, turn / spacing);
  }
  EXPECT_LE(max_turn, 1.0 / opt.min_radius * 1.01);
  EXPECT_GT(max_turn, 0.2 / opt.min_radius);  // it does curve
  EXPECT_THROW(curvy_route(0.0, opt), InputError);
  // It runs east overall: the heading stays within max_heading_deviation (plus chord rounding).
  for (std::size_t i = 1; i < p.size(); ++i) {
    Vec2 d = p[i] - p[i - 1];
    EXPECT_LE(std::abs(std::atan2(d.y(), d.x())), opt.max_heading_deviation + 0.01) << i;
  }
}

TEST(ProceduralRoute, ThirtyKilometresStayAStrip) {
  // The map raster covers the bounding box, so a curvy 30 km route must not fold into a square.
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    CurvyRouteOptions opt;
    opt.seed = seed;
    Box2 b = curvy_route(30000.0, opt).bounds();
    EXPECT_GT(b.size().x(), 30000.0 * std::cos(opt.max_heading_deviation)) << seed;
    EXPECT_LT(b.size().y(), 5000.0) << seed;
  }
}

TEST(ProceduralRoute, ParseLength) {
  EXPECT_DOUBLE_EQ(parse_length("30km"), 30000.0);
  EXPECT_DOUBLE_EQ(parse_length("500m"), 500.0);
  EXPECT_DOUBLE_EQ(parse_length("1.5 km"), 1500.0);
  EXPECT_DOUBLE_EQ(parse_length("800"), 800.0);
  for (const char* bad : {"0", "-5km", "km", "", "3 miles", "5km extra", "nan"})
    EXPECT_THROW(parse_length(bad), InputError) << bad;
  // Issue 7: a bound, so a typo like 1000000km fails at once instead of after hours.
  EXPECT_DOUBLE_EQ(parse_length("10000km"), kMaxRouteLength);
  for (const char* huge : {"10001km", "1000000km", "1e300m", "inf"})
    EXPECT_THROW(parse_length(huge), InputError) << huge;
}

TEST(ProceduralRoute, SideStreetsLeaveTheRouteAtTheMeanSpacing) {
  Route r = straight_route(20000.0);
  auto a = side_streets(r, 150.0, 64.0, 3);
  // About 20 000 / 150 = 133 branch points; a third are crossroads (two streets each).
  const double streets = static_cast<double>(a.size());
  EXPECT_GT(streets, 133 * 1.33 * 0.75);
  EXPECT_LT(streets, 133 * 1.33 * 1.25);
  int left = 0;
  for (const Polyline& p : a) {
    ASSERT_EQ(p.size(), 2u);
    EXPECT_NEAR(p[0].y(), 0.0, 1e-9);  // starts on the route
    EXPECT_GE(p[0].x(), 64.0);
    EXPECT_LE(p[0].x(), 20000.0 - 64.0);
    const Vec2 d = p[1] - p[0];
    EXPECT_NEAR(d.norm(), 64.0, 1e-9);
    EXPECT_GE(std::abs(d.y()) / 64.0, std::cos(25.0 * M_PI / 180.0) - 1e-9);  // near perpendicular
    left += d.y() > 0;
  }
  EXPECT_NEAR(left / streets, 0.5, 0.1);
  auto b = side_streets(r, 150.0, 64.0, 3);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(a[i][1].isApprox(b[i][1]));
  EXPECT_NE(side_streets(r, 150.0, 64.0, 4).size() == a.size() &&
                side_streets(r, 150.0, 64.0, 4)[0][1].isApprox(a[0][1]),
            true);
  EXPECT_TRUE(side_streets(straight_route(100.0), 150.0, 64.0, 3).empty());  // too short
  EXPECT_THROW(side_streets(r, 0.0, 64.0, 3), InputError);
}

TEST(ProceduralRoute, WidthStretchesCoverTheRouteWithTheShares) {
  Route r = straight_route(400000.0);
  const std::vector<double> shares{0.7, 0.2, 0.1};
  auto w = width_stretches(r, shares, 3);
  ASSERT_GT(w.size(), 200u);
  double at = 0, len[3] = {0, 0, 0};
  for (std::size_t i = 0; i < w.size(); ++i) {
    EXPECT_DOUBLE_EQ(w[i].s0, at);  // contiguous, in order
    if (i + 1 < w.size()) {
      EXPECT_GE(w[i].s1 - w[i].s0, 400.0);
      EXPECT_LE(w[i].s1 - w[i].s0, 1600.0);
    }
    ASSERT_GE(w[i].width_class, 0);
    ASSERT_LT(w[i].width_class, 3);
    len[w[i].width_class] += w[i].s1 - w[i].s0;
    at = w[i].s1;
  }
  EXPECT_DOUBLE_EQ(at, r.length());
  // About 400 stretches: each share within 0.05 of what was asked.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(len[k] / r.length(), shares[k], 0.05) << k;
  auto again = width_stretches(r, shares, 3);
  ASSERT_EQ(again.size(), w.size());
  for (std::size_t i = 0; i < w.size(); ++i) EXPECT_EQ(again[i].width_class, w[i].width_class);
  auto fixed = width_stretches(r, shares, 3, 2);
  ASSERT_EQ(fixed.size(), 1u);
  EXPECT_EQ(fixed[0].width_class, 2);
  EXPECT_DOUBLE_EQ(fixed[0].s1, r.length());
  EXPECT_EQ(draw_width_class(shares, 0.0), 0);
  EXPECT_EQ(draw_width_class(shares, 0.75), 1);
  EXPECT_EQ(draw_width_class(shares, 0.95), 2);
  EXPECT_THROW(draw_width_class({0.0, 0.0}, 0.5), InputError);
  EXPECT_THROW(draw_width_class({1.0, -0.5}, 0.5), InputError);
}
