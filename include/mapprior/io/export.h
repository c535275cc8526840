#pragma once
// One call that writes a map in every requested format, atomically as a set: outputs are
// staged in a hidden directory inside out_dir and moved in only when all succeeded.
//
//   ExportOptions opt;  opt.formats = {"geotiff", "png", "gif"};
//   ExportReport rep = export_map(map, &route, "out", opt);   // route may be nullptr
//   for (const auto& f : rep.files) log::info() << f.path << " " << f.bytes;
//
// Files in out_dir: <stem>.tif (or <stem>_<class>.tif with geotiff.separate), overview.png,
// strips/strip_NNN.png (with a route) or tiles/tile_rRR_cCC.png (without), flythrough.gif,
// <stem>.glb, <stem>.gpkg, <stem>.geojson, route.geojson (when a route is given).
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapprior/core/layout_raster.h"
#include "mapprior/core/route.h"
#include "mapprior/io/geotiff.h"
#include "mapprior/io/gif.h"
#include "mapprior/io/gltf.h"
#include "mapprior/io/strips.h"

namespace mapprior {

namespace fs = std::filesystem;

struct ExportOptions {
  // Any of: geotiff, png, gif, gltf, gpkg, geojson. gif needs a route.
  std::vector<std::string> formats = {"geotiff", "png"};
  std::string stem = "map";       // file name stem of the GeoTIFF, glTF and vector files
  int overview_max_side = 4096;   // pixels, longer side of overview.png
  double min_route_inside = 0.5;  // fraction of the route that must lie on the map
  GeoTiffOptions geotiff;         // --cog, --separate
  StripOptions strips;            // --strip-length
  GifOptions gif;                 // --frame-step, --frame-delay, --max-frames, --frame-size
  GltfOptions gltf;
  // Throws InputError for an unknown format or an option out of range.
  void check() const;
};

// The formats export_map knows, in the order it writes them.
const std::vector<std::string>& export_formats();

struct ExportedFile {
  std::string format;
  fs::path path;            // final path in out_dir
  std::uintmax_t bytes = 0;
};

struct ExportTiming {
  std::string format;
  double seconds = 0;
  std::uintmax_t bytes = 0;  // all files of the format
  int files = 0;
};

struct ExportReport {
  std::vector<ExportedFile> files;
  std::vector<ExportTiming> timings;
  std::size_t gltf_triangles = 0;
  int gif_frames = 0;
  double route_length_m = 0;
  nlohmann::json to_json() const;
};

// Throws InputError for an empty map (no mapped pixel or no class pixel), a route that lies
// off the map, or a format that needs a route without one; OutputError when out_dir cannot be
// written. On any error nothing new is left in out_dir.
ExportReport export_map(const LayoutRaster& map, const Route* route, const fs::path& out_dir,
                        const ExportOptions& options);
// The same from any MapSource: a map on disk (MapSpool, GeoTiffSource) is read a window at a
// time, so memory stays bounded; tiles without a route and vector formats read it whole.
ExportReport export_map(const MapSource& map, const Route* route, const fs::path& out_dir,
                        const ExportOptions& options);

// About how many bytes export_map writes for a map of `mapped_px` mapped pixels (an upper
// estimate from measured outputs: compressed rasters and meshes of road layouts, a GIF frame
// uncompressed). generate checks the free space against it before it starts.
std::uint64_t estimate_export_bytes(double mapped_px, bool with_route,
                                    const ExportOptions& options);

// Reads the map (read_geotiff) and the route (read_route, in the map's frame), then export_map.
ExportReport export_files(const fs::path& map_path, const fs::path& route_path,
                          const fs::path& out_dir, const ExportOptions& options);

}  // namespace mapprior
