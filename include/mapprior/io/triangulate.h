#pragma once
// Ear-clipping triangulation of polygons with holes (holes bridged into the outer ring first).
//
//   Polygon sq{{{0, 0}, {4, 0}, {4, 4}, {0, 4}}, {{{1, 1}, {1, 3}, {3, 3}, {3, 1}}}};
//   std::vector<Triangle> tris;
//   if (triangulate(sq, &tris)) { ... }   // 8 triangles, total area 12
//
// Vertex indices count the outer ring first, then each hole in order. Triangles come out
// counter-clockwise in a y-up frame whatever the input ring orientation. Rings may touch at
// vertices (pixel outlines do at diagonal saddles). With integer coordinates every test is exact.
#include <array>
#include <cstdint>
#include <vector>

#include "mapprior/core/geometry.h"

namespace mapprior {

using Triangle = std::array<std::uint32_t, 3>;

// Returns false, leaving *triangles empty, when no clean triangulation was found (crossing
// rings, or the triangles' total area differs from the polygon's area); callers fall back.
bool triangulate(const Polygon& polygon, std::vector<Triangle>* triangles);

// The absolute area covered by a set of triangles over the polygon's vertices (for checks).
double triangles_area(const Polygon& polygon, const std::vector<Triangle>& triangles);

}  // namespace mapprior
