// Sketches: centre lines of a road run to the window border, corridors by hand, and the
// training sketch (a road's corridor, seeded drops of part of it, nothing in the other planes).
#include <gtest/gtest.h>

#include <cmath>

#include "mapprior/core/classes.h"
#include "mapprior/core/error.h"
#include "mapprior/core/sketch.h"

using namespace mapprior;

namespace {

constexpr int S = 96;

// A 20 px (10 m) wide east-west road, rows 38..57, across the whole window, walkway beside it.
std::vector<std::uint8_t> road_window() {
  std::vector<std::uint8_t> g(kNumClasses * S * S, 0);
  for (int r = 38; r < 58; ++r)
    for (int c = 0; c < S; ++c) g[static_cast<std::size_t>(r) * S + c] = 1;
  for (int r = 58; r < 62; ++r)
    for (int c = 0; c < S; ++c)
      g[static_cast<std::size_t>(LayoutClass::kWalkway) * S * S + static_cast<std::size_t>(r) * S + c] = 1;
  return g;
}

}  // namespace

TEST(Sketch, CentreLineOfARoadRunsToTheBorder) {
  BinaryMask road(S, S);
  for (int r = 38; r < 58; ++r)
    for (int c = 0; c < S; ++c) road.at(r, c) = 1;
  BinaryMask line = road_centre_lines(road, 16);
  for (int c = 0; c < S; ++c) {
    int on = 0, row = -1;
    for (int r = 0; r < S; ++r)
      if (line.at(r, c)) ++on, row = r;
    EXPECT_EQ(on, 1) << "column " << c;  // one pixel thick, every column: up to both borders
    EXPECT_NEAR(row, 47.5, 1.0) << "column " << c;
  }
}

TEST(Sketch, CorridorsByHand) {
  BinaryMask dot(9, 9);
  dot.at(4, 4) = 1;
  BinaryMask c = corridors(dot, 2.0);
  // A disc of radius 2 around (4, 4): 13 pixels (distances 0, 1, sqrt 2, 2).
  EXPECT_EQ(c.count(), 13u);
  EXPECT_TRUE(c.at(2, 4) && c.at(4, 6) && c.at(3, 3));
  EXPECT_FALSE(c.at(2, 3) || c.at(3, 2));  // sqrt 5 > 2
  BinaryMask seg(10, 10);
  // Pixel centres of rows 4 and 5 are 0.5 from the segment; the round caps reach the centres
  // of columns 0 and 9 (0.71 from the end points), not those of rows 3 or 6 (1.5 away).
  draw_corridor(seg, Vec2(1, 5), Vec2(9, 5), 1.0);
  for (int col = 0; col < 10; ++col) EXPECT_TRUE(seg.at(4, col) && seg.at(5, col)) << col;
  EXPECT_FALSE(seg.at(3, 4) || seg.at(6, 4));
  EXPECT_EQ(seg.count(), 20u);
}

TEST(Sketch, TrainingSketchIsTheRoadsCorridor) {
  const auto g = road_window();
  SketchParams p;
  p.drop_max = 0;  // nothing dropped
  auto y = simulate_sketch(g.data(), S, S, p, 1);
  ASSERT_EQ(y.size(), g.size());
  const double radius = p.corridor_m / 0.5;  // 8 px around the centre row (about 47.5)
  for (int r = 0; r < S; ++r) {
    const float v = y[static_cast<std::size_t>(r) * S + 40];
    const double d = std::abs(r + 0.5 - 48.0);
    if (d < radius - 1.5) EXPECT_EQ(v, 1.0f) << r;
    if (d > radius + 1.5) EXPECT_EQ(v, 0.0f) << r;
  }
  double others = 0;
  for (std::size_t i = static_cast<std::size_t>(S) * S; i < y.size(); ++i) others += y[i];
  EXPECT_EQ(others, 0.0);  // only the drivable plane: the walkway is not sketched
}

TEST(Sketch, DropsPartOfTheRoadsDeterministically) {
  const auto g = road_window();
  SketchParams p;
  p.drop_max = 1.0;
  p.drop_scale_m = 8;
  auto sum = [](const std::vector<float>& v) {
    double s = 0;
    for (float x : v) s += x;
    return s;
  };
  SketchParams none = p;
  none.drop_max = 0;
  const double full = sum(simulate_sketch(g.data(), S, S, none, 1));
  bool dropped = false;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    auto a = simulate_sketch(g.data(), S, S, p, seed);
    EXPECT_EQ(a, simulate_sketch(g.data(), S, S, p, seed));
    EXPECT_LE(sum(a), full);
    dropped = dropped || sum(a) < 0.9 * full;
  }
  EXPECT_TRUE(dropped);
  p.corridor_m = 0;
  EXPECT_THROW(simulate_sketch(g.data(), S, S, p, 1), InputError);
}

TEST(Sketch, DistanceToOffByHand) {
  BinaryMask m(7, 5);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 7; ++c) m.at(r, c) = 1;
  m.at(2, 0) = 0;  // one off pixel at the left edge
  auto d = distance_to_off(m);
  EXPECT_FLOAT_EQ(d[2 * 7 + 0], 0.0f);
  EXPECT_FLOAT_EQ(d[2 * 7 + 3], 3.0f);
  EXPECT_FLOAT_EQ(d[0 * 7 + 1], std::sqrt(5.0f));  // (0, 1) to (2, 0)
  EXPECT_FLOAT_EQ(d[4 * 7 + 6], std::sqrt(4.0f + 36.0f));
  // The window border is not off: a road running out of the window keeps its width there.
  BinaryMask road(S, S);
  for (int r = 38; r < 58; ++r)
    for (int c = 0; c < S; ++c) road.at(r, c) = 1;
  auto dr = distance_to_off(road);
  EXPECT_FLOAT_EQ(dr[47 * S + 0], 10.0f);  // row 47 is 10 px from row 37 (off) and 11 from 58
  EXPECT_FLOAT_EQ(dr[47 * S + S / 2], 10.0f);
}

TEST(Sketch, WidthClassesSetTheCorridor) {
  EXPECT_EQ(road_width_class(0.5), 0);
  EXPECT_EQ(road_width_class(3.9), 0);
  EXPECT_EQ(road_width_class(4.0), 1);
  EXPECT_EQ(road_width_class(5.9), 1);
  EXPECT_EQ(road_width_class(6.0), 2);
  EXPECT_EQ(road_width_class(30.0), 2);
  // Roads of 6, 10 and 14 m (12, 20 and 28 px): half widths 3, 5 and 7 m, so narrow, medium and
  // wide, whose corridors are 4, 6 and 8 m (8, 12 and 16 px) in radius.
  SketchParams p;
  p.drop_max = 0;  // keep every line
  p.widths = true;
  for (auto [road_px, radius_px] : {std::pair{12, 8}, std::pair{20, 12}, std::pair{28, 16}}) {
    std::vector<std::uint8_t> g(kNumClasses * S * S, 0);
    const int r0 = 48 - road_px / 2;
    for (int r = r0; r < r0 + road_px; ++r)
      for (int c = 0; c < S; ++c) g[static_cast<std::size_t>(r) * S + c] = 1;
    auto y = simulate_sketch(g.data(), S, S, p, 1);
    int rows = 0;
    for (int r = 0; r < S; ++r) rows += y[static_cast<std::size_t>(r) * S + S / 2] > 0.5f;
    // The centre line is one row near 47.5; the corridor spans 2 radius + 1 rows, give or take one.
    EXPECT_NEAR(rows, 2 * radius_px + 1, 1) << road_px << " px road";
    p.widths = false;
    auto plain = simulate_sketch(g.data(), S, S, p, 1);
    p.widths = true;
    rows = 0;
    for (int r = 0; r < S; ++r) rows += plain[static_cast<std::size_t>(r) * S + S / 2] > 0.5f;
    EXPECT_NEAR(rows, 2 * 8 + 1, 1) << road_px << " px road, plain sketch";
  }
}
