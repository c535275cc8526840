// SUMO .net.xml (pugixml) -> SumoNet -> LayoutRaster: parse_sumo_net and rasterize_sumo_net.
#include <algorithm>
#include <cmath>

#include "fuzz_util.h"
#include "mapprior/data/sumo_net.h"

using namespace mapprior;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mapprior_fuzz::FuzzFile file(".net.xml");
  file.write(data, size);
  return mapprior_fuzz::fuzz_expect_errors([&] {
    SumoNet net = parse_sumo_net(file.path());
    // Rasterize at a resolution that keeps the raster near 1e6 px: the reader's own bound
    // (4e8 px) is above the fuzzer's 2 GB memory limit, and a big valid net is not a finding.
    Box2 box;
    double max_width = 0;
    for (const auto& e : net.edges)
      for (const auto& l : e.lanes) {
        for (const auto& p : l.shape) box.extend(p);
        max_width = std::max(max_width, l.width);
      }
    for (const auto& j : net.junctions)
      for (const auto& p : j.shape) box.extend(p);
    if (!box.valid()) return;
    MapReadOptions opt;
    const double pad = 2 * (opt.margin + max_width);
    const double area = (box.max.x() - box.min.x() + pad) * (box.max.y() - box.min.y() + pad);
    if (!std::isfinite(area)) return;
    opt.resolution = std::max(opt.resolution, std::sqrt(area / 1e6));
    rasterize_sumo_net(net, opt);
  });
}
