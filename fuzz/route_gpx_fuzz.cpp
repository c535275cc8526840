// GPX routes (GDAL's GPX driver, WGS 84 into the map's CRS): read_route on .gpx.
#include "route_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mapprior_fuzz::FuzzFile file(".gpx");
  return mapprior_fuzz::fuzz_route(file, data, size);
}
