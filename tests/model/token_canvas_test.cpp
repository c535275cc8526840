// The sparse token canvas: get/set at negative coordinates, window round trips, memory that
// grows with what is set, deterministic chunk iteration.
#include <gtest/gtest.h>

#include "mapprior/model/token_canvas.h"

using namespace mapprior;

TEST(TokenCanvas, GetSetAcrossChunkBorders) {
  TokenCanvas c(4);
  EXPECT_FALSE(c.known(0, 0));
  EXPECT_EQ(c.get(-1, -1), TokenCanvas::kUnknown);
  c.set(-1, -1, 7);  // chunk (-1, -1)
  c.set(0, 0, 8);    // chunk (0, 0)
  c.set(3, -4, 9);   // chunk (0, -1)
  c.set(-5, 2, 10);  // chunk (-2, 0)
  EXPECT_EQ(c.get(-1, -1), 7);
  EXPECT_EQ(c.get(0, 0), 8);
  EXPECT_EQ(c.get(3, -4), 9);
  EXPECT_EQ(c.get(-5, 2), 10);
  EXPECT_EQ(c.get(-1, 0), TokenCanvas::kUnknown);
  EXPECT_EQ(c.chunk_count(), 4u);
  EXPECT_EQ(c.known_count(), 4u);
  c.set(0, 0, 11);  // overwrite keeps the count
  EXPECT_EQ(c.known_count(), 4u);
  c.set(0, 0, TokenCanvas::kUnknown);  // clearing the last token of a chunk frees it
  EXPECT_EQ(c.chunk_count(), 3u);
  EXPECT_EQ(c.known_count(), 3u);
  TokenCoord lo, hi;
  ASSERT_TRUE(c.bounds(&lo, &hi));
  EXPECT_EQ(lo.col, -5);
  EXPECT_EQ(lo.row, -4);
  EXPECT_EQ(hi.col, 3);
  EXPECT_EQ(hi.row, 2);
  EXPECT_THROW(c.set(1, 1, -2), std::exception);
}

TEST(TokenCanvas, WindowRoundTripKeepsUnsetTokensUnknown) {
  TokenCanvas c(32);
  std::vector<std::int32_t> w(12 * 12, TokenCanvas::kUnknown);
  for (int i = 0; i < 144; i += 3) w[i] = i;
  c.set_window(-40, 25, 12, w);  // straddles chunks in both directions
  EXPECT_EQ(c.window(-40, 25, 12), w);
  EXPECT_EQ(c.known_count(), 48u);
  EXPECT_EQ(c.get(-40 + 3, 25), 3);
  EXPECT_EQ(c.get(-40 + 1, 25), TokenCanvas::kUnknown);
  // Writing a window of unknowns changes nothing.
  c.set_window(-40, 25, 12, std::vector<std::int32_t>(144, TokenCanvas::kUnknown));
  EXPECT_EQ(c.window(-40, 25, 12), w);
  // The window one token to the right sees the same codes shifted.
  auto shifted = c.window(-39, 25, 12);
  EXPECT_EQ(shifted[2], w[3]);
}

TEST(TokenCanvas, MemoryGrowsWithWhatIsSetNotTheBoundingBox) {
  TokenCanvas c(32);
  c.set(0, 0, 1);
  c.set(1'000'000, -2'000'000, 2);  // a bounding box of 2e12 tokens
  EXPECT_EQ(c.chunk_count(), 2u);
  EXPECT_LT(c.memory_bytes(), 20'000u);
  // A 1000-token line along a row touches 1000 / 32 chunks.
  TokenCanvas line(32);
  for (int i = 0; i < 1000; ++i) line.set(i, 5, i % 17);
  EXPECT_EQ(line.chunk_count(), 32u);
}

TEST(TokenCanvas, ChunkIterationIsSortedAndComplete) {
  TokenCanvas c(8);
  c.set(20, 3, 1);
  c.set(-3, 3, 2);
  c.set(0, -9, 3);
  std::vector<std::pair<std::int64_t, std::int64_t>> origins;
  std::size_t known = 0;
  c.for_each_chunk([&](TokenCoord o, const std::vector<std::int32_t>& t) {
    origins.emplace_back(o.col, o.row);
    for (auto v : t) known += v != TokenCanvas::kUnknown;
  });
  std::vector<std::pair<std::int64_t, std::int64_t>> want = {{0, -16}, {-8, 0}, {16, 0}};
  EXPECT_EQ(origins, want);
  EXPECT_EQ(known, 3u);
}
