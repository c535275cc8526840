#pragma once
// Exact outlines of a binary mask along pixel edges, with holes, one polygon per 4-connected region.
//
//   MaskRegions r = trace_regions(raster.plane(kWalkway), raster.width(), raster.height(),
//                                 raster.width());
//   for (const Polygon& p : r.polygons) area += ring_area(p.outer);      // = pixel count
//   Vec2 world = raster.geo.pixel_to_world(v.x(), -v.y());               // corner to metres
//
// Why not cv::findContours: it traces pixel centres, which shrinks every shape by half a pixel
// (a 2-px divider loses half its area) and leaves a 1-px gap where two tiles meet. Pixel-edge
// outlines cover exactly the set pixels, so tiles traced separately join without gaps.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "mapprior/core/geometry.h"

namespace mapprior {

// Coordinates are pixel corners in a y-up frame: x = column, y = -row (so y <= 0), integers.
// Outer rings are counter-clockwise (positive ring_area), holes clockwise. Only corner vertices
// are kept (no collinear points). Rings may touch themselves or each other at a vertex where two
// regions meet diagonally; they never cross.
struct MaskRegions {
  int width = 0, height = 0;
  std::vector<Polygon> polygons;      // polygons[i] outlines component i + 1
  std::vector<std::int32_t> labels;   // width * height; 0 = unset, i + 1 = in polygons[i]
};

// A pixel is set when mask[row * stride + col] >= threshold and (valid is empty or
// valid[row * width + col] != 0). Foreground is 4-connected: diagonal neighbours are separate
// regions.
MaskRegions trace_regions(const std::uint8_t* mask, int width, int height, std::ptrdiff_t stride,
                          std::uint8_t threshold = 128, const std::uint8_t* valid = nullptr,
                          std::ptrdiff_t valid_stride = 0);

// Axis-aligned boxes (same frame as the polygons) that cover exactly the pixels of component
// `label`: horizontal runs merged down while they repeat. A fallback that always triangulates.
std::vector<Box2> region_rectangles(const MaskRegions& regions, int label);

// Cuts staircase corners (one incident edge at most 1 px long) at 45 degrees: points half a pixel
// along its two edges (midpoints when shorter) replace it. Longer corners, and those for which
// keep(p) is true (tile-border vertices), stay. Pixel staircases become near-straight chains that
// Douglas-Peucker can straighten at sub-pixel tolerance; area changes by 1/8 px2 per corner,
// convex and concave corners cancelling along a staircase.
Ring chamfer_corners(const Ring& ring, const std::function<bool(const Vec2&)>& keep = {});

// Zhang-Suen thinning of the set pixels to 1-px wide, 8-connected centre lines, with corner
// pixels removed so each line pixel has at most two neighbours along a line. Returns 0/1 bytes.
std::vector<std::uint8_t> thin_mask(const std::uint8_t* mask, int width, int height,
                                    std::ptrdiff_t stride, std::uint8_t threshold = 128);

// Polylines through the pixel centres of a thinned mask (col + 0.5, row + 0.5; y-down pixel
// units): one per chain between end points and junctions, and closed loops. Chains with fewer
// than min_pixels pixels are dropped.
std::vector<Polyline> trace_skeleton(const std::vector<std::uint8_t>& skeleton, int width,
                                     int height, int min_pixels = 2);

}  // namespace mapprior
