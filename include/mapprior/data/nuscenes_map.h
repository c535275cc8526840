#pragma once
// nuScenes map-expansion JSON (drivable_area, ped_crossing, walkway, stop_line, carpark_area,
// road_divider, lane_divider) rasterized into a LayoutRaster.
//
//   MapReadOptions opt;
//   LayoutRaster r = read_nuscenes_map("boston-seaport.json", opt);
//   double drivable = r.class_fraction(0);
#include <filesystem>

#include "mapprior/core/layout_raster.h"
#include "mapprior/data/map_source.h"

namespace mapprior {

namespace fs = std::filesystem;

// Throws InputError naming the file and the missing or malformed table.
LayoutRaster read_nuscenes_map(const fs::path& path, const MapReadOptions& options);

}  // namespace mapprior
