#pragma once
// read_route against the two kinds of map: a local frame without a CRS, and a projected map
// (UTM 33N, far from the origin) so degrees are recognised and transformed.
#include "fuzz_util.h"
#include "mapprior/core/route.h"
#include "mapprior/io/route_io.h"

namespace mapprior_fuzz {

inline int fuzz_route(const FuzzFile& file, const std::uint8_t* data, std::size_t size) {
  using namespace mapprior;
  static const GeoReference local = GeoReference::local(0, 0, 0.5);
  static const GeoReference utm = [] {
    GeoReference g = GeoReference::local(0, 0, 0.5);
    g.crs = "EPSG:32633";
    g.crs_offset = {389000.0, 5819000.0};  // Berlin
    return g;
  }();
  file.write(data, size);
  for (const GeoReference* geo : {&local, &utm})
    fuzz_expect_errors([&] {
      Route r = read_route(file.path(), *geo);
      r.point_at(r.length() / 2);
    });
  return 0;
}

}  // namespace mapprior_fuzz
