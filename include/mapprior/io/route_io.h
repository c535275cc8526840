#pragma once
// Reading routes (GeoJSON, GPX, any OGR line layer) into a raster's local frame, and writing
// them back as GeoJSON.
//
//   LayoutRaster map = read_geotiff("berlin.tif");
//   Route route = read_route("drive.geojson", map.geo);     // InputError naming the file
//   write_route_geojson(route, map.geo, "out/route.geojson");
//
// Which CRS the coordinates are in:
//  - GPX: always WGS 84 longitude/latitude.
//  - GeoJSON with a "crs" member (GeoJSON 2008): that CRS.
//  - GeoJSON without one: WGS 84 longitude/latitude (RFC 7946) when every position lies in
//    [-180, 180] x [-90, 90] and the raster has a projected CRS whose extent lies outside that box
//    (so metres cannot be mistaken for degrees); otherwise the raster's CRS coordinates
//    (local + crs_offset; plain local metres for a raster without a CRS).
//  - Other OGR formats (.gpkg, .shp ...): the layer's CRS, else the raster's.
// Routes in another CRS are transformed into the raster's CRS (needs the raster to have one).
#include <filesystem>

#include "mapprior/core/layout_raster.h"
#include "mapprior/core/route.h"

namespace mapprior {

namespace fs = std::filesystem;

// The first LineString (or the parts of the first MultiLineString, joined) in the file, in the
// raster's local frame. Throws InputError: file missing, unreadable, no LineString, < 2 points,
// a CRS that cannot be transformed.
Route read_route(const fs::path& path, const GeoReference& geo);

// Writes the route as a GeoJSON Feature with a LineString (atomic): WGS 84 longitude/latitude
// (RFC 7946) when the raster has a CRS, else local metres. Properties: length_m.
void write_route_geojson(const Route& route, const GeoReference& geo, const fs::path& path);

}  // namespace mapprior
