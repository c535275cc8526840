// Times every export format on a whole map and on a synthetic route strip, with peak memory.
//
//   mapprior_bench_export --map berlin.tif [--net osm.net.xml] --strip-km 30 --out /tmp/bench
//
// The strip follows a curvy route (a sine of 150 m amplitude, 800 m wavelength / 2 pi) and is
// filled by tiling the real map along it: the pixel at arc length s and lateral offset d copies
// the map pixel at column (s mod map width), row (map height / 2 - d), so it holds real layouts.
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <iostream>

#include <nlohmann/json.hpp>

#include "mapprior/core/log.h"
#include "mapprior/core/route.h"
#include "mapprior/data/map_source.h"
#include "mapprior/io/export.h"
#include "mapprior/io/geotiff.h"

using namespace mapprior;

namespace {
double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

LayoutRaster synthetic_strip(const LayoutRaster& src, double km, Route* route) {
  Polyline pts;
  for (double x = 0; x <= km * 1000; x += 10) pts.emplace_back(x, 150 * std::sin(x / 800));
  *route = Route(pts);
  const double half = 48;
  const int w = static_cast<int>(km * 1000 / kMetersPerPixel) + 1;
  const int h = static_cast<int>((300 + 2 * half + 8) / kMetersPerPixel);
  LayoutRaster r(w, h, GeoReference::local(0, 150 + half + 4));
  r.geo.crs = src.geo.crs;
  r.geo.crs_offset = src.geo.crs_offset;
  r.valid().assign(r.plane_size(), 0);
  Route dense = route->resampled(0.25);
  for (std::size_t k = 0; k < dense.points().size(); ++k) {
    const double s = dense.arc_lengths()[k];
    const Vec2 p = dense.points()[k], t = dense.direction_at(s, 20), n(-t.y(), t.x());
    for (double d = -half; d <= half; d += 0.25) {
      Vec2 q = p + d * n;
      Eigen::Vector2d px = r.geo.world_to_pixel(q.x(), q.y());
      int col = static_cast<int>(px.x()), row = static_cast<int>(px.y());
      if (col < 0 || row < 0 || col >= w || row >= h) continue;
      int sc = static_cast<int>(std::fmod(s / src.geo.resolution, src.width()));
      int sr = std::clamp(static_cast<int>(src.height() / 2 - d / src.geo.resolution), 0,
                          src.height() - 1);
      std::size_t i = static_cast<std::size_t>(row) * w + col;
      r.valid()[i] = 1;
      for (int c = 0; c < kNumClasses; ++c)
        r.plane(c)[i] = src.at(c, sr, sc);
    }
  }
  return r;
}

nlohmann::json bench(const std::string& name, const LayoutRaster& map, const Route& route,
                     const fs::path& out) {
  nlohmann::json j;
  j["case"] = name;
  j["size_px"] = {map.width(), map.height()};
  j["route_km"] = route.length() / 1000;
  for (const std::string f : {"geotiff", "png", "gif", "gltf"}) {
    ExportOptions o;
    o.formats = {f};
    const auto t0 = std::chrono::steady_clock::now();
    ExportReport rep = export_map(map, &route, out / name / f, o);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::uintmax_t bytes = 0;
    for (const auto& t : rep.timings) bytes += t.bytes;
    nlohmann::json r = {{"seconds", sec}, {"bytes", bytes}, {"peak_rss_mb", peak_rss_mb()}};
    if (f == "gltf") {
      r["triangles"] = rep.gltf_triangles;
      r["triangles_per_km_route"] = rep.gltf_triangles / (route.length() / 1000);
    }
    j[f] = r;
    log::info() << name << " " << f << ": " << sec << " s, " << bytes / 1e6 << " MB, peak "
                << peak_rss_mb() << " MB";
  }
  return j;
}
}  // namespace

int main(int argc, char** argv) {
  fs::path map_path, net, out = "/tmp/mapprior-bench-export";
  double km = 30;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i];
    if (a == "--map") map_path = argv[i + 1];
    else if (a == "--net") net = argv[i + 1];
    else if (a == "--strip-km") km = std::stod(argv[i + 1]);
    else if (a == "--out") out = argv[i + 1];
  }
  try {
    LayoutRaster map = !map_path.empty() ? read_geotiff(map_path) : read_map(net);
    // The whole-map route: west to east through the middle.
    const Vec2 a = map.geo.pixel_to_world(0.5, map.height() / 2.0);
    const Vec2 b = map.geo.pixel_to_world(map.width() - 0.5, map.height() / 2.0);
    nlohmann::json j;
    j["whole_map"] = bench("whole_map", map, Route({a, b}), out);
    Route strip_route;
    LayoutRaster strip = synthetic_strip(map, km, &strip_route);
    j["strip"] = bench("strip", strip, strip_route, out);
    std::cout << j.dump(2) << std::endl;
  } catch (const std::exception& e) {
    std::cerr << e.what() << std::endl;
    return 1;
  }
  return 0;
}
