// Simulated perception: deterministic per seed, probabilities in range, confident near the ego,
// blind beyond the maximum range, and the presets' documented differences (lidar paint is weaker
// than camera paint; the lidar is sharper near the ego than the camera far away).
#include <gtest/gtest.h>

#include <cmath>

#include "mapprior/core/error.h"
#include "mapprior/core/perception.h"

using namespace mapprior;

namespace {

constexpr int S = 192;

// A 20 m east-west road through the centre with a divider on its axis and a crossing.
std::vector<std::uint8_t> road_window() {
  std::vector<std::uint8_t> g(kNumClasses * S * S, 0);
  auto at = [&](LayoutClass c, int r, int col) -> std::uint8_t& {
    return g[static_cast<std::size_t>(c) * S * S + static_cast<std::size_t>(r) * S + col];
  };
  for (int r = 76; r < 116; ++r)
    for (int c = 0; c < S; ++c) at(LayoutClass::kDrivable, r, c) = 1;
  for (int r = 95; r < 97; ++r)
    for (int c = 0; c < S; ++c) at(LayoutClass::kDivider, r, c) = 1;
  for (int r = 76; r < 116; ++r)
    for (int c = 100; c < 110; ++c) at(LayoutClass::kPedCrossing, r, c) = 1;
  return g;
}

double mean_prob(const Perception& p, LayoutClass cls, const std::vector<std::uint8_t>& g, bool on,
                 double r_min, double r_max) {
  double sum = 0;
  long n = 0;
  const std::size_t base = static_cast<std::size_t>(cls) * S * S;
  for (int r = 0; r < S; ++r)
    for (int c = 0; c < S; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * S + c;
      const double d = std::hypot(c + 0.5 - S / 2.0, r + 0.5 - S / 2.0) * 0.5;  // metres
      if ((g[base + i] != 0) != on || d < r_min || d >= r_max) continue;
      sum += p.prob[base + i];
      ++n;
    }
  return n ? sum / n : -1;
}

}  // namespace

TEST(Perception, SameSeedSameOutputOtherSeedDiffers) {
  const auto g = road_window();
  const auto p = PerceptionParams::preset("lidar");
  const Perception a = simulate_perception(g.data(), S, S, p, 7);
  const Perception b = simulate_perception(g.data(), S, S, p, 7);
  const Perception c = simulate_perception(g.data(), S, S, p, 8);
  EXPECT_EQ(a.prob, b.prob);
  EXPECT_EQ(a.visibility, b.visibility);
  EXPECT_NE(a.prob, c.prob);
}

TEST(Perception, ProbabilitiesInRangeAndShaped) {
  const auto g = road_window();
  for (const auto& name : PerceptionParams::preset_names()) {
    const Perception y = simulate_perception(g.data(), S, S, PerceptionParams::preset(name), 3);
    ASSERT_EQ(y.prob.size(), static_cast<std::size_t>(kNumClasses) * S * S);
    ASSERT_EQ(y.visibility.size(), static_cast<std::size_t>(S) * S);
    for (float v : y.prob) {
      ASSERT_TRUE(std::isfinite(v));
      ASSERT_GE(v, 0.f);
      ASSERT_LE(v, 1.f);
    }
    // The ego sits at the centre: range 0 there, and it is always seen.
    EXPECT_NEAR(y.range[static_cast<std::size_t>(S / 2) * S + S / 2], 0.0, 0.02);
    EXPECT_EQ(y.visibility[static_cast<std::size_t>(S / 2) * S + S / 2], 1.f) << name;
  }
}

TEST(Perception, ConfidentNearBlindBeyondRange) {
  const auto g = road_window();
  auto p = PerceptionParams::preset("lidar");
  p.max_range_m = 30;  // the road's ends (up to 48 m away) lie beyond it
  p.obstacles = 0;
  double near_on = 0, near_off = 0, far_on = 0;
  for (int seed = 0; seed < 4; ++seed) {
    const Perception y = simulate_perception(g.data(), S, S, p, seed);
    near_on += mean_prob(y, LayoutClass::kDrivable, g, true, 0, 15) / 4;
    near_off += mean_prob(y, LayoutClass::kDrivable, g, false, 0, 15) / 4;
    far_on += mean_prob(y, LayoutClass::kDrivable, g, true, 36, 100) / 4;
  }
  EXPECT_GT(near_on, 0.85);
  EXPECT_LT(near_off, 0.2);
  EXPECT_LT(far_on, 0.5);  // unseen road: only the low smeared guess is left
}

TEST(Perception, LidarPaintIsWeakerThanCameraPaint) {
  const auto g = road_window();
  double lidar = 0, camera = 0;
  for (int seed = 0; seed < 4; ++seed) {
    lidar += mean_prob(simulate_perception(g.data(), S, S, PerceptionParams::preset("lidar"), seed),
                       LayoutClass::kPedCrossing, g, true, 0, 25);
    camera += mean_prob(simulate_perception(g.data(), S, S, PerceptionParams::preset("camera"), seed),
                        LayoutClass::kPedCrossing, g, true, 0, 25);
  }
  EXPECT_LT(lidar, camera);
}

TEST(Perception, BadPresetAndParamsAreInputErrors) {
  EXPECT_THROW(PerceptionParams::preset("radar"), InputError);
  auto p = PerceptionParams::preset("camera");
  p.temperature = 0;
  std::vector<std::uint8_t> g(kNumClasses * 8 * 8, 0);
  EXPECT_THROW(simulate_perception(g.data(), 8, 8, p, 1), InputError);
  EXPECT_THROW(simulate_perception(g.data(), 0, 8, PerceptionParams::preset("camera"), 1), InputError);
}
