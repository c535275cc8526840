#pragma once
// PNG strips: the map straightened along a route (distance along the route as columns, lateral
// offset as rows, left of travel at the top), cut into fixed-length pieces with a legend and a
// distance label. Without a route the map is cut into square tiles instead.
//
//   StripOptions opt;  opt.strip_length = 1000;                   // metres per PNG
//   LayoutRaster s = straighten(map, route, 0, 500, opt);         // 1000 x 192 px at 0.5 m/px
//   std::vector<fs::path> files = write_route_strips(map, route, "out/strips", opt);
//   std::vector<fs::path> tiles = write_tiles(map, "out/tiles", opt);
#include <filesystem>
#include <vector>

#include "mapprior/core/layout_raster.h"
#include "mapprior/core/map_source.h"
#include "mapprior/core/route.h"

namespace mapprior {

namespace fs = std::filesystem;

struct StripOptions {
  double strip_length = 1000;  // metres of route per strip PNG (also the tile side without a route)
  double half_width = 48;      // metres left and right of the route (96 m: one model window)
  double resolution = kMetersPerPixel;  // metres per strip pixel, along and across
  double smoothing = 20;       // metres: window of the direction that sets the lateral axis
  bool legend = true;          // legend and distance label under each strip
  // Throws InputError naming the field when a value is out of range.
  void check() const;
};

// Resamples the map along the route between arc lengths s0 and s1 (metres): column j is
// s0 + (j + 0.5) * resolution, row i is offset half_width - (i + 0.5) * resolution to the left.
// Nearest-neighbour, so binary classes stay binary; points off the map are nodata. The result's
// GeoReference is the (s, offset) frame: origin_x = s0, origin_y = half_width.
LayoutRaster straighten(const LayoutRaster& map, const Route& route, double s0, double s1,
                        const StripOptions& options = {});

// Writes strip_000.png, strip_001.png ... (the last one shorter) into dir; returns the paths.
std::vector<fs::path> write_route_strips(const LayoutRaster& map, const Route& route,
                                         const fs::path& dir, const StripOptions& options = {});
std::vector<fs::path> write_route_strips(const MapSource& map, const Route& route,
                                         const fs::path& dir, const StripOptions& options = {});
// Writes tile_r<row>_c<col>.png for every tile with a mapped pixel; returns the paths.
std::vector<fs::path> write_tiles(const LayoutRaster& map, const fs::path& dir,
                                  const StripOptions& options = {});

}  // namespace mapprior
