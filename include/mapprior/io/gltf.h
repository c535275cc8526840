#pragma once
// glTF 2.0 binary (.glb) road meshes from a layout raster, one node per square tile.
//
//   GltfOptions opt;  opt.tile_size = 250;                 // metres per tile node
//   GltfStats s = write_glb(raster, "out/map.glb", opt);   // atomic; OutputError on failure
//   log::info() << s.triangles << " triangles in " << s.tiles << " tiles";
//
// Axes (right-handed, metres, +Y up): glTF x = east, y = up, z = -north (south). A point at
// local (east e, north n) and height h is glTF (e, h, -n). Local is the raster's metric frame
// (GeoReference: pixel_to_world); CRS coordinates are local + crs_offset, recorded with the CRS
// in asset.extras.mapprior.
//
// Structure: scene -> node "map" -> one child node per tile ("tile_<row>_<col>", translated to
// the tile's north-west corner, vertices relative to it), each with one mesh whose primitives
// are the classes present in the tile (material per class, palette colour). Heights:
// drivable_area and carpark_area at 0; walkway tops at curb_height with vertical side walls
// down to 0; ped_crossing, stop_line and divider as flat decals at decal_offset (+ 5 mm, + 10 mm
// so overlapping paint does not z-fight). Outlines follow pixel edges, so tiles meet without
// gaps; they are simplified with vertices on tile borders kept fixed.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>

#include "mapprior/core/classes.h"
#include "mapprior/core/layout_raster.h"
#include "mapprior/core/map_source.h"

namespace mapprior {

namespace fs = std::filesystem;

struct GltfOptions {
  double simplify_tolerance = 0.25;  // metres; Douglas-Peucker on outlines, 0 = exact pixels
  double tile_size = 250;            // metres per tile node (rounded to whole pixels)
  double curb_height = 0.15;         // metres; walkway top surface
  double decal_offset = 0.02;        // metres above the road for paint (crossing, stop, divider)
  bool curb_walls = true;            // vertical walls around walkways
  std::uint8_t threshold = 128;      // a class is present where value >= threshold
  // Throws InputError naming the field when a value is out of range.
  void check() const;
};

struct GltfClassStats {
  std::size_t triangles = 0;
  std::size_t vertices = 0;
  std::size_t polygons = 0;   // outline regions (per tile)
  std::size_t fallbacks = 0;  // regions meshed as pixel rectangles because ear clipping failed
};

struct GltfStats {
  std::array<GltfClassStats, kNumClasses> per_class{};
  std::size_t tiles = 0;      // tile nodes written (empty tiles are skipped)
  std::size_t triangles = 0;  // all classes
  std::size_t vertices = 0;
  std::uintmax_t file_bytes = 0;
};

// Writes the .glb atomically (temp file + rename). Throws InputError for an empty raster or bad
// options, OutputError when the file cannot be written.
GltfStats write_glb(const LayoutRaster& raster, const fs::path& path,
                    const GltfOptions& options = {});
// The same from any MapSource, reading one tile at a time.
GltfStats write_glb(const MapSource& raster, const fs::path& path,
                    const GltfOptions& options = {});

}  // namespace mapprior
