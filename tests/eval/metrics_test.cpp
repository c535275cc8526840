// Metrics against values computed by hand on tiny arrays (the computation is in each comment).
#include "mapprior/eval/metrics.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "mapprior/core/error.h"

namespace mapprior {
namespace {

// Two windows, 2 classes, 1 x 4 px. Class 1 never appears in the ground truth.
//   window 1, class 0: p = [0.9, 0.62, 0.42, 0.1], gt = [1, 1, 0, 0]
//   window 2, class 0: p = [0.57, 0.32, 0.8, 0.0], gt = [1, 1, 1, 0]
// t = 0.50: w1 on {0,1}: I 2 U 2; w2 on {0,2}: I 2 U 3   -> 4/5 = 0.8 (not the window mean 0.833)
// t = 0.30: w1 on {0,1,2}: I 2 U 3; w2 on {0,1,2}: I 3 U 3 -> 5/6 (the best)
// t = 0.35, 0.40: w1 I 2 U 3; w2 on {0,2}: I 2 U 3 -> 4/6
// t = 0.45, 0.55: w1 I 2 U 2; w2 I 2 U 3 -> 4/5
// t = 0.60: w1 on {0,1} I 2 U 2; w2 on {2} I 1 U 3 -> 3/5
// t = 0.65, 0.70: w1 on {0} I 1 U 2; w2 on {2} I 1 U 3 -> 2/5
TEST(IoU, DatasetLevelBestThresholdAndAbsentClass) {
  const std::vector<float> p1 = {0.9f, 0.62f, 0.42f, 0.1f, 0.2f, 0.2f, 0.2f, 0.2f};
  const std::vector<std::uint8_t> g1 = {1, 1, 0, 0, 0, 0, 0, 0};
  const std::vector<float> p2 = {0.57f, 0.32f, 0.8f, 0.0f, 0.9f, 0.0f, 0.0f, 0.0f};
  const std::vector<std::uint8_t> g2 = {1, 1, 1, 0, 0, 0, 0, 0};
  IoUAccumulator acc(2);
  acc.add(p1.data(), g1.data(), 1, 4);
  acc.add(p2.data(), g2.data(), 1, 4);
  IoUResult r = acc.result();
  const double expected[9] = {5.0 / 6, 4.0 / 6, 4.0 / 6, 4.0 / 5, 4.0 / 5,
                              4.0 / 5, 3.0 / 5, 2.0 / 5, 2.0 / 5};
  for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(r.classes[0].iou_at(i), expected[i]) << i;
  EXPECT_TRUE(r.classes[0].present);
  EXPECT_EQ(r.classes[0].gt_pixels, 5u);
  EXPECT_DOUBLE_EQ(r.classes[0].iou, 0.8);
  EXPECT_DOUBLE_EQ(r.classes[0].best_iou, 5.0 / 6);
  EXPECT_DOUBLE_EQ(r.classes[0].best_threshold, 0.30);
  EXPECT_FALSE(r.classes[1].present);  // n/a, and not part of the mean
  ASSERT_TRUE(r.miou.has_value());
  EXPECT_DOUBLE_EQ(*r.miou, 0.8);
  EXPECT_DOUBLE_EQ(*r.miou_best, 5.0 / 6);
  nlohmann::json j = to_json(r);
  EXPECT_TRUE(j["classes"]["class_1"]["iou"].is_null());
}

TEST(IoU, NoClassPresentGivesNoMean) {
  IoUAccumulator acc(1);
  const std::vector<float> p = {0.9f, 0.1f};
  const std::vector<std::uint8_t> g = {0, 0};
  acc.add(p.data(), g.data(), 1, 2);
  EXPECT_FALSE(acc.result().miou.has_value());
}

// uint8 p * 255: 128 is on at 0.5 (128/255 = 0.502), 127 is off. The invalid pixel is left out.
// gt [1, 1, 0], pred [128, 127, 255], valid [1, 1, 0] -> I 1, U 2 -> 0.5.
TEST(IoU, Uint8AndValidMask) {
  IoUAccumulator acc(1);
  const std::vector<std::uint8_t> p = {128, 127, 255}, g = {1, 1, 0}, v = {1, 1, 0};
  acc.add_u8(p.data(), g.data(), 1, 3, v.data());
  EXPECT_DOUBLE_EQ(acc.result().classes[0].iou, 0.5);
}

// X = {[1,0,0,1], [1,1,0,0]} -> mean [1, .5, 0, .5]
// Y = {[.2,.1,.3,.7] -> [0,0,0,1], [.5,.9,.6,.51] -> [1,1,1,1]} -> mean [.5, .5, .5, 1]
// diff [.5, 0, -.5, -.5] -> .25 + 0 + .25 + .25 = 0.75
TEST(Mmd, LinearTwoPlusTwo) {
  LinearMmd mmd(4);
  const std::vector<std::uint8_t> x1 = {1, 0, 0, 1}, x2 = {1, 1, 0, 0};
  const std::vector<float> y1 = {0.2f, 0.1f, 0.3f, 0.7f}, y2 = {0.5f, 0.9f, 0.6f, 0.51f};
  EXPECT_THROW(mmd.value(), InputError);
  mmd.add_real(x1.data());
  mmd.add_real(x2.data());
  mmd.add_generated(y1.data());
  mmd.add_generated(y2.data());
  EXPECT_DOUBLE_EQ(mmd.value(), 0.75);
}

// Unbiased linear MMD² = (‖Sx‖² − ΣSx)/(n(n−1)) + (‖Sy‖² − ΣSy)/(m(m−1)) − 2 Sx·Sy/(nm).
// The sets of LinearTwoPlusTwo: Sx = [2,1,0,1], Sy (binarised) = [1,1,1,2]:
//   (6 − 4)/2 + (7 − 5)/2 − 2·5/4 = 1 + 1 − 2.5 = −0.5
// Per dimension, (x̄ − ȳ)² − x̄(1−x̄)/(n−1) − ȳ(1−ȳ)/(m−1): 0 + (0 − .25 − .25) + 0 + 0 = −0.5.
// X = {[1,0], [1,1]}, Y = {[0,0], [0,1]}: Sx = [2,1], Sy = [0,1]: (5−3)/2 + 0 − 2·1/4 = 0.5,
// while the biased value is ‖[1,.5] − [0,.5]‖² = 1.
TEST(Mmd, LinearUnbiasedByHand) {
  LinearMmd mmd(4);
  const std::vector<std::uint8_t> x1 = {1, 0, 0, 1}, x2 = {1, 1, 0, 0};
  const std::vector<float> y1 = {0.2f, 0.1f, 0.3f, 0.7f}, y2 = {0.5f, 0.9f, 0.6f, 0.51f};
  mmd.add_real(x1.data());
  EXPECT_THROW(mmd.value_unbiased(), InputError);  // needs 2 per set
  mmd.add_real(x2.data());
  mmd.add_generated(y1.data());
  mmd.add_generated(y2.data());
  EXPECT_DOUBLE_EQ(mmd.value_unbiased(), -0.5);

  LinearMmd a(2), real_only(2), b(2);
  const std::vector<std::uint8_t> p = {1, 0}, q = {1, 1}, r = {0, 0}, t = {0, 1};
  a.add_real(p.data());
  a.add_real(q.data());
  a.add_generated(r.data());
  a.add_generated(t.data());
  EXPECT_DOUBLE_EQ(a.value(), 1.0);
  EXPECT_DOUBLE_EQ(a.value_unbiased(), 0.5);
  // The real windows of another accumulator count as if added here.
  real_only.add_real(p.data());
  real_only.add_real(q.data());
  b.add_real_of(real_only);
  b.add_generated(r.data());
  b.add_generated(t.data());
  EXPECT_EQ(b.real_count(), 2u);
  EXPECT_DOUBLE_EQ(b.value_unbiased(), 0.5);
}

// Groups of generated samples give what a separate run with each group and the pooled σ² gives.
// X = {0, 1}, Y = {3, 4 | 10, 11 | 20}, groups {0, 0, 1, 1, 2}: group 2 has one sample (n/a);
// the -1 sample only counts overall.
TEST(Mmd, RbfGroupsMatchSeparateRuns) {
  Eigen::MatrixXf x(1, 2), y(1, 6);
  x << 0, 1;
  y << 3, 4, 10, 11, 20, 7;
  const std::vector<int> groups = {0, 0, 1, 1, 2, -1};
  std::vector<std::optional<RbfMmdResult>> per;
  RbfMmdResult all = rbf_mmd(x, y, 0, &groups, &per);
  EXPECT_DOUBLE_EQ(all.mmd2, rbf_mmd(x, y).mmd2);
  ASSERT_EQ(per.size(), 3u);
  ASSERT_TRUE(per[0] && per[1]);
  EXPECT_FALSE(per[2].has_value());
  EXPECT_NEAR(per[0]->mmd2, rbf_mmd(x, y.leftCols(2), all.sigma2).mmd2, 1e-12);
  EXPECT_NEAR(per[1]->mmd2, rbf_mmd(x, y.middleCols(2, 2), all.sigma2).mmd2, 1e-12);
  EXPECT_EQ(per[1]->n_generated, 2u);
  EXPECT_DOUBLE_EQ(per[1]->sigma2, all.sigma2);
  const std::vector<int> short_groups = {0, 0};
  EXPECT_THROW(rbf_mmd(x, y, 0, &short_groups, &per), InputError);
}

// 1-D points X = {0, 1}, Y = {3, 4}, σ² = 1, k = exp(-d²/2).
// Kxx: d²(0,1) = 1 -> Σ_{i≠j}/(2·1) = e^-0.5;  Kyy: d²(3,4) = 1 -> e^-0.5
// Kxy: d² = 9, 16, 4, 9 -> (2e^-4.5 + e^-8 + e^-2) / 4
// MMD²_u = 2e^-0.5 - (2e^-4.5 + e^-8 + e^-2) / 2 = 1.2130613 - 0.0789444 = 1.1341170
// Median heuristic: pooled d² = {1, 9, 16, 4, 9, 1} -> sorted 1 1 4 9 9 16 -> (4 + 9)/2 = 6.5
TEST(Mmd, RbfKnownBandwidthAndMedian) {
  Eigen::MatrixXf x(1, 2), y(1, 2);
  x << 0, 1;
  y << 3, 4;
  RbfMmdResult r = rbf_mmd(x, y, 1.0);
  EXPECT_NEAR(r.mmd2, 1.1341170, 1e-6);
  EXPECT_NEAR(r.mmd2, 2 * std::exp(-0.5) - (2 * std::exp(-4.5) + std::exp(-8) + std::exp(-2)) / 2,
              1e-9);
  EXPECT_DOUBLE_EQ(r.sigma2, 1.0);
  EXPECT_DOUBLE_EQ(r.median_sq_dist, 6.5);
  RbfMmdResult m = rbf_mmd(x, y);
  EXPECT_DOUBLE_EQ(m.sigma2, 6.5);
  // Same sets: MMD²_u of a set with itself is Kxx + Kyy - 2 Kxy with Kxy including the diagonal:
  // X = Y = {0, 1}, σ² = 1: e^-0.5 + e^-0.5 - 2 (2·1 + 2e^-0.5)/4 = e^-0.5 - 1 < 0 (unbiased).
  RbfMmdResult same = rbf_mmd(x, x, 1.0);
  EXPECT_NEAR(same.mmd2, std::exp(-0.5) - 1, 1e-9);
  EXPECT_THROW(rbf_mmd(x.leftCols(1), y, 1.0), InputError);
}

// 1 class, 4 x 4 windows, pool 2 -> 2 x 2 averages of binarised values.
TEST(Mmd, RbfPoolsBinarisedWindows) {
  RbfMmdOptions o;
  o.pool = 2;
  o.sigma2 = 0.5;
  RbfMmd mmd(1, 4, 4, o);
  EXPECT_EQ(mmd.pooled_dims(), 4u);
  // a: top-left block 3 of 4 on -> [0.75, 0, 0, 0]; b: all on -> [1, 1, 1, 1]
  const std::vector<std::uint8_t> a = {1, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<std::uint8_t> b(16, 1);
  // c: p = 0.6 everywhere (on) -> [1,1,1,1]; d: 0.4 everywhere (off) except the bottom-right
  // block's last pixel 0.9 -> [0, 0, 0, 0.25]
  std::vector<float> c(16, 0.6f), d(16, 0.4f);
  d[15] = 0.9f;
  mmd.add_real(a.data());
  mmd.add_real(b.data());
  mmd.add_generated(c.data());
  mmd.add_generated(d.data());
  Eigen::MatrixXf x(4, 2), y(4, 2);
  x << 0.75, 1, 0, 1, 0, 1, 0, 1;
  y << 1, 0, 1, 0, 1, 0, 1, 0.25;
  RbfMmdResult r = mmd.result();
  EXPECT_NEAR(r.mmd2, rbf_mmd(x, y, 0.5).mmd2, 1e-9);
  EXPECT_EQ(r.n_real, 2u);
}

TEST(Mmd, RbfReservoirCapIsDeterministic) {
  RbfMmdOptions o;
  o.pool = 1;
  o.max_windows = 3;
  o.seed = 7;
  auto run = [&] {
    RbfMmd mmd(1, 1, 2, o);
    for (int i = 0; i < 20; ++i) {
      const std::vector<std::uint8_t> w = {std::uint8_t(i % 2), std::uint8_t(i % 3 == 0)};
      mmd.add_real(w.data());
      mmd.add_generated(w.data());
    }
    return mmd.result();
  };
  RbfMmdResult a = run(), b = run();
  EXPECT_EQ(a.n_real, 3u);
  EXPECT_EQ(a.n_generated, 3u);
  EXPECT_EQ(a.mmd2, b.mmd2);
}

// One class present, one absent; 1 x 7 px, the last pixel invalid.
// class 0: bin 0 [0, 1/15): p .05 (y 0), .02 (y 1): n 2, conf .035, acc .5 -> 2·.465 = .93
//          bin 7 [7/15, 8/15): p .50 (y 1), .52 (y 0): n 2, conf .51, acc .5 -> 2·.01 = .02
//          bin 14: p .95 (y 1), 1.0 (y 1, clamped into the last bin): conf .975 -> 2·.025 = .05
//          ECE = (.93 + .02 + .05) / 6 = 1/6
// class 1: p .1 everywhere, y 0: bin 1, n 6, conf .1, acc 0 -> .6 ; ECE_1 = .1
// pooled over all classes: (1.0 + .6) / 12 = 0.13333
TEST(Ece, FifteenBinsByHand) {
  const std::vector<float> p = {0.05f, 0.02f, 0.5f, 0.52f, 0.95f, 1.0f, 0.9f,
                                0.1f,  0.1f,  0.1f, 0.1f,  0.1f,  0.1f, 0.1f};
  const std::vector<std::uint8_t> g = {0, 1, 1, 0, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<std::uint8_t> valid = {1, 1, 1, 1, 1, 1, 0};
  EceAccumulator ece(2, 15);
  ece.add(p.data(), g.data(), 1, 7, valid.data());
  EceResult r = ece.result();
  ASSERT_TRUE(r.ece.has_value());
  EXPECT_NEAR(*r.ece, 1.0 / 6, 1e-7);
  EXPECT_NEAR(*r.ece_all, 1.6 / 12, 1e-7);
  EXPECT_NEAR(*r.class_ece[1], 0.1, 1e-7);
  EXPECT_FALSE(r.present[1]);
  EXPECT_EQ(r.bins[0].n, 2u);
  EXPECT_EQ(r.bins[7].n, 2u);
  EXPECT_EQ(r.bins[14].n, 2u);
  const std::vector<float> bad = {1.5f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_THROW(ece.add(bad.data(), g.data(), 1, 7), InputError);
}

BinaryMask mask_from(const std::vector<std::string>& rows) {
  BinaryMask m(static_cast<int>(rows[0].size()), static_cast<int>(rows.size()));
  for (int r = 0; r < m.height; ++r)
    for (int c = 0; c < m.width; ++c) m.at(r, c) = rows[r][c] == '#';
  return m;
}

// Two blobs that each touch only diagonally: 2 components with 8-connectivity (4 with 4).
// 25 px at 0.5 m = 6.25 m² = 6.25e-6 km² -> 2 / 6.25e-6 = 320000 per km².
TEST(LayoutStats, ComponentsEightConnected) {
  BinaryMask m = mask_from({"##...", "#....", ".#..#", "....#", "...#."});
  EXPECT_EQ(count_components(m), 2);
  std::vector<std::uint8_t> planes(kNumClasses * 25, 0);
  for (int i = 0; i < 25; ++i) planes[i] = m.data[i] ? 255 : 0;
  LayoutStats s = layout_stats(planes.data(), 5, 5, nullptr, 0.5);
  EXPECT_EQ(s.drivable_components, 2u);
  EXPECT_NEAR(*s.components_per_km2(), 320000.0, 1e-6);
  EXPECT_DOUBLE_EQ(s.area_fraction(0), 7.0 / 25);
}

// A plus of two 5-px-wide roads across a 41 x 41 raster thins to a cross whose centre has four
// separate neighbour runs: one junction.
TEST(LayoutStats, PlusHasOneJunction) {
  BinaryMask plus(41, 41);
  for (int r = 0; r < 41; ++r)
    for (int c = 0; c < 41; ++c) plus.at(r, c) = (r >= 18 && r <= 22) || (c >= 18 && c <= 22);
  BinaryMask skel = zhang_suen_thin(plus);
  EXPECT_EQ(skel.at(20, 20), 1);
  EXPECT_EQ(count_junctions(skel), 1);
  // Two 40-px lines; thinning eats up to half the road width (2-3 px) at each open end.
  EXPECT_GE(skeleton_length_px(skel), 64);
  EXPECT_LE(skeleton_length_px(skel), 80);
  // A T has one junction too; a diagonal band and an L have none (Zhang-Suen staircases and
  // corners are not branch points).
  BinaryMask t(41, 41), diag(30, 30), ell(30, 30);
  for (int r = 0; r < 41; ++r)
    for (int c = 0; c < 41; ++c) t.at(r, c) = (r >= 2 && r <= 6) || (c >= 18 && c <= 22 && r > 6);
  EXPECT_EQ(count_junctions(zhang_suen_thin(t)), 1);
  for (int r = 0; r < 30; ++r)
    for (int c = 0; c < 30; ++c) {
      diag.at(r, c) = std::abs(r - c) <= 1;
      ell.at(r, c) = (r >= 20 && r <= 24 && c >= 5) || (c >= 5 && c <= 9 && r <= 24);
    }
  EXPECT_EQ(count_junctions(zhang_suen_thin(diag)), 0);
  EXPECT_EQ(count_junctions(zhang_suen_thin(ell)), 0);
}

// A hand-drawn skeleton, 30 x 12 px:
//   row 5, cols 0..29: a road;  col 10, rows 2..4: a 3-px spur up;  col 20, rows 6..11: a 6-px
//   branch down to the bottom edge;  row 9, cols 2..4: a free-standing 3-px line.
// Branch pixels: (5,10) and (5,20) (neighbour runs W, E and N or S). Walks from the end points
// to the first pixel beside a branch pixel, + 1 for the step onto it:
//   spur (2,10) -> (4,10): 2 + 1 = 3 px;  branch down (11,20) -> (6,20): 5 + 1 = 6 px;
//   left road (5,0) -> (5,9): 9 + 1 = 10 px;  right road (5,29) -> (5,21): 8 + 1 = 9 px;
//   the free line (9,2) -> (9,4) meets no junction: never a spur. Road 11..19: no end point.
// max 6: only the spur goes (6 is not < 6): 42 - 3 = 39 px, junction (5,10) is a plain road
//   pixel again -> 1 junction. max 6.5: the branch down goes too -> 33 px, 0 junctions.
// max 1000: every walk that meets a junction goes: 42 - 3 - 6 - 10 - 9 = 14 px.
TEST(LayoutStats, PruneSpursByHand) {
  BinaryMask s(30, 12);
  for (int c = 0; c < 30; ++c) s.at(5, c) = 1;
  for (int r = 2; r <= 4; ++r) s.at(r, 10) = 1;
  for (int r = 6; r <= 11; ++r) s.at(r, 20) = 1;
  for (int c = 2; c <= 4; ++c) s.at(9, c) = 1;
  ASSERT_EQ(s.count(), 42u);
  EXPECT_EQ(count_junctions(s), 2);
  BinaryMask a = prune_spurs(s, 6.0);
  EXPECT_EQ(a.count(), 39u);
  for (int r = 2; r <= 4; ++r) EXPECT_EQ(a.at(r, 10), 0) << r;
  EXPECT_EQ(a.at(5, 10), 1);
  EXPECT_EQ(count_junctions(a), 1);
  BinaryMask b = prune_spurs(s, 6.5);
  EXPECT_EQ(b.count(), 33u);
  EXPECT_EQ(count_junctions(b), 0);
  EXPECT_EQ(b.at(9, 3), 1);  // no junction: kept
  EXPECT_EQ(prune_spurs(s, 0).data, s.data);
  BinaryMask c = prune_spurs(s, 1000);
  EXPECT_EQ(c.count(), 14u);
  EXPECT_EQ(c.at(5, 15), 1);  // between the two junctions
  EXPECT_EQ(c.at(9, 2), 1);
}

// 8 x 7 mask, '.' = off. Holes (4-connected off regions not touching the border): (1,1), 1 px;
// (1,4)-(1,5), 2 px; the 8-px ring in rows 3..5, cols 1..3 around the on pixel (4,2). The off
// pixel (6,6) touches the border.
// max 2: the 1 and 2 px holes fill (3 px); max 8: the 8 px hole too; max 0: nothing.
TEST(LayoutStats, FillHolesByHand) {
  BinaryMask m = mask_from({"########",
                            "#.##..##",
                            "########",
                            "#...####",
                            "#.#.####",
                            "#...####",
                            "######.#"});
  const std::size_t on = m.count();
  EXPECT_EQ(on, 56u - 1 - 2 - 8 - 1);
  EXPECT_EQ(fill_holes(m, 0).data, m.data);
  BinaryMask a = fill_holes(m, 2);
  EXPECT_EQ(a.count(), on + 3);
  EXPECT_EQ(a.at(1, 1), 1);
  EXPECT_EQ(a.at(1, 5), 1);
  EXPECT_EQ(a.at(3, 1), 0);
  BinaryMask b = fill_holes(m, 8);
  EXPECT_EQ(b.count(), on + 11);
  EXPECT_EQ(b.at(6, 6), 0);  // on the border: never a hole
  // Diagonal off pixels are separate 4-connected holes: each 1 px.
  BinaryMask d = mask_from({"#####", "#.###", "##.##", "#####"});
  EXPECT_EQ(fill_holes(d, 1).count(), 20u);
}

// A road with a row of pinholes along its middle (every 6 px) thins into a chain of loops, two
// branch points each; filling holes of up to 4 m² (16 px) removes them.
TEST(LayoutStats, PinholesAreFilledBeforeThinning) {
  const int W = 90, H = 30, n = W * H;
  std::vector<std::uint8_t> p(kNumClasses * n, 0);
  for (int r = 10; r <= 20; ++r)
    for (int c = 0; c < W; ++c) p[r * W + c] = 255;
  for (int c = 6; c < W - 6; c += 6) p[15 * W + c] = 0;
  LayoutStatsOptions raw;
  raw.fill_holes_m2 = 0;
  EXPECT_GE(layout_stats(p.data(), H, W, nullptr, 0.5, raw).junctions, 10u);
  const LayoutStats filled = layout_stats(p.data(), H, W, nullptr, 0.5);
  EXPECT_EQ(filled.junctions, 0u);
  EXPECT_NEAR(filled.road_km, 0.0445, 1e-12);  // one line across: 89 px
  EXPECT_DOUBLE_EQ(filled.area_fraction(0), (11.0 * W - 13) / n);  // the holes stay in the area
}

// layout_stats prunes before cropping the border padding: a 5-px-wide T stem that leaves the
// raster after 5 px runs on through the padding and stays a junction. A 7 x 6 px bump on a
// road's edge (a driveway stub) thins into a short side branch: a spur, pruned at 8 m (16 px).
TEST(LayoutStats, SpurPruningKeepsRoadsLeavingTheRaster) {
  const int W = 80, H = 40, n = W * H;
  std::vector<std::uint8_t> t(kNumClasses * n, 0), bump(kNumClasses * n, 0);
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      t[r * W + c] = (r >= 30 && r <= 34) || (c >= 38 && c <= 42 && r > 34) ? 255 : 0;
      bump[r * W + c] = (r >= 18 && r <= 22) || (r >= 12 && r < 18 && c >= 38 && c <= 44) ? 255 : 0;
    }
  LayoutStatsOptions off;
  off.spur_prune_m = 0;
  EXPECT_EQ(layout_stats(t.data(), H, W, nullptr, 0.5).junctions, 1u);
  EXPECT_EQ(layout_stats(t.data(), H, W, nullptr, 0.5, off).junctions, 1u);
  const LayoutStats raw = layout_stats(bump.data(), H, W, nullptr, 0.5, off);
  const LayoutStats pruned = layout_stats(bump.data(), H, W, nullptr, 0.5);
  EXPECT_EQ(raw.junctions, 1u);
  EXPECT_EQ(pruned.junctions, 0u);
  EXPECT_LT(pruned.road_km, raw.road_km);
  EXPECT_NEAR(pruned.road_km, 0.0395, 0.001);  // the 80-px road alone: 79 px
  LayoutStatsOptions bad;
  bad.spur_prune_m = -1;
  EXPECT_THROW(layout_stats(bump.data(), H, W, nullptr, 0.5, bad), InputError);
}

// 60 x 20 raster. Drivable: rows 9..11, all 60 columns. Divider: rows 10..11, cols 5..44.
// Zhang-Suen, divider: sub-iteration 1 removes all of row 11 (N·E·S = 0, E·S·W = 0, A = 1) and
// the two row-10 corners (10,5) and (10,44); row 10 cols 6..43 stays (38 px, A = 2 inside,
// B = 1 at the ends) -> 37 px = 18.5 m.
// Drivable, unpadded: sub-iteration 1 removes row 11, (9,0), (9,59), (10,59); sub-iteration 2
// removes row 9 and (10,0), (10,58) -> row 10 cols 1..57 (57 px) -> 56 px = 28 m.
// layout_stats pads by replicating the border (border_pad 32), so the same erosion happens
// 32 px outside, and the cropped skeleton is row 10 cols 0..59 -> 59 px = 29.5 m.
// Divider per road km = 18.5 / 29.5; crossings: 2 blobs / 0.0295 km = 67.80 per km.
TEST(LayoutStats, DividerLengthOnStraightRoad) {
  const int W = 60, H = 20, n = W * H;
  std::vector<std::uint8_t> planes(kNumClasses * n, 0);
  auto set = [&](LayoutClass c, int r, int col) { planes[int(c) * n + r * W + col] = 255; };
  for (int r = 9; r <= 11; ++r)
    for (int c = 0; c < W; ++c) set(LayoutClass::kDrivable, r, c);
  for (int r = 10; r <= 11; ++r)
    for (int c = 5; c <= 44; ++c) set(LayoutClass::kDivider, r, c);
  for (int r = 9; r <= 11; ++r) {
    set(LayoutClass::kPedCrossing, r, 50);
    set(LayoutClass::kPedCrossing, r, 53);
  }
  BinaryMask div(W, H);
  for (int i = 0; i < n; ++i) div.data[i] = planes[5 * n + i] != 0;
  BinaryMask skel = zhang_suen_thin(div);
  EXPECT_EQ(skel.count(), 38u);
  for (int c = 6; c <= 43; ++c) EXPECT_EQ(skel.at(10, c), 1) << c;

  BinaryMask road(W, H);
  for (int i = 0; i < n; ++i) road.data[i] = planes[i] != 0;
  BinaryMask road_skel = zhang_suen_thin(road);
  EXPECT_EQ(road_skel.count(), 57u);
  EXPECT_NEAR(skeleton_length_px(road_skel), 56, 1e-12);

  LayoutStats s = layout_stats(planes.data(), H, W, nullptr, 0.5);
  EXPECT_NEAR(s.divider_km, 0.0185, 1e-12);
  EXPECT_NEAR(s.road_km, 0.0295, 1e-12);
  EXPECT_NEAR(*s.divider_per_road_km(), 18.5 / 29.5, 1e-9);
  EXPECT_EQ(s.junctions, 0u);
  EXPECT_EQ(s.crossings, 2u);
  EXPECT_NEAR(*s.crossings_per_km(), 2 / 0.0295, 1e-6);
  LayoutStatsOptions unpadded;  // spur pruning would raise the padding to the spur length
  unpadded.border_pad = 0;
  unpadded.spur_prune_m = 0;
  EXPECT_NEAR(layout_stats(planes.data(), H, W, nullptr, 0.5, unpadded).road_km, 0.028, 1e-12);
}

// 64 x 64, borders every 16 px (rows and cols 16, 32, 48); only drivable varies with the column.
// Smooth, v = 4·col: every horizontal pair differs by 4, vertical pairs by 0.
//   border: 192 horizontal pairs · 4 + 192 vertical · 0 over 384 pairs = 2
//   inside: 3840 · 4 + 3840 · 0 over 7680 = 2 -> ratio 1 (other classes add 0 to both sums and
//   the same pair count per class to both means, so the ratio is unchanged)
// Jump, v = 100 + 4·(col mod 16): inside still 4 per horizontal pair -> 2; across a column
//   border 160 -> 100 = 60 -> (192 · 60) / 384 = 30 -> ratio 15.
TEST(LayoutStats, SeamScore) {
  auto make = [](bool jump) {
    LayoutRaster r(64, 64, GeoReference::local(0, 32));
    r.is_probability = true;
    for (int row = 0; row < 64; ++row)
      for (int col = 0; col < 64; ++col)
        r.at(LayoutClass::kDrivable, row, col) =
            static_cast<std::uint8_t>(jump ? 100 + 4 * (col % 16) : 4 * col);
    return r;
  };
  LayoutStatsOptions o;
  o.seams = SeamLines::every(16, 64, 64);
  ASSERT_EQ(o.seams.rows, (std::vector<int>{16, 32, 48}));
  LayoutStats smooth = layout_stats(make(false), o), jump = layout_stats(make(true), o);
  EXPECT_EQ(smooth.seam_border_pairs, 6u * 384);
  EXPECT_EQ(smooth.seam_interior_pairs, 6u * 7680);
  EXPECT_NEAR(*smooth.seam_score(), 1.0, 1e-12);
  EXPECT_NEAR(*jump.seam_score(), 15.0, 1e-12);
  EXPECT_FALSE(layout_stats(make(true)).seam_score().has_value());  // no seam lines given
}

// The jump raster of SeamScore (v = 100 + 4·(col mod 16), borders every 16 px), split by label:
// label 0 = cols 0..31, label 1 = rows 0..31 of cols 32..63, the rest -1. Pairs across labels
// do not count. Per class:
//   label 0: horizontal 31 pairs x 64 rows, 64 across col 16 (Δ 60/255), 1920 inside (Δ 4/255);
//            vertical 63 x 32, 96 across rows 16/32/48, 1920 inside (Δ 0)
//            -> border 160 pairs, inside 3840: ratio (64·60/160) / (1920·4/3840) = 24/2 = 12
//   label 1: horizontal 31 x 32 rows: 32 across col 48, 960 inside; vertical 31 x 32: 32 across
//            row 16, 960 inside -> border 64, inside 1920: (32·60/64) / (960·4/1920) = 15
TEST(SeamStats, ByLabelAndWholeMap) {
  LayoutRaster r(64, 64, GeoReference::local(0, 32));
  r.is_probability = true;
  for (int row = 0; row < 64; ++row)
    for (int col = 0; col < 64; ++col)
      r.at(LayoutClass::kDrivable, row, col) = static_cast<std::uint8_t>(100 + 4 * (col % 16));
  std::vector<std::int16_t> label(64 * 64, -1);
  for (int row = 0; row < 64; ++row)
    for (int col = 0; col < 64; ++col)
      label[row * 64 + col] = col < 32 ? 0 : row < 32 ? 1 : -1;
  const SeamLines seams = SeamLines::every(16, 64, 64);
  auto by = seam_stats_by_label(r.data().data(), 64, 64, nullptr, seams, label.data(), 2);
  ASSERT_EQ(by.size(), 2u);
  EXPECT_EQ(by[0].border_pairs, 6u * 160);
  EXPECT_EQ(by[0].interior_pairs, 6u * 3840);
  EXPECT_NEAR(*by[0].score(), 12.0, 1e-12);
  EXPECT_NEAR(*by[0].border_mean(), 64 * 60 / 255.0 / (6 * 160), 1e-12);
  EXPECT_NEAR(*by[0].interior_mean(), 1920 * 4 / 255.0 / (6 * 3840), 1e-12);
  EXPECT_EQ(by[1].border_pairs, 6u * 64);
  EXPECT_NEAR(*by[1].score(), 15.0, 1e-12);
  // The whole map: what layout_stats reports (SeamScore: 15).
  SeamStats all = seam_stats(r.data().data(), 64, 64, nullptr, seams);
  LayoutStatsOptions o;
  o.seams = seams;
  EXPECT_NEAR(*all.score(), 15.0, 1e-12);
  EXPECT_EQ(all.border_pairs, layout_stats(r, o).seams().border_pairs);
  nlohmann::json j = to_json(all);
  EXPECT_NEAR(j["score"].get<double>(), 15.0, 1e-12);
  EXPECT_FALSE(SeamStats{}.score().has_value());
}

TEST(LayoutStats, PoolsTotalsAndSkipsInvalid) {
  LayoutRaster r(10, 10);
  for (int c = 0; c < 10; ++c) r.at(LayoutClass::kWalkway, 0, c) = 255;
  r.valid().assign(100, 1);
  for (int c = 0; c < 10; ++c) r.valid()[9 * 10 + c] = 0;  // last row unmapped
  LayoutStats a = layout_stats(r), b = layout_stats(r);
  a.add(b);
  EXPECT_EQ(a.valid_pixels, 180u);
  EXPECT_DOUBLE_EQ(a.area_fraction(2), 20.0 / 180);
  EXPECT_FALSE(a.junctions_per_km().has_value());  // no road
  EXPECT_EQ(to_json(a)["junctions_per_km"], nullptr);
}

}  // namespace
}  // namespace mapprior

TEST(Auroc, MannWhitneyWithTiesHandComputed) {
  using mapprior::AurocAccumulator;
  // Positives {0.9, 0.4}, negatives {0.1, 0.4, 0.5}: 0.9 beats all three (3), 0.4 beats 0.1 (1)
  // and ties 0.4 (0.5): 4.5 of 6 pairs.
  AurocAccumulator a(0, 1, 100);
  a.add(0.9, true);
  a.add(0.4, true);
  a.add(0.1, false);
  a.add(0.4, false);
  a.add(0.5, false);
  ASSERT_TRUE(a.value().has_value());
  EXPECT_DOUBLE_EQ(*a.value(), 0.75);
  EXPECT_EQ(a.positives(), 2u);
  EXPECT_EQ(a.negatives(), 3u);
  AurocAccumulator only(0, 1);
  only.add(0.3, true);
  EXPECT_FALSE(only.value().has_value());
  // A perfect separator, and its reverse.
  AurocAccumulator p(0, 1), r(0, 1);
  for (int i = 0; i < 10; ++i) {
    p.add(0.8, true), p.add(0.2, false);
    r.add(0.2, true), r.add(0.8, false);
  }
  EXPECT_DOUBLE_EQ(*p.value(), 1.0);
  EXPECT_DOUBLE_EQ(*r.value(), 0.0);
}
