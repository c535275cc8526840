// Route following: code statistics measured on a tiny dataset (checked against a count done by
// hand: every drivable sub-cell is accounted for once), the allowed-code mask on hand-made
// statistics, the file round trip and its errors, the route's cells, and the frontier sampler
// keeping only allowed codes under the route.
#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior/core/procedural_route.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/model/frontier_sampler.h"
#include "mapprior/model/route_guide.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {

// K = 3 codes, 2 x 2 sub-cells: code 0 all drivable, code 1 drivable in its left column
// (cells 0 and 2), code 2 never seen.
CodeStats hand_stats() {
  CodeStats cs;
  cs.sub = 2;
  cs.drivable = torch::tensor({1.f, 1.f, 1.f, 1.f, 1.f, 0.f, 1.f, 0.f, 0.f, 0.f, 0.f, 0.f}).view({3, 2, 2});
  cs.count = torch::tensor(std::vector<std::int64_t>{10, 5, 0});
  cs.prior_id = "abc";
  cs.windows = 7;
  return cs;
}

std::vector<bool> as_vector(const torch::Tensor& t) {
  std::vector<bool> v;
  for (long i = 0; i < t.size(0); ++i) v.push_back(t[i].item<bool>());
  return v;
}

}  // namespace

TEST(RouteGuide, AllowedCodesByHand) {
  RouteGuide g(hand_stats(), 0.5);
  EXPECT_EQ(as_vector(g.allowed(0b0001)), (std::vector<bool>{true, true, false}));   // cell 0
  EXPECT_EQ(as_vector(g.allowed(0b0010)), (std::vector<bool>{true, false, false}));  // cell 1
  // Cells 0 and 1: code 1 has mean (1 + 0) / 2 = 0.5 >= 0.5.
  EXPECT_EQ(as_vector(g.allowed(0b0011)), (std::vector<bool>{true, true, false}));
  RouteGuide strict(hand_stats(), 0.6);
  EXPECT_EQ(as_vector(strict.allowed(0b0011)), (std::vector<bool>{true, false, false}));
  EXPECT_THROW(RouteGuide(hand_stats(), 1.5), InputError);
}

TEST(RouteGuide, SaveLoadRoundTripAndErrors) {
  TempDir dir;
  save_code_stats(hand_stats(), dir / "codes.safetensors");
  CodeStats back = load_code_stats(dir / "codes.safetensors");
  EXPECT_TRUE(back.drivable.equal(hand_stats().drivable));
  EXPECT_TRUE(back.count.equal(hand_stats().count));
  EXPECT_EQ(back.prior_id, "abc");
  EXPECT_EQ(back.sub, 2);
  EXPECT_EQ(back.windows, 7);
  try {
    load_code_stats(dir / "missing.safetensors");
    FAIL() << "no error for a missing file";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("mapprior train route-guide"), std::string::npos);
  }
  SafeTensors other;
  other.tensors["x"] = torch::zeros({2});
  write_safetensors(other, dir / "other.safetensors");
  EXPECT_THROW(load_code_stats(dir / "other.safetensors"), ModelError);
}

TEST(RouteGuide, MeasuredStatsAccountForEveryDrivablePixel) {
  TempDir dir;
  const int S = 32;
  {
    WindowDatasetWriter w(dir / "train.mpw", kNumClasses, S, S);
    std::vector<std::uint8_t> v(static_cast<std::size_t>(kNumClasses) * S * S, 0);
    for (int k = 0; k < 6; ++k) {
      std::fill(v.begin(), v.end(), 0);
      // Window k: drivable columns [0, 4k + 3), the rest empty; a walkway stripe.
      for (int y = 0; y < S; ++y)
        for (int x = 0; x < S; ++x) {
          if (x < 4 * k + 3) v[y * S + x] = 1;
          if (x == 4 * k + 4) v[2 * S * S + y * S + x] = 1;
        }
      w.append(v.data(), WindowRecord{});
    }
    w.close();
  }
  WindowDataset ds(dir / "train.mpw");
  torch::manual_seed(3);
  VQAutoencoder prior(PriorConfig::tiny());  // 8 x 8 tokens of 4 px: 4 x 4 sub-cells of 1 px
  CodeStats cs = measure_code_stats(prior, ds, 0, 1);
  ASSERT_EQ(cs.drivable.sizes(), (std::vector<std::int64_t>{16, 4, 4}));
  EXPECT_EQ(cs.count.sum().item<long>(), 6 * 64);
  EXPECT_EQ(cs.windows, 6);
  EXPECT_TRUE((cs.drivable >= 0).all().item<bool>() && (cs.drivable <= 1).all().item<bool>());
  // Σ_k count_k · fraction_k = drivable pixels (sub-cells are single pixels here):
  // Σ_{k=0..5} 32 rows · (4k + 3) = 32 · (4 · 15 + 18) = 2496.
  const double total = (cs.drivable.sum({1, 2}) * cs.count.to(torch::kFloat)).sum().item<double>();
  EXPECT_NEAR(total, 2496.0, 1e-2);
  // A subsample takes that many windows.
  EXPECT_EQ(measure_code_stats(prior, ds, 2, 1).count.sum().item<long>(), 2 * 64);
}

TEST(RouteGuide, RouteCellsFollowTheCentreLine) {
  torch::manual_seed(1);
  VQAutoencoder prior(PriorConfig::tiny());  // tokens of 4 px = 2 m
  auto cfg = TransformerConfig::tiny();
  cfg.window = 8;
  FrontierSampler fs(prior, TokenTransformer(cfg));
  // A line east at y = -0.25 m: the top quarter of token row 0, from x = 0 to 4 m (tokens 0, 1
  // and the end point's token 2 at x = 4).
  Route r(Polyline{{0.0, -0.25}, {4.0, -0.25}}, "east");
  RouteGuide g(hand_stats(), 0.5);
  auto cells = fs.route_cells(r);
  ASSERT_EQ(cells.size(), 3u);
  // sub = 4 (no guide set): y = -0.25 m is 1/8 down the token, so sub-row 0; every column.
  EXPECT_EQ(cells.at({0, 0}), 0x000F);
  EXPECT_EQ(cells.at({1, 0}), 0x000F);
  EXPECT_EQ(cells.at({2, 0}), 0x0001);
}

TEST(RouteGuide, FrontierKeepsOnlyAllowedCodesUnderTheRoute) {
  torch::manual_seed(1);
  VQAutoencoder prior(PriorConfig::tiny());
  auto cfg = TransformerConfig::tiny();
  cfg.window = 8;
  FrontierSampler fs(prior, TokenTransformer(cfg));
  Route route = straight_route(60.0);
  FrontierOptions opt;
  opt.width = 8;
  opt.follow_route = true;
  TokenCanvas none;
  EXPECT_THROW(fs.sample(route, none, opt), ModelError);  // no guide set
  // Codes 3 and 11 are "drivable" everywhere, the others nowhere.
  CodeStats cs;
  cs.sub = 4;
  cs.drivable = torch::zeros({16, 4, 4});
  cs.drivable[3].fill_(1);
  cs.drivable[11].fill_(1);
  cs.count = torch::ones({16}, torch::kLong);
  fs.set_route_guide(RouteGuide(cs, 0.5));
  TokenCanvas canvas;
  FrontierStats st = fs.sample(route, canvas, opt);
  EXPECT_GT(st.guided, 0);
  long under = 0;
  for (const auto& [key, bits] : fs.route_cells(route)) {
    (void)bits;
    const std::int32_t code = canvas.get(key.first, key.second);
    EXPECT_TRUE(code == 3 || code == 11) << key.first << " " << key.second << ": " << code;
    ++under;
  }
  EXPECT_EQ(st.guided, under);
  // Unguided, the same seed samples other codes there too.
  opt.follow_route = false;
  TokenCanvas free;
  fs.sample(route, free, opt);
  long other = 0;
  for (const auto& [key, bits] : fs.route_cells(route)) {
    (void)bits;
    const std::int32_t code = free.get(key.first, key.second);
    other += code != 3 && code != 11;
  }
  EXPECT_GT(other, 0);
}

TEST(RouteGuide, LogDrivableByHand) {
  RouteGuide g(hand_stats(), 0.5);
  auto l = g.log_drivable(0b0011);  // means: code 0 1.0, code 1 0.5, code 2 unseen
  EXPECT_NEAR(l[0].item<float>(), std::log(1.01f), 1e-6);
  EXPECT_NEAR(l[1].item<float>(), std::log(0.51f), 1e-6);
  EXPECT_TRUE(std::isinf(l[2].item<float>()) && l[2].item<float>() < 0);
}
