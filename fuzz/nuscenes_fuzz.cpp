// nuScenes map-expansion JSON -> LayoutRaster: read_nuscenes_map.
#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "fuzz_util.h"
#include "mapprior/data/nuscenes_map.h"

using namespace mapprior;

// The extent of every finite node, so the harness can pick a resolution that keeps the raster
// near 1e6 px (the reader's own bound, 4e9 bytes, is above the fuzzer's 2 GB memory limit).
static double node_area(const std::uint8_t* data, std::size_t size) {
  nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (!j.is_object() || !j.contains("node") || !j["node"].is_array()) return 0;
  double x0 = 1e308, x1 = -1e308, y0 = 1e308, y1 = -1e308;
  for (const auto& n : j["node"]) {
    if (!n.is_object()) continue;
    auto x = n.find("x"), y = n.find("y");
    if (x == n.end() || y == n.end() || !x->is_number() || !y->is_number()) continue;
    double xv = x->get<double>(), yv = y->get<double>();
    if (!std::isfinite(xv) || !std::isfinite(yv)) continue;
    x0 = std::min(x0, xv), x1 = std::max(x1, xv), y0 = std::min(y0, yv), y1 = std::max(y1, yv);
  }
  if (x1 < x0) return 0;
  return (x1 - x0 + 20) * (y1 - y0 + 20);
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mapprior_fuzz::FuzzFile file(".json");
  file.write(data, size);
  MapReadOptions opt;
  const double area = node_area(data, size);
  if (!std::isfinite(area)) return 0;
  opt.resolution = std::max(opt.resolution, std::sqrt(area / 1e6));
  return mapprior_fuzz::fuzz_expect_errors([&] { read_nuscenes_map(file.path(), opt); });
}
