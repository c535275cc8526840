#pragma once
// Islands: small connected components of a mask that touch nothing, such as the specks of
// drivable area a sampler leaves off the roads. Real maps have almost none between 1 and 64 m²
// (docs/realism.md, "Drivable islands").
//
//   BinaryMask road = ...;
//   BinaryMask gone = remove_islands(road, 256);   // 8-connected, < 256 px, clear of the border
//
// Plain C++ (no OpenCV): the model module uses it when decoding.
#include <cstddef>
#include <vector>

#include "mapprior/core/skeleton.h"

namespace mapprior {

// Clears every 8-connected component of `mask` with fewer than `max_area` pixels that does not
// touch the mask's border (a component there may go on outside it). Returns the cleared pixels;
// *firsts (when given) gets each cleared component's first pixel (row-major index), in order.
BinaryMask remove_islands(BinaryMask& mask, std::size_t max_area, std::vector<int>* firsts = nullptr);

}  // namespace mapprior
