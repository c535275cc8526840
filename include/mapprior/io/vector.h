#pragma once
// Vector export through OGR: polygons per class (holes kept) and divider centre lines, in the
// raster's CRS (coordinates = geotransform applied to pixel corners).
//
//   VectorOptions opt;  opt.simplify_tolerance = 0.25;
//   VectorStats s = write_vector(raster, "out/map.gpkg", opt);    // or "out/map.geojson"
//   log::info() << s.centerline_length_m << " m of divider centre lines";
//
// GeoPackage: one polygon layer per class, named after the class (drivable_area, ...; empty
// classes get empty layers), and a line layer "divider_centerline". GeoJSON holds one layer, so
// every feature carries a "class" property ("divider_centerline" for the lines). Polygon
// fields: class, area_m2 (of the simplified polygon). Line fields: class, length_m.
#include <array>
#include <cstddef>
#include <filesystem>
#include <string>

#include "mapprior/core/classes.h"
#include "mapprior/core/layout_raster.h"

namespace mapprior {

namespace fs = std::filesystem;

struct VectorOptions {
  double simplify_tolerance = 0.25;  // metres; Douglas-Peucker per ring, 0 = exact pixel edges
  double min_centerline_length = 1.0;  // metres; shorter skeleton pieces (spurs) are dropped
  bool rfc7946 = false;  // GeoJSON only: write WGS84 lon/lat (RFC 7946) instead of the raster CRS
  std::uint8_t threshold = 128;  // a class is present where value >= threshold
  // Throws InputError naming the field when a value is out of range.
  void check() const;
};

struct VectorStats {
  std::array<std::size_t, kNumClasses> polygons{};  // features per class
  std::size_t centerlines = 0;
  double centerline_length_m = 0;
};

// Format by extension: .gpkg (GeoPackage), .geojson or .json (GeoJSON). Writes to a temporary
// file beside the target and renames it. Throws InputError for an unknown extension, an empty
// raster or bad options; OutputError when the file cannot be written.
VectorStats write_vector(const LayoutRaster& raster, const fs::path& path,
                         const VectorOptions& options = {});

}  // namespace mapprior
