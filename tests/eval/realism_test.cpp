// eval realism on a synthetic "generated" map: a 200 m x 50 m strip with a road along it, cut
// into 32 px (16 m) windows to match a tiny dataset of 32 px windows.
#include "mapprior/eval/realism.h"

#include "mapprior/core/error.h"

#include "mapprior_test/test_paths.h"
#include <gtest/gtest.h>

namespace mapprior {
namespace {

constexpr int kSide = 32;  // window px (16 m)
constexpr std::size_t kValues = static_cast<std::size_t>(kNumClasses) * kSide * kSide;

// 400 x 100 px at 0.5 m/px, origin (0, 50): the road is rows 45..54 (y 22.5..27.5 m, centre
// y = 25); map cols 100..109 are nodata. Carpark on in every other 8-px column band, so each
// 8-px token border is a seam.
LayoutRaster strip_map() {
  LayoutRaster m(400, 100, GeoReference::local(0, 50));
  m.valid().assign(m.plane_size(), 1);
  for (int r = 0; r < 100; ++r)
    for (int c = 0; c < 400; ++c) {
      if (r >= 45 && r <= 54) m.at(LayoutClass::kDrivable, r, c) = 255;
      if ((c / 8) % 2 == 0) m.at(LayoutClass::kCarpark, r, c) = 255;
      if (c >= 100 && c < 110) m.valid()[r * 400 + c] = 0;
    }
  m.metadata["MAPPRIOR_TOKEN_PX"] = "8";
  return m;
}

Route strip_route() { return Route({{0, 25}, {200, 25}}); }

RealismOptions small_options() {
  RealismOptions o;
  o.stride = 16;
  o.dihedral = false;
  o.segment_m = 100;
  o.compare.max_windows = 0;
  return o;
}

// Straightened row i samples y = 25 + 8 − (i + 0.5)·0.5, i.e. map row 34 + i, and column j map
// column 2·s0 + j: the road (map rows 45..54) is window rows 11..20.
TEST(Realism, RouteWindowsByHand) {
  const LayoutRaster map = strip_map();
  CutWindows w = cut_route_windows(map, strip_route(), kSide, small_options());
  // s0 = 0, 16, ..., 184 (12 windows); s0 = 48 covers map cols 96..127, 10 of them nodata (31%).
  EXPECT_EQ(w.count(), 11u);
  EXPECT_EQ(w.skipped_nodata, 1u);
  ASSERT_EQ(w.centre_s.size(), 11u);
  EXPECT_DOUBLE_EQ(w.centre_s[0], 8);
  EXPECT_DOUBLE_EQ(w.centre_s[3], 72);  // 48 + 8 was skipped
  for (std::uint64_t k = 0; k < w.count(); ++k) {
    const std::uint8_t* d = w.values.data() + k * kValues;  // drivable plane
    for (int r = 0; r < kSide; ++r)
      for (int c = 0; c < kSide; ++c)
        ASSERT_EQ(d[r * kSide + c], r >= 11 && r <= 20) << k << " " << r;
  }
  // Carpark, window 1 (s0 = 16 -> map cols 32..63): on where (col / 8) is even.
  const std::uint8_t* car = w.values.data() + 1 * kValues + 4 * kSide * kSide;
  for (int c = 0; c < kSide; ++c) EXPECT_EQ(car[c], ((32 + c) / 8) % 2 == 0) << c;

  RealismOptions d = small_options();
  d.dihedral = true;
  CutWindows t = cut_route_windows(map, strip_route(), kSide, d);
  ASSERT_EQ(t.count(), 11u);
  int vertical = 0;  // a quarter turn puts the road across columns; flips keep rows 11..20
  for (std::uint64_t k = 0; k < t.count(); ++k) {
    const std::uint8_t* p = t.values.data() + k * kValues;
    std::size_t on = 0;
    for (int i = 0; i < kSide * kSide; ++i) on += p[i];
    EXPECT_EQ(on, 10u * kSide);  // a flip or turn keeps the area
    const bool horizontal = p[15 * kSide + 0] && !p[0 * kSide + 15];
    vertical += !horizontal;
  }
  EXPECT_GT(vertical, 0);
  EXPECT_LT(vertical, 11);

  EXPECT_THROW(cut_route_windows(map, Route({{0, 25}, {10, 25}}), kSide, small_options()),
               InputError);  // 10 m route, 16 m window
}

// --rotate: windows cut from the map itself, turned about their route point by a seeded angle.
// The road is 5 m wide, so each 16 m window holds about 5 x 16 m of it at any angle (more near
// the diagonals, where the band crosses the square's corners less).
TEST(Realism, RotatedRouteWindows) {
  const LayoutRaster map = strip_map();
  RealismOptions o = small_options();
  o.rotate = true;
  CutWindows w = cut_route_windows(map, strip_route(), kSide, o);
  EXPECT_EQ(w.count() + w.skipped_nodata, 12u);
  int turned = 0;
  for (std::uint64_t k = 0; k < w.count(); ++k) {
    const std::uint8_t* d = w.values.data() + k * kValues;
    std::size_t on = 0, row15 = 0;
    for (int i = 0; i < kSide * kSide; ++i) on += d[i];
    for (int c = 0; c < kSide; ++c) row15 += d[15 * kSide + c];
    EXPECT_GE(on, 300u) << k;
    EXPECT_LE(on, 10u * kSide * 3 / 2) << k;
    turned += row15 < kSide;
  }
  EXPECT_GT(turned, 0);
  CutWindows again = cut_route_windows(map, strip_route(), kSide, o);
  EXPECT_EQ(again.values, w.values);  // seeded
}

TEST(Realism, GridWindowsSkipNodataAndEmpty) {
  const LayoutRaster map = strip_map();
  RealismOptions o = small_options();
  o.grid = true;
  CutWindows w = cut_grid_windows(map, kSide, o);
  // 12 x 3 windows; cols 96..127 (window col 3) hold nodata: 3 skipped. Window rows 0..31 and
  // 64..95 hold no road: 2 x 11 skipped for drivable; rows 32..63 hold rows 45..54: kept.
  EXPECT_EQ(w.skipped_nodata, 3u);
  EXPECT_EQ(w.skipped_drivable, 22u);
  EXPECT_EQ(w.count(), 11u);
  EXPECT_TRUE(w.centre_s.empty());
}

void write_dataset(const fs::path& p, int count, int road_row) {
  WindowDatasetWriter w(p, kNumClasses, kSide, kSide);
  std::vector<std::uint8_t> v(kValues, 0);
  for (int i = 0; i < count; ++i) {
    std::fill(v.begin(), v.end(), 0);
    const int r0 = road_row + i % 3;
    for (int r = r0; r < r0 + 10; ++r)
      for (int c = 0; c < kSide; ++c) v[r * kSide + c] = 1;
    w.append(v.data(), {});
  }
  w.close();
}

TEST(Realism, EvaluatesAgainstValWithFloorAndStretches) {
  mapprior_test::TempDir tmp;
  write_dataset(tmp / "train.mpw", 30, 10);
  write_dataset(tmp / "val.mpw", 12, 11);
  WindowDataset train(tmp / "train.mpw"), val(tmp / "val.mpw");
  const LayoutRaster map = strip_map();
  const Route route = strip_route();
  RealismResult r = evaluate_realism(map, &route, train, val, small_options());
  EXPECT_EQ(r.mode, "route");
  EXPECT_EQ(r.token_px, 8);  // from MAPPRIOR_TOKEN_PX
  EXPECT_EQ(r.generated.generated_windows, 11u);
  EXPECT_EQ(r.generated.real_windows, 12u);
  EXPECT_EQ(r.floor.generated_windows, 11u);  // as many train windows as generated ones
  // 200 m in 100 m stretches: centres 8..88 (5 windows, 56 skipped) and 104..192 (6).
  ASSERT_EQ(r.segments.size(), 2u);
  EXPECT_EQ(r.segments[0].windows.windows, 5u);
  EXPECT_EQ(r.segments[1].windows.windows, 6u);
  EXPECT_DOUBLE_EQ(r.segments[1].s1, 200);
  // Carpark changes at every 8-px border and nowhere else: seams show.
  ASSERT_TRUE(r.seams.score().has_value());
  EXPECT_GT(*r.seams.score(), 5.0);
  for (const RealismSegment& s : r.segments) {
    ASSERT_TRUE(s.seams.score().has_value());
    EXPECT_GT(*s.seams.score(), 5.0);
    EXPECT_LT(s.seams.border_pairs + s.seams.interior_pairs,
              r.seams.border_pairs + r.seams.interior_pairs);
  }
  // The carpark bands, which val lacks, add to the linear MMD: the map without them is closer.
  LayoutRaster plain = map;
  std::fill(plain.plane(4), plain.plane(4) + plain.plane_size(), 0);
  RealismResult p = evaluate_realism(plain, &route, train, val, small_options());
  EXPECT_LT(p.generated.linear_mmd, r.generated.linear_mmd);
  EXPECT_DOUBLE_EQ(p.floor.linear_mmd, r.floor.linear_mmd);  // the floor ignores the map

  const nlohmann::json j = to_json(r);
  for (const char* k : {"mmd_linear", "mmd_rbf", "stats", "seam_score", "seam_interior", "floor",
                        "per_5km", "windows"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_TRUE(j["stats"].contains("generated") && j["stats"].contains("real"));
  EXPECT_TRUE(j["floor"].contains("mmd_linear") && j["floor"].contains("mmd_rbf") &&
              j["floor"].contains("stats"));
  EXPECT_EQ(j["per_5km"].size(), 2u);
  EXPECT_EQ(j["windows"]["generated"], 11);

  RealismOptions grid = small_options();
  grid.grid = true;
  RealismResult g = evaluate_realism(map, nullptr, train, val, grid);
  EXPECT_EQ(g.mode, "grid");
  EXPECT_TRUE(g.segments.empty());
  EXPECT_THROW(evaluate_realism(map, nullptr, train, val, small_options()), InputError);

  LayoutRaster bad_tag = map;
  bad_tag.metadata["MAPPRIOR_TOKEN_PX"] = "sixteen";
  EXPECT_THROW(evaluate_realism(bad_tag, &route, train, val, small_options()), InputError);
  LayoutRaster off = map;  // a route that misses the map: no usable window
  const Route away({{0, 500}, {200, 500}});
  EXPECT_THROW(evaluate_realism(off, &away, train, val, small_options()), InputError);
}

}  // namespace
}  // namespace mapprior
