// compare_windows on files and on in-memory window sets: the same numbers either way, subsets,
// and groups of generated windows that each match a comparison of that group alone.
#include "mapprior/eval/window_compare.h"

#include "mapprior/core/error.h"
#include "mapprior/core/window_dataset.h"

#include <random>

#include "mapprior_test/test_paths.h"
#include <gtest/gtest.h>

namespace mapprior {
namespace {

constexpr int kSide = 16;
constexpr std::size_t kValues = static_cast<std::size_t>(kNumClasses) * kSide * kSide;

// `count` random 6 x 16 x 16 windows: a drivable band at a random row, sparse other classes.
std::vector<std::uint8_t> random_windows(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> v(count * kValues, 0);
  for (int i = 0; i < count; ++i) {
    std::uint8_t* w = v.data() + i * kValues;
    const int row = static_cast<int>(rng() % 12);
    for (int r = row; r < row + 4; ++r)
      for (int c = 0; c < kSide; ++c) w[r * kSide + c] = 1;
    for (std::size_t k = kSide * kSide; k < kValues; ++k) w[k] = rng() % 9 == 0;
  }
  return v;
}

void write_mpw(const std::filesystem::path& p, const std::vector<std::uint8_t>& v) {
  WindowDatasetWriter w(p, kNumClasses, kSide, kSide);
  for (std::size_t i = 0; i < v.size() / kValues; ++i) w.append(v.data() + i * kValues, {});
  w.close();
}

WindowCompareOptions small_options() {
  WindowCompareOptions o;
  o.max_windows = 0;
  o.pool = 4;
  return o;
}

TEST(WindowCompare, InMemoryEqualsFiles) {
  mapprior_test::TempDir tmp;
  const auto real = random_windows(12, 1), gen = random_windows(9, 2);
  write_mpw(tmp / "real.mpw", real);
  write_mpw(tmp / "gen.mpw", gen);
  WindowCompareOptions o = small_options();
  o.max_windows = 7;  // subsampled RBF and statistics
  const WindowComparison f = compare_windows(tmp / "real.mpw", tmp / "gen.mpw", o);
  const WindowComparison m =
      compare_windows(WindowSet::of(real, kNumClasses, kSide, kSide, "real"),
                      WindowSet::of(gen, kNumClasses, kSide, kSide, "gen"), o);
  EXPECT_EQ(f.linear_mmd, m.linear_mmd);
  EXPECT_EQ(f.linear_mmd_unbiased, m.linear_mmd_unbiased);
  EXPECT_EQ(f.rbf.mmd2, m.rbf.mmd2);
  EXPECT_EQ(f.rbf.n_real, 7u);
  EXPECT_EQ(f.real_stats.road_km, m.real_stats.road_km);
  EXPECT_EQ(f.generated_stats.junctions, m.generated_stats.junctions);
  EXPECT_EQ(f.real_windows, 12u);
  EXPECT_TRUE(m.groups.empty());
  EXPECT_FALSE(to_json(m).contains("groups"));
}

TEST(WindowCompare, SubsetIsThoseWindows) {
  const auto real = random_windows(10, 3), gen = random_windows(10, 4);
  const WindowSet r = WindowSet::of(real, kNumClasses, kSide, kSide, "real");
  const WindowSet g = WindowSet::of(gen, kNumClasses, kSide, kSide, "gen");
  const std::vector<std::uint64_t> pick = {1, 4, 5, 8};
  std::vector<std::uint8_t> picked;
  for (std::uint64_t i : pick)
    picked.insert(picked.end(), gen.begin() + i * kValues, gen.begin() + (i + 1) * kValues);
  const WindowComparison a = compare_windows(r, g.subset(pick), small_options());
  const WindowComparison b = compare_windows(
      r, WindowSet::of(picked, kNumClasses, kSide, kSide, "picked"), small_options());
  EXPECT_EQ(a.generated_windows, 4u);
  EXPECT_EQ(a.linear_mmd, b.linear_mmd);
  EXPECT_EQ(a.rbf.mmd2, b.rbf.mmd2);
  EXPECT_THROW(g.subset({10}), InputError);
  EXPECT_THROW(
      WindowSet::of(std::vector<std::uint8_t>(kValues + 1), kNumClasses, kSide, kSide, "x"),
      InputError);
}

// Group g against the real set = the comparison of g's windows alone at the overall σ².
TEST(WindowCompare, GroupsMatchSeparateComparisons) {
  const auto real = random_windows(10, 5), gen = random_windows(9, 6);
  const WindowSet r = WindowSet::of(real, kNumClasses, kSide, kSide, "real");
  WindowSet g = WindowSet::of(gen, kNumClasses, kSide, kSide, "gen");
  g.groups = {0, 0, 0, 1, 1, 1, 1, -1, 2};  // group 2: one window
  const WindowComparison all = compare_windows(r, g, small_options());
  ASSERT_EQ(all.groups.size(), 3u);
  for (int k = 0; k < 2; ++k) {
    std::vector<std::uint64_t> idx;
    for (std::uint64_t i = 0; i < 9; ++i)
      if (g.groups[i] == k) idx.push_back(i);
    WindowSet alone = g.subset(idx);
    alone.groups.clear();
    WindowCompareOptions o = small_options();
    o.sigma2 = all.rbf.sigma2;
    const WindowComparison one = compare_windows(r, alone, o);
    const GroupComparison& gc = all.groups[k];
    EXPECT_EQ(gc.windows, idx.size());
    EXPECT_DOUBLE_EQ(*gc.linear_mmd, one.linear_mmd);
    EXPECT_DOUBLE_EQ(*gc.linear_mmd_unbiased, one.linear_mmd_unbiased);
    ASSERT_TRUE(gc.rbf.has_value());
    EXPECT_NEAR(gc.rbf->mmd2, one.rbf.mmd2, 1e-9);
    EXPECT_EQ(gc.stats.road_km, one.generated_stats.road_km);
  }
  EXPECT_EQ(all.groups[2].windows, 1u);
  EXPECT_TRUE(all.groups[2].linear_mmd.has_value());
  EXPECT_FALSE(all.groups[2].linear_mmd_unbiased.has_value());
  EXPECT_FALSE(all.groups[2].rbf.has_value());
  const nlohmann::json j = to_json(all);
  ASSERT_EQ(j["groups"].size(), 3u);
  EXPECT_TRUE(j["groups"][2]["rbf_mmd"].is_null());
  g.groups.pop_back();
  EXPECT_THROW(compare_windows(r, g, small_options()), InputError);
}

}  // namespace
}  // namespace mapprior
