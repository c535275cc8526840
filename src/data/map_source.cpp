#include "mapprior/data/map_source.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <fstream>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/data/netconvert.h"
#include "mapprior/data/nuscenes_map.h"
#include "mapprior/data/sumo_net.h"
#include "mapprior/io/geotiff.h"
#include "mapprior/io/png.h"
#include "mapprior/io/route_io.h"

namespace mapprior {

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// For a plain .xml: look at the root element in the first few KB.
MapFormat sniff_xml(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(8192, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  // Skip the declaration and comments (netconvert writes its whole configuration as a comment).
  std::size_t p = 0;
  while ((p = head.find('<', p)) != std::string::npos) {
    if (head.compare(p, 2, "<?") == 0 || head.compare(p, 2, "<!") == 0) {
      std::size_t end = head.compare(p, 4, "<!--") == 0 ? head.find("-->", p) : head.find('>', p);
      if (end == std::string::npos) break;
      p = end + 1;
      continue;
    }
    if (head.compare(p, 4, "<net") == 0) return MapFormat::kSumoNet;
    if (head.compare(p, 4, "<osm") == 0) return MapFormat::kOsm;
    break;
  }
  return MapFormat::kUnknown;
}

}  // namespace

MapFormat detect_format(const fs::path& path) {
  std::string name = path.filename().string();
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ends_with(name, ".net.xml")) return MapFormat::kSumoNet;
  if (ends_with(name, ".osm") || ends_with(name, ".osm.xml")) return MapFormat::kOsm;
  if (ends_with(name, ".json")) return MapFormat::kNuScenes;
  if (ends_with(name, ".tif") || ends_with(name, ".tiff")) return MapFormat::kGeoTiff;
  if (ends_with(name, ".xml")) return sniff_xml(path);
  return MapFormat::kUnknown;
}

LayoutRaster read_map(const fs::path& path, const MapReadOptions& options) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": no such file; check the path");
  switch (detect_format(path)) {
    case MapFormat::kSumoNet:
      return read_sumo_net(path, options);
    case MapFormat::kOsm: {
      NetconvertResult converted = netconvert_osm(path);
      SumoNet net = parse_sumo_net(converted.net_path);
      net.path = path;
      LayoutRaster r = rasterize_sumo_net(net, options);
      r.metadata["source_format"] = "osm";
      return r;
    }
    case MapFormat::kNuScenes:
      return read_nuscenes_map(path, options);
    case MapFormat::kGeoTiff:
      return read_geotiff(path);
    case MapFormat::kUnknown:
      break;
  }
  throw InputError(path.string() +
                   ": unknown map format; expected a SUMO .net.xml, an OpenStreetMap .osm, a "
                   "nuScenes map-expansion .json or a 6-band GeoTIFF .tif");
}

void RenderOptions::check() const {
  if (!(read.resolution > 0) || read.resolution > 100)
    throw InputError("--resolution " + std::to_string(read.resolution) +
                     ": must be in (0, 100] metres per pixel");
  if (!(read.margin >= 0)) throw InputError("margin must be >= 0 metres");
  if (max_side < 16) throw InputError("--max-side " + std::to_string(max_side) + ": must be >= 16");
  chain.check();
}

nlohmann::json render_map(const fs::path& input, const fs::path& out_dir,
                          const RenderOptions& options) {
  using clock = std::chrono::steady_clock;
  auto secs = [](clock::time_point a, clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  options.check();
  std::error_code ec;
  if (!fs::exists(input, ec)) throw InputError(input.string() + ": no such file; check the path");
  const bool existed = fs::exists(out_dir, ec);
  ensure_writable_dir(out_dir);  // before the (slow) read, so a bad --out fails fast
  fs::path tif = out_dir / "map.tif", png = out_dir / "overview.png",
           route_json = out_dir / "route.geojson";
  nlohmann::json j;
  try {
    if (options.route_chain && detect_format(input) != MapFormat::kSumoNet)
      throw InputError(input.string() +
                       ": --route-chain needs a SUMO .net.xml (the chain follows "
                       "its edges)");
    if (same_file(input, tif) || same_file(input, png) || same_file(input, route_json))
      throw InputError(input.string() +
                       ": the input would be overwritten by the output; choose "
                       "another --out directory");

    auto t0 = clock::now();
    LayoutRaster r = read_map(input, options.read);
    auto t1 = clock::now();
    log::info() << "read " << input.string() << ": " << r.width() << " x " << r.height() << " px ("
                << r.width() * r.geo.resolution << " m x " << r.height() * r.geo.resolution
                << " m) in " << secs(t0, t1) << " s";
    Route chain;
    if (options.route_chain) {  // before any output, so a net without roads leaves none
      chain = longest_road_chain(parse_sumo_net(input), options.chain);
      log::info() << "road chain: " << chain.length() << " m, " << chain.points().size()
                  << " points";
    }
    // All outputs go to temporaries and are renamed together: a failure (a full disk while
    // writing the PNG) leaves neither half of the pair.
    AtomicFile tif_f(tif), png_f(png), route_f(route_json);
    write_geotiff(r, tif_f.temp_path());
    auto t2 = clock::now();
    log::info() << "wrote " << tif.string() << " in " << secs(t1, t2) << " s";
    write_overview_png(r, png_f.temp_path(), options.max_side);
    auto t3 = clock::now();
    log::info() << "wrote " << png.string() << " in " << secs(t2, t3) << " s";
    if (options.route_chain) write_route_geojson(chain, r.geo, route_f.temp_path());
    tif_f.commit();
    png_f.commit();
    if (options.route_chain) route_f.commit();

    j["input"] = input.string();
    j["geotiff"] = tif.string();
    j["overview"] = png.string();
    j["width"] = r.width();
    j["height"] = r.height();
    j["resolution_m"] = r.geo.resolution;
    j["crs"] = r.geo.crs;
    j["geotransform"] = r.geo.geotransform();
    nlohmann::json fr;
    for (int c = 0; c < kNumClasses; ++c) fr[class_name(c)] = r.class_fraction(c);
    j["class_fractions"] = fr;
    if (options.route_chain) {
      j["route"] = route_json.string();
      j["route_length_m"] = chain.length();
    }
    j["seconds"] = {{"read", secs(t0, t1)}, {"geotiff", secs(t1, t2)}, {"overview", secs(t2, t3)}};
  } catch (...) {
    if (!existed) fs::remove(out_dir, ec);  // only when empty: what we made and did not fill
    throw;
  }
  return j;
}

}  // namespace mapprior
