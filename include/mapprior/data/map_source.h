#pragma once
// Reads any supported map source into a georeferenced LayoutRaster at 0.5 m/px.
//
//   MapReadOptions opt;                               // resolution, margin
//   LayoutRaster berlin = read_map("osm.net.xml", opt);   // .net.xml, .osm, .json, .tif
//   MapFormat f = detect_format("scene.json");        // MapFormat::kNuScenes
//   RenderOptions ro;  render_map("osm.net.xml", "out", ro);   // out/overview.png, out/map.tif
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "mapprior/core/layout_raster.h"
#include "mapprior/data/road_chain.h"

namespace mapprior {

namespace fs = std::filesystem;

enum class MapFormat { kSumoNet, kOsm, kNuScenes, kGeoTiff, kUnknown };

struct MapReadOptions {
  double resolution = kMetersPerPixel;  // metres per pixel
  double margin = 8.0;                  // metres of empty border around what was drawn
  bool rebuild_sidewalks = false;       // SUMO: run netconvert --sidewalks.guess --crossings.guess first
};

MapFormat detect_format(const fs::path& path);
// Throws InputError naming the file and the problem (missing, malformed, no lanes ...).
LayoutRaster read_map(const fs::path& path, const MapReadOptions& options = {});

struct RenderOptions {
  MapReadOptions read;   // how the source is read
  int max_side = 4096;   // overview.png: longer side in pixels (downsampled, area-averaged)
  // SUMO nets: also write out_dir/route.geojson, the net's longest straight-on road chain
  // (data/road_chain.h), so eval realism can cut windows along it as along a generated strip.
  bool route_chain = false;
  RoadChainOptions chain;
  void check() const;    // throws InputError explaining what is wrong
};

// Renders a whole source as out_dir/overview.png and out_dir/map.tif (6-band GeoTIFF), and
// out_dir/route.geojson with options.route_chain.
// Checks out_dir is writable before reading; each file is written atomically. Returns a summary
// (size, extent, class fractions, seconds per stage) for --json style output.
nlohmann::json render_map(const fs::path& input, const fs::path& out_dir,
                          const RenderOptions& options = {});

}  // namespace mapprior
