#pragma once
// The one boundary between GDAL's C status codes and the project's exceptions and logger
// (after PDAL's gdal::ErrorHandler). No GDAL types leak through this header.
//
//   install_gdal_error_handler();   // once: registers drivers, routes GDAL messages to log
//   gdal_clear_error();
//   if (!dataset) throw_gdal_error<OutputError>(path.string() + ": cannot create GeoTIFF");
//   std::string wkt = crs_to_wkt("EPSG:25833");   // InputError when GDAL cannot parse it
#include <cstddef>
#include <string>

#include "mapprior/core/error.h"

namespace mapprior {

// Registers all GDAL/OGR drivers and installs a handler that sends GDAL debug messages to
// log::debug, warnings to log::warn and failures to log::debug (failures are turned into
// exceptions by the caller). Idempotent and thread-safe.
void install_gdal_error_handler();

// The last GDAL failure on this thread, or "unknown GDAL error".
std::string gdal_last_error();
void gdal_clear_error();

// Throws E(context + " (GDAL: <last message>)").
template <typename E>
[[noreturn]] void throw_gdal_error(const std::string& context) {
  throw E(context + " (GDAL: " + gdal_last_error() + ")");
}

// WKT2 for a WKT, PROJ string, "EPSG:n" or any other OGRSpatialReference::SetFromUserInput
// form. Throws InputError naming the string when it cannot be parsed.
std::string crs_to_wkt(const std::string& user_input);
// True when two CRS strings describe the same CRS (OSRIsSame); false when either is empty.
bool same_crs(const std::string& a, const std::string& b);
// Caps GDAL's block cache (default: 5% of RAM), so reading and writing large tiled files
// keeps a bounded footprint.
void limit_gdal_cache(std::size_t bytes);
// True when the CRS is geographic (degrees), e.g. EPSG:4326.
bool crs_is_geographic(const std::string& crs);

}  // namespace mapprior
