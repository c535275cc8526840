#pragma once
// Reads any supported map source into a georeferenced LayoutRaster at 0.5 m/px.
//
//   MapReadOptions opt;                               // resolution, margin
//   LayoutRaster berlin = read_map("osm.net.xml", opt);   // .net.xml, .osm, .json, .tif
//   MapFormat f = detect_format("scene.json");        // MapFormat::kNuScenes
#include <filesystem>
#include <string>

#include "mapprior/core/layout_raster.h"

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

}  // namespace mapprior
