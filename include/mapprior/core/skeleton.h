#pragma once
// Binary masks and their skeletons: Zhang-Suen thinning, spur pruning, skeleton length. Plain
// C++ (no OpenCV), so the model module can draw road centre lines (the sketch of
// core/perception.h) as well as eval measure them.
//
//   BinaryMask road(192, 192);  road.at(r, c) = 1;  ...
//   BinaryMask centre = thin_padded(road, 8, /*spur_px=*/16);
#include <cstddef>
#include <cstdint>
#include <vector>

namespace mapprior {

// A binary mask (nonzero = on), row-major.
struct BinaryMask {
  int width = 0, height = 0;
  std::vector<std::uint8_t> data;
  BinaryMask() = default;
  BinaryMask(int w, int h) : width(w), height(h), data(static_cast<std::size_t>(w) * h, 0) {}
  std::uint8_t& at(int row, int col) { return data[static_cast<std::size_t>(row) * width + col]; }
  std::uint8_t at(int row, int col) const {
    return data[static_cast<std::size_t>(row) * width + col];
  }
  std::size_t count() const;
};

// Zhang-Suen thinning (1984): two sub-iterations until stable; pixels outside the image are 0.
// Output is 0/1.
BinaryMask zhang_suen_thin(const BinaryMask& mask);
// Skeleton length in pixels along pixel centres: 1 per 4-adjacent pair, √2 per diagonal pair
// whose two shared 4-neighbours are both off (so an L corner is not counted twice).
double skeleton_length_px(const BinaryMask& skeleton);
// Spur pruning. Take the branch pixels out of the skeleton (as count_junctions finds them): what
// is left falls apart into 8-connected pieces. A piece that holds an end point of the skeleton (a
// pixel whose neighbour ring has a single run of on pixels) and touches exactly one junction
// (cluster of branch pixels) is a spur; it is removed when its length from the end point to the
// junction (skeleton_length_px of the piece, plus 1 for the step onto the junction) is below
// max_length_px. One pass: branches that only become spurs once others are gone stay, and so do
// pieces between two junctions, loops and free-standing lines. Blob-shaped junction areas and
// ragged road edges thin into such spurs, each adding a false branch point.
BinaryMask prune_spurs(const BinaryMask& skeleton, double max_length_px);
// Thinning erodes open ends by about half the road width, which at a window border would cut
// every road that leaves the window short. thin_padded thins a copy padded by `pad` px of
// replicated border pixels and crops it back, so roads that cross the border keep their skeleton
// up to it. Spurs are pruned (spur_px > 0) before cropping, where a road leaving the raster runs
// on through the padding and so is no spur.
BinaryMask thin_padded(const BinaryMask& mask, int pad, double spur_px = 0);

// The 8 neighbours of (r, c) in Zhang-Suen order P2..P9 (N, NE, E, SE, S, SW, W, NW); outside
// the mask counts as off.
void ring_neighbours(const BinaryMask& m, int r, int c, int nb[8]);
// 0 -> 1 transitions around that ring: the number of separate runs of on neighbours.
int ring_runs(const int nb[8]);

}  // namespace mapprior
