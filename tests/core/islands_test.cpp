// Islands: small components clear of the border go, large ones and those at the border stay.
#include <gtest/gtest.h>

#include "mapprior/core/islands.h"

using namespace mapprior;

TEST(Islands, SmallComponentsClearOfTheBorderGo) {
  BinaryMask m(12, 10);
  // A 2 x 2 island (4 px), a diagonal pair (2 px, one component with 8-connectivity), a 3 x 3
  // block (9 px), and a 1 x 3 stub on the left border.
  for (int r = 2; r < 4; ++r)
    for (int c = 2; c < 4; ++c) m.at(r, c) = 1;
  m.at(5, 4) = m.at(6, 5) = 1;
  for (int r = 5; r < 8; ++r)
    for (int c = 7; c < 10; ++c) m.at(r, c) = 1;
  for (int c = 0; c < 3; ++c) m.at(8, c) = 1;
  const BinaryMask before = m;
  std::vector<int> firsts;
  BinaryMask gone = remove_islands(m, 5, &firsts);  // fewer than 5 px go
  EXPECT_EQ(firsts, (std::vector<int>{2 * 12 + 2, 5 * 12 + 4}));
  EXPECT_EQ(gone.count(), 6u);
  EXPECT_FALSE(m.at(2, 2) || m.at(3, 3) || m.at(5, 4) || m.at(6, 5));
  EXPECT_TRUE(m.at(6, 8));                   // 9 px: kept
  EXPECT_TRUE(m.at(8, 0) && m.at(8, 2));     // on the border: kept, however small
  EXPECT_EQ(m.count() + gone.count(), before.count());
  // Nothing is small enough below 2 px; everything clear of the border goes below 10.
  BinaryMask a = before;
  EXPECT_EQ(remove_islands(a, 2).count(), 0u);
  BinaryMask b = before;
  EXPECT_EQ(remove_islands(b, 10).count(), 15u);
  EXPECT_EQ(b.count(), 3u);
}
