// GeoJSON routes (nlohmann::json, CRS transforms through GDAL/PROJ): read_route on .geojson.
#include "route_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mapprior_fuzz::FuzzFile file(".geojson");
  return mapprior_fuzz::fuzz_route(file, data, size);
}
