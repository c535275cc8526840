// The frontier-expansion sampler on a tiny random prior and transformer: dihedral scan orders on
// hand-made masks, strips, known tokens kept, every strip token sampled, determinism, a
// decoded raster whose size and georeference follow the route, and route following with a
// sketch model (the corridor sketch by hand, the weight steering the draws).
#include <gtest/gtest.h>

#include <set>

#include "mapprior/core/error.h"
#include "mapprior/core/procedural_route.h"
#include "mapprior/core/sketch.h"
#include "mapprior/model/frontier_sampler.h"
#include "mapprior/model/refine.h"
#include "tiny_refine.h"

using namespace mapprior;

namespace {

FrontierSampler tiny_sampler(int seed = 1) {
  torch::manual_seed(seed);
  VQAutoencoder prior(PriorConfig::tiny());  // 32 px windows, 8 x 8 tokens of 4 px (2 m)
  auto cfg = TransformerConfig::tiny();
  cfg.window = 8;
  TokenTransformer gpt(cfg);
  return FrontierSampler(prior, gpt);
}

std::vector<std::uint8_t> mask(int n, const std::function<bool(int, int)>& f) {
  std::vector<std::uint8_t> m(static_cast<std::size_t>(n) * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) m[static_cast<std::size_t>(r) * n + c] = f(r, c);
  return m;
}

std::vector<std::uint8_t> in_scan_order(const std::vector<std::uint8_t>& m, int d, int n) {
  std::vector<std::uint8_t> s(m.size());
  auto perm = dihedral_permutation(d, n);
  for (std::size_t i = 0; i < m.size(); ++i) s[i] = m[perm[i]];
  return s;
}

}  // namespace

TEST(Dihedral, EightDistinctBijections) {
  std::set<std::vector<std::int64_t>> seen;
  for (int d = 0; d < 8; ++d) {
    auto p = dihedral_permutation(d, 3);
    auto sorted = p;
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < 9; ++i) EXPECT_EQ(sorted[i], i);
    seen.insert(p);
  }
  EXPECT_EQ(seen.size(), 8u);
  // By hand on 3 x 3 (cells 0..8 row-major): identity, transpose, 180 degrees.
  EXPECT_EQ(dihedral_permutation(0, 3), (std::vector<std::int64_t>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(dihedral_permutation(4, 3), (std::vector<std::int64_t>{0, 3, 6, 1, 4, 7, 2, 5, 8}));
  EXPECT_EQ(dihedral_permutation(2, 3), (std::vector<std::int64_t>{8, 7, 6, 5, 4, 3, 2, 1, 0}));
}

TEST(Dihedral, UnknownBeforeKnownPairsByHand) {
  EXPECT_EQ(unknown_before_known({0, 1, 0, 1}), 3);  // 0 before 1; 0 and 2 before 3
  EXPECT_EQ(unknown_before_known({1, 1, 0, 0}), 0);
  EXPECT_EQ(unknown_before_known({0, 0, 0, 1}), 3);
}

TEST(Dihedral, BestTransformReadsKnownTokensFirst) {
  const int n = 12;
  long cost = -1;
  // Known rows at the top: the identity already reads them first.
  EXPECT_EQ(best_dihedral(mask(n, [](int r, int) { return r < 4; }), n, &cost), 0);
  EXPECT_EQ(cost, 0);
  // Known columns on the left: a transform that turns them into the first rows.
  auto left = mask(n, [](int, int c) { return c < 3; });
  int d = best_dihedral(left, n, &cost);
  EXPECT_EQ(cost, 0);
  EXPECT_TRUE(d == 3 || d == 4) << d;
  auto s = in_scan_order(left, d, n);
  for (int i = 0; i < 36; ++i) EXPECT_TRUE(s[i]);
  for (int i = 36; i < n * n; ++i) EXPECT_FALSE(s[i]);
  // Known rows at the bottom: a vertical flip (or 180 degrees); the identity would cost
  // 8 * 12 unknowns before each of 48 known tokens.
  auto bottom = mask(n, [](int r, int) { return r >= 8; });
  EXPECT_EQ(unknown_before_known(bottom), 96L * 48);
  d = best_dihedral(bottom, n, &cost);
  EXPECT_EQ(cost, 0);
  EXPECT_TRUE(d == 2 || d == 7) << d;
  // An L of known tokens (top rows and right columns): the best order costs less than any other.
  auto ell = mask(n, [](int r, int c) { return r < 2 || c >= 10; });
  d = best_dihedral(ell, n, &cost);
  for (int e = 0; e < 8; ++e) EXPECT_LE(cost, unknown_before_known(in_scan_order(ell, e, n)));
  // Nothing known: every order costs 0 and the identity wins the tie.
  EXPECT_EQ(best_dihedral(mask(n, [](int, int) { return false; }), n, &cost), 0);
}

TEST(Strip, TokensWithinHalfTheWidthOfTheRoute) {
  // 2 m tokens; a route along y = -1 (the centre line of token row 0) from x = 0 to 20.
  Route r({{0.0, -1.0}, {20.0, -1.0}});
  TokenStrip s = strip_tokens(r, 4.0, 2.0);
  // Rows -1, 0, 1 have centres 2 m from the line or closer; row 2 is 4 m away.
  for (int col = 0; col < 10; ++col)
    for (int row = -1; row <= 1; ++row) EXPECT_TRUE(s.mask.known(col, row)) << col << " " << row;
  EXPECT_FALSE(s.mask.known(5, 2));
  EXPECT_FALSE(s.mask.known(5, -2));
  // Beyond the ends: col -1 (centre x = -1) is 1 m from the start point, col 11 is 3 m past the end.
  EXPECT_TRUE(s.mask.known(-1, 0));
  EXPECT_FALSE(s.mask.known(11, 0));
  EXPECT_EQ(s.order.size(), s.mask.known_count());
  // In route order: the first token is at the start.
  EXPECT_EQ(s.order.front().col, 0);
  EXPECT_EQ(s.order.front().row, 0);
}

TEST(Frontier, ChecksModelsMatch) {
  torch::manual_seed(1);
  VQAutoencoder prior(PriorConfig::tiny());
  auto cfg = TransformerConfig::tiny();
  cfg.window = 8;
  cfg.vocab_size = 32;  // the prior has 16 codes
  try {
    FrontierSampler fs(prior, TokenTransformer(cfg));
    FAIL() << "no error";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("codebook size (32)"), std::string::npos) << e.what();
  }
  cfg.vocab_size = 16;
  cfg.window = 12;
  EXPECT_THROW(FrontierSampler(prior, TokenTransformer(cfg)), ModelError);
}

TEST(Frontier, KnownTokensAreFedNotSampled) {
  FrontierSampler fs = tiny_sampler();
  TokenCanvas canvas;
  const int n = fs.window();
  // The left three columns of the window at (10, -4) are known.
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < 3; ++c) canvas.set(10 + c, -4 + r, (r * 3 + c) % 16);
  auto before = canvas.window(10, -4, n);
  auto gen = make_generator(3);
  long fed = 0;
  long sampled = fs.sample_window(canvas, 10, -4, std::vector<std::uint8_t>(n * n, 1), {}, gen, &fed);
  EXPECT_EQ(sampled, n * n - 3 * n);
  EXPECT_EQ(fed, 3 * n);  // the known columns come first in the chosen order, fed in one run
  auto after = canvas.window(10, -4, n);
  for (int i = 0; i < n * n; ++i) {
    EXPECT_NE(after[i], TokenCanvas::kUnknown);
    if (before[i] != TokenCanvas::kUnknown) EXPECT_EQ(after[i], before[i]);
    EXPECT_LT(after[i], 16);
  }
  // Nothing needed: nothing sampled.
  EXPECT_EQ(fs.sample_window(canvas, 10, -4, std::vector<std::uint8_t>(n * n, 1), {}, gen), 0);
  // Only the top-left cell needed (on a fresh window): the order that reaches it soonest.
  TokenCanvas c2;
  std::vector<std::uint8_t> need(n * n, 0);
  need[0] = 1;
  EXPECT_EQ(fs.sample_window(c2, 0, 0, need, {}, gen), 1);
  EXPECT_TRUE(c2.known(0, 0));
  EXPECT_EQ(c2.known_count(), 1u);
}

TEST(Frontier, EveryStripTokenIsSampledDeterministically) {
  FrontierSampler fs = tiny_sampler();
  CurvyRouteOptions ro;
  ro.seed = 3;
  ro.min_radius = 15;
  ro.min_wavelength = 40;
  ro.max_wavelength = 120;
  Route route = curvy_route(120.0, ro);
  FrontierOptions opt;
  opt.step = 8.0;  // 4 tokens
  opt.width = 10.0;
  opt.seed = 5;
  TokenCanvas a, b, c;
  FrontierStats st = fs.sample(route, a, opt);
  fs.sample(route, b, opt);
  opt.seed = 6;
  fs.sample(route, c, opt);
  TokenStrip strip = strip_tokens(route, opt.width, fs.token_size());
  for (const auto& t : strip.order) ASSERT_TRUE(a.known(t.col, t.row)) << t.col << " " << t.row;
  EXPECT_GE(st.sampled, static_cast<long>(strip.order.size()));
  EXPECT_EQ(static_cast<long>(a.known_count()), st.sampled);
  EXPECT_GT(st.fed, 0);
  bool same = true, differs = false;
  a.for_each_chunk([&](TokenCoord o, const std::vector<std::int32_t>& t) {
    for (int i = 0; i < static_cast<int>(t.size()); ++i) {
      std::int64_t col = o.col + i % a.chunk_size(), row = o.row + i / a.chunk_size();
      same = same && b.get(col, row) == t[i];
      differs = differs || c.get(col, row) != t[i];
    }
  });
  EXPECT_TRUE(same);
  EXPECT_EQ(a.known_count(), b.known_count());
  EXPECT_TRUE(differs);
  // A strip wider than a window (16 m) is still filled completely (cleanup windows).
  opt.width = 30.0;
  TokenCanvas wide;
  FrontierStats sw = fs.sample(route, wide, opt);
  for (const auto& t : strip_tokens(route, opt.width, fs.token_size()).order)
    ASSERT_TRUE(wide.known(t.col, t.row));
  EXPECT_GT(sw.cleanup_windows, 0);
}

TEST(Frontier, DecodedRasterFollowsTheRoute) {
  FrontierSampler fs = tiny_sampler();
  Route route({{3.0, -5.0}, {43.0, -5.0}, {43.0, 15.0}});  // east 40 m, then north 20 m
  FrontierOptions opt;
  opt.step = 8.0;
  opt.width = 7.0;
  opt.tile = 8;
  opt.margin = 2;
  TokenCanvas canvas;
  fs.sample(route, canvas, opt);
  LayoutRaster map = fs.decode(canvas, route, opt);
  const double t = fs.token_size();  // 2 m
  // The sampled strip is a token's half diagonal (1.41 m) wider on each side: token centres
  // within 4.91 m of the route, x from -1 to 47 (cols -1..23) and y from -9 to 19 (rows -10..4),
  // so the raster spans x -2..48 m and y -10..20 m.
  EXPECT_DOUBLE_EQ(map.geo.origin_x, -2.0);
  EXPECT_DOUBLE_EQ(map.geo.origin_y, 20.0);
  EXPECT_EQ(map.width(), 100);
  EXPECT_EQ(map.height(), 60);
  EXPECT_DOUBLE_EQ(map.geo.resolution, kMetersPerPixel);
  // Mapped pixels are exactly those whose centre is within 3.5 m of the route (brute force).
  auto dist = [&](const Vec2& q) {
    double best = 1e9;
    const auto& p = route.points();
    for (std::size_t i = 0; i + 1 < p.size(); ++i) {
      Vec2 ab = p[i + 1] - p[i];
      double u = std::clamp((q - p[i]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      best = std::min(best, (q - (p[i] + ab * u)).norm());
    }
    return best;
  };
  std::size_t valid = 0;
  for (int r = 0; r < map.height(); ++r)
    for (int c = 0; c < map.width(); ++c) {
      auto q = map.geo.pixel_to_world(c + 0.5, r + 0.5);
      const double d = dist(Vec2(q.x(), q.y()));
      if (std::abs(d - 3.5) > 1e-6) EXPECT_EQ(map.is_valid(r, c), d < 3.5) << r << " " << c;
      valid += map.is_valid(r, c);
    }
  EXPECT_GT(valid, 0.5 * 60 * 7 / 0.25);  // about 60 m x 7 m
  EXPECT_LT(valid, 1.2 * 60 * 7 / 0.25 + 2 * 3.1416 * 3.5 * 3.5 / 0.25);
  // Every mapped pixel lies in a sampled token.
  for (int r = 0; r < map.height(); ++r)
    for (int c = 0; c < map.width(); ++c)
      if (map.is_valid(r, c)) {
        auto q = map.geo.pixel_to_world(c + 0.5, r + 0.5);
        EXPECT_TRUE(canvas.known(static_cast<std::int64_t>(std::floor(q.x() / t)),
                                 static_cast<std::int64_t>(std::floor(-q.y() / t))));
      }
  TokenStrip strip = strip_tokens(route, sampled_strip_width(opt.width, t), t);
  // Values are binary and the same canvas decodes to the same bytes.
  for (auto v : map.data()) ASSERT_TRUE(v == 0 || v == 255);
  EXPECT_EQ(fs.decode(canvas, route, opt).data(), map.data());
  // Tiles come one at a time and cover every strip token once.
  std::set<std::pair<std::int64_t, std::int64_t>> covered;
  int tiles = 0;
  fs.decode_tiles(canvas, strip, opt, [&](const DecodedTile& tile) {
    ++tiles;
    EXPECT_EQ(tile.layers.size(), static_cast<std::size_t>(kNumClasses) * tile.rows * 4 * tile.cols * 4);
    for (int r = 0; r < tile.rows; ++r)
      for (int c = 0; c < tile.cols; ++c)
        EXPECT_TRUE(covered.insert({tile.col0 + c, tile.row0 + r}).second);
  });
  EXPECT_GT(tiles, 1);
  for (const auto& tk : strip.order) EXPECT_TRUE(covered.count({tk.col, tk.row}));
}

TEST(Frontier, DecodingRemovesDrivableIslands) {
  FrontierSampler fs = tiny_sampler();
  Route route = straight_route(80.0);
  FrontierOptions opt;
  opt.width = 16;
  opt.seed = 2;
  TokenCanvas canvas;
  fs.sample(route, canvas, opt);
  opt.min_island_m2 = 0;
  LayoutRaster all = fs.decode(canvas, route, opt);
  long none = -1, some = -1;
  fs.decode_to(canvas, route, opt, [](int, int, LayoutRaster&) {}, &none);
  EXPECT_EQ(none, 0);
  opt.min_island_m2 = 25;  // 100 px: most of an untrained prior's specks
  LayoutRaster kept = fs.decode(canvas, route, opt);
  fs.decode_to(canvas, route, opt, [](int, int, LayoutRaster&) {}, &some);
  EXPECT_GT(some, 0);
  long removed = 0;
  for (int c = 0; c < kNumClasses; ++c)
    for (std::size_t i = 0; i < all.plane_size(); ++i) {
      // Only drivable area and the paint on it go; nothing appears.
      ASSERT_LE(kept.plane(c)[i], all.plane(c)[i]);
      const bool paint_or_road = c == 0 || c == 1 || c == 3 || c == 5;
      if (!paint_or_road) ASSERT_EQ(kept.plane(c)[i], all.plane(c)[i]);
      if (c == 0) removed += kept.plane(c)[i] != all.plane(c)[i];
      // Paint goes only where drivable area went.
      if (c != 0 && kept.plane(c)[i] != all.plane(c)[i]) ASSERT_NE(kept.plane(0)[i], all.plane(0)[i]);
    }
  EXPECT_GT(removed, some);  // every island has at least one pixel (most have several)
}

namespace {

// A one-step refine model of the tiny prior whose every cell strongly prefers code `favourite`
// (final norm flattened to a constant, the head reading it only into that code).
TokenTransformer sure_sketch_model(const PriorConfig& pc, int favourite) {
  TokenTransformer m(mapprior_test::refine_config(pc, true));
  torch::NoGradGuard ng;
  auto p = m->named_parameters();
  p["ln_f.weight"].zero_();
  p["ln_f.bias"].fill_(1.0f);
  p["head.weight"].zero_();
  p["head.weight"][favourite].fill_(1.0f);
  return m;
}

}  // namespace

TEST(Frontier, SketchOfAWindowIsTheRouteCorridor) {
  FrontierSampler fs = tiny_sampler();
  // Tokens of 2 m, windows of 8 tokens (32 px); the route runs east along y = -5 m, i.e. through
  // pixel row 10 of the window whose top-left token is (0, 0).
  Route route(Polyline{Vec2(-20, -5), Vec2(40, -5)});
  auto sk = fs.sketch_window(route, 0, 0);
  ASSERT_EQ(sk.sizes(), (std::vector<int64_t>{1, 6, 32, 32}));
  auto d = sk[0][0];
  const double radius_px = SketchParams{}.corridor_m / kMetersPerPixel;  // 8 px
  for (int r = 0; r < 32; ++r) {
    const double dist = std::abs(r + 0.5 - 10.0);
    const float want = dist <= radius_px ? 1.0f : 0.0f;
    for (int c = 0; c < 32; c += 7) EXPECT_EQ(d[r][c].item<float>(), want) << r << " " << c;
  }
  EXPECT_EQ(sk.slice(1, 1, 6).abs().sum().item<float>(), 0.0f);
  // A window far from the route has an empty sketch.
  EXPECT_EQ(fs.sketch_window(route, 0, 40).sum().item<float>(), 0.0f);
  // A wide road's corridor: 8 m = 16 px, reaching the window from the tokens beside it.
  auto wide = fs.sketch_window(route, 0, 0, kRoadWidthCorridor_m[2])[0][0];
  for (int r = 0; r < 32; ++r) {
    const float want = std::abs(r + 0.5 - 10.0) <= 16.0 ? 1.0f : 0.0f;
    EXPECT_EQ(wide[r][5].item<float>(), want) << r;
  }
}

TEST(Frontier, SketchModelSteersRouteFollowing) {
  torch::manual_seed(1);
  VQAutoencoder prior(PriorConfig::tiny());
  auto cfg = TransformerConfig::tiny();
  cfg.window = 8;
  FrontierSampler fs(prior, TokenTransformer(cfg));
  EXPECT_THROW(fs.set_sketch_model(TokenTransformer(cfg)), ModelError);  // not a refine model
  EXPECT_FALSE(fs.has_sketch_model());
  fs.set_sketch_model(sure_sketch_model(prior->config(), 7));
  Route route = straight_route(60.0);
  FrontierOptions opt;
  opt.width = 8;
  opt.seed = 4;
  TokenCanvas free;
  fs.sample(route, free, opt);  // not following: the sketch is not used
  opt.follow_route = true;
  opt.sketch_weight = 0;  // following with weight 0: the same draws
  TokenCanvas zero;
  FrontierStats s0 = fs.sample(route, zero, opt);
  EXPECT_EQ(s0.sketched, 0);
  opt.sketch_weight = 60;  // a heavy weight: every sampled token is the sketch's favourite
  TokenCanvas steered;
  FrontierStats st = fs.sample(route, steered, opt);
  EXPECT_EQ(st.sketched, st.sampled);
  EXPECT_EQ(st.guided, 0);  // no code statistics set
  long tokens = 0, favourite = 0, differs = 0;
  free.for_each_chunk([&](TokenCoord o, const std::vector<std::int32_t>& t) {
    for (int i = 0; i < static_cast<int>(t.size()); ++i) {
      if (t[i] == TokenCanvas::kUnknown) continue;
      const std::int64_t col = o.col + i % free.chunk_size(), row = o.row + i / free.chunk_size();
      ++tokens;
      EXPECT_EQ(zero.get(col, row), t[i]);
      favourite += steered.get(col, row) == 7;
      differs += t[i] != 7;
    }
  });
  EXPECT_GT(tokens, 0);
  EXPECT_EQ(favourite, tokens);
  EXPECT_GT(differs, 0);  // unsteered, other codes are drawn
  opt.sketch_weight = -1;
  EXPECT_THROW(opt.check(), InputError);
}

TEST(Frontier, WidthCodedSketchDrawsTheRouteInClasses) {
  torch::manual_seed(1);
  VQAutoencoder prior(PriorConfig::tiny());
  auto cfg = TransformerConfig::tiny();
  cfg.window = 8;
  FrontierSampler fs(prior, TokenTransformer(cfg));
  fs.set_sketch_model(sure_sketch_model(prior->config(), 7));
  Route route = straight_route(3000.0);
  FrontierOptions opt;
  opt.width = 4;
  opt.step = 16;
  opt.follow_route = true;
  TokenCanvas plain;
  FrontierStats p = fs.sample(route, plain, opt);
  EXPECT_EQ(p.route_width_m, std::vector<double>(3, 0.0));  // a plain sketch: no classes
  opt.sketch_widths = true;
  TokenCanvas a;
  FrontierStats st = fs.sample(route, a, opt);
  ASSERT_EQ(st.route_width_m.size(), 3u);
  EXPECT_NEAR(st.route_width_m[0] + st.route_width_m[1] + st.route_width_m[2], 3000.0, 1e-6);
  opt.road_width = 2;
  TokenCanvas w;
  st = fs.sample(route, w, opt);
  EXPECT_EQ(st.route_width_m, (std::vector<double>{0.0, 0.0, 3000.0}));
  opt.road_width = 3;
  EXPECT_THROW(opt.check(), InputError);
}
