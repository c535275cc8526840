#include "mapprior/io/triangulate.h"

#include <random>

#include <gtest/gtest.h>

#include "mapprior/io/contours.h"

namespace mapprior {
namespace {

Ring square(double x0, double y0, double s, bool ccw = true) {
  Ring r{{x0, y0}, {x0 + s, y0}, {x0 + s, y0 + s}, {x0, y0 + s}};
  if (!ccw) std::reverse(r.begin(), r.end());
  return r;
}

void expect_ccw_in_range(const Polygon& p, const std::vector<Triangle>& tris) {
  std::size_t n = p.outer.size();
  for (const Ring& h : p.holes) n += h.size();
  for (const Triangle& t : tris)
    for (std::uint32_t i : t) EXPECT_LT(i, n);
}

TEST(Triangulate, SquareWithHoleAreaExact) {
  Polygon p{square(0, 0, 4), {square(1, 1, 2, false)}};
  std::vector<Triangle> tris;
  ASSERT_TRUE(triangulate(p, &tris));
  EXPECT_DOUBLE_EQ(triangles_area(p, tris), 16.0 - 4.0);
  // A square with a square hole has 8 vertices; a triangulation of a polygon with one hole
  // has n + 2h - 2 = 8 triangles.
  EXPECT_EQ(tris.size(), 8u);
  expect_ccw_in_range(p, tris);
}

TEST(Triangulate, OrientationOfInputDoesNotMatter) {
  Polygon p{square(0, 0, 10, false), {square(2, 2, 3, true), square(6, 6, 2, true)}};
  std::vector<Triangle> tris;
  ASSERT_TRUE(triangulate(p, &tris));
  EXPECT_DOUBLE_EQ(triangles_area(p, tris), 100.0 - 9.0 - 4.0);
}

TEST(Triangulate, ConcaveComb) {
  // A comb: 5 teeth of width 1, height 3, on a base 1 high.
  Ring r{{0, 0}, {9, 0}, {9, 4}};
  for (int k = 4; k >= 0; --k) {
    double x = 2 * k;
    if (k < 4) r.push_back({x + 1, 4});
    r.push_back({x + 1, 1});
    r.push_back({x, 1});
    r.push_back({x, 4});
  }
  r.erase(r.begin() + 3);  // drop the duplicate (9,4)->(9,1) start of the first gap
  Polygon p{r, {}};
  std::vector<Triangle> tris;
  ASSERT_TRUE(triangulate(p, &tris));
  EXPECT_DOUBLE_EQ(triangles_area(p, tris), std::abs(ring_area(r)));
}

TEST(Triangulate, CrossingRingIsRejected) {
  Polygon bow{{{0, 0}, {2, 2}, {2, 0}, {0, 2}}, {}};  // a bow tie crosses itself
  std::vector<Triangle> tris;
  EXPECT_FALSE(triangulate(bow, &tris));
  EXPECT_TRUE(tris.empty());
}

TEST(Triangulate, DegenerateInputs) {
  std::vector<Triangle> tris;
  EXPECT_TRUE(triangulate(Polygon{{{0, 0}, {1, 0}}, {}}, &tris));
  EXPECT_TRUE(tris.empty());
  Polygon collinear{{{0, 0}, {1, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 1}, {0, 1}}, {}};
  ASSERT_TRUE(triangulate(collinear, &tris));
  EXPECT_DOUBLE_EQ(triangles_area(collinear, tris), 2.0);
}

// Pixel outlines of random masks touch themselves at diagonal saddles and have many holes.
TEST(Triangulate, RandomPixelOutlinesAreExact) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 30; ++trial) {
    const int w = 40, h = 30;
    std::vector<std::uint8_t> mask(w * h);
    std::bernoulli_distribution on(trial % 2 ? 0.7 : 0.5);
    for (auto& v : mask) v = on(rng) ? 255 : 0;
    MaskRegions r = trace_regions(mask.data(), w, h, w);
    double pixels = 0;
    for (auto v : mask) pixels += v ? 1 : 0;
    double area = 0;
    for (const Polygon& p : r.polygons) {
      std::vector<Triangle> tris;
      ASSERT_TRUE(triangulate(p, &tris)) << "trial " << trial;
      area += triangles_area(p, tris);
    }
    EXPECT_DOUBLE_EQ(area, pixels) << "trial " << trial;
  }
}

TEST(Contours, RegionsHolesAndRectangles) {
  // A 6x6 ring of pixels (4x4 hole) and, separately, two pixels touching diagonally.
  const int w = 10, h = 8;
  std::vector<std::uint8_t> m(w * h, 0);
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c)
      if (r == 0 || r == 5 || c == 0 || c == 5) m[r * w + c] = 255;
  m[0 * w + 8] = 255;
  m[1 * w + 9] = 255;
  MaskRegions reg = trace_regions(m.data(), w, h, w);
  ASSERT_EQ(reg.polygons.size(), 3u);  // diagonal pixels are separate regions
  const Polygon& ring = reg.polygons[0];
  EXPECT_EQ(ring.outer.size(), 4u);
  ASSERT_EQ(ring.holes.size(), 1u);
  EXPECT_DOUBLE_EQ(ring_area(ring.outer), 36.0);
  EXPECT_DOUBLE_EQ(ring_area(ring.holes[0]), -16.0);
  EXPECT_DOUBLE_EQ(ring_area(reg.polygons[1].outer), 1.0);
  double boxes = 0;
  for (const Box2& b : region_rectangles(reg, 1)) boxes += b.size().x() * b.size().y();
  EXPECT_DOUBLE_EQ(boxes, 20.0);
}

TEST(Contours, ThinningGivesCentreLine) {
  // A 3-px thick horizontal bar, 30 px long, thins to one line along its middle row.
  const int w = 40, h = 9;
  std::vector<std::uint8_t> m(w * h, 0);
  for (int r = 3; r < 6; ++r)
    for (int c = 5; c < 35; ++c) m[r * w + c] = 255;
  auto sk = thin_mask(m.data(), w, h, w);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      if (sk[r * w + c]) EXPECT_EQ(r, 4) << "col " << c;
  auto lines = trace_skeleton(sk, w, h);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_GT(polyline_length(lines[0]), 24.0);
  EXPECT_DOUBLE_EQ(lines[0].front().y(), 4.5);
}

}  // namespace
}  // namespace mapprior
