#include "mapprior/io/export.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <set>
#include <sstream>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/log.h"
#include "mapprior/io/png.h"
#include "mapprior/io/route_io.h"

#if __has_include("mapprior/io/vector.h")
#include "mapprior/io/vector.h"
#define MAPPRIOR_HAVE_VECTOR 1
#else
#define MAPPRIOR_HAVE_VECTOR 0
#endif

namespace mapprior {

namespace {

std::string canonical_format(const std::string& f) {
  std::string s = f;
  for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (s == "tif" || s == "tiff" || s == "gtiff") return "geotiff";
  if (s == "glb") return "gltf";
  if (s == "strips") return "png";
  return s;
}

std::string format_list() {
  std::string s;
  for (const auto& f : export_formats()) s += (s.empty() ? "" : ", ") + f;
  return s;
}

std::uintmax_t tree_bytes(const fs::path& p) {
  std::error_code ec;
  if (fs::is_regular_file(p, ec)) return fs::file_size(p, ec);
  std::uintmax_t n = 0;
  if (fs::is_directory(p, ec))
    for (const auto& e : fs::recursive_directory_iterator(p, ec))
      if (e.is_regular_file(ec)) n += e.file_size(ec);
  return n;
}

std::string random_tag() {
  std::random_device rd;
  std::ostringstream s;
  s << std::hex << rd() << rd();
  return s.str();
}

void check_route_on_map(const MapSource& map, const Route& route, const std::string& name,
                        double min_inside) {
  const double f = route_on_class_fraction(map, route, -1, 1.0);
  if (f < min_inside) {
    Box2 b = route.bounds();
    const Vec2 nw = map.geo().pixel_to_world(0, 0);
    const Vec2 se = map.geo().pixel_to_world(map.width(), map.height());
    std::ostringstream m;
    m.precision(1);
    m << std::fixed << name << ": " << (f == 0 ? "the route lies outside the map" : "only ")
      << (f == 0 ? "" : std::to_string(static_cast<int>(f * 100)) + "% of the route lies on the map")
      << " (route x " << b.min.x() << ".." << b.max.x() << ", y " << b.min.y() << ".."
      << b.max.y() << " m; map x " << nw.x() << ".." << se.x() << ", y " << se.y() << ".."
      << nw.y() << " m in the map's local frame); check that the route is in the map's CRS or "
      << "in lon/lat";
    throw InputError(m.str());
  }
}

// Formats that need the whole map in memory (tiles without a route, vector outlines) read a
// map on disk whole, up to read_geotiff's limit.
const LayoutRaster& whole_map(const MapSource& map, LayoutRaster& storage, const std::string& what) {
  if (const LayoutRaster* r = map.in_memory()) return *r;
  if (static_cast<double>(map.width()) * map.height() > 4e8)
    throw InputError(what + " needs the whole map in memory, and this one (" +
                     std::to_string(map.width()) + " x " + std::to_string(map.height()) +
                     " px) is over 4e8 px; export geotiff, png, gif or gltf, or crop it first");
  storage = map.window(0, 0, map.width(), map.height());
  storage.metadata = map.metadata();
  return storage;
}

}  // namespace

const std::vector<std::string>& export_formats() {
  static const std::vector<std::string> f = {"geotiff", "png", "gif", "gltf", "gpkg", "geojson"};
  return f;
}

void ExportOptions::check() const {
  if (formats.empty())
    throw InputError("--formats is empty; give one or more of " + format_list());
  for (const auto& raw : formats) {
    const std::string f = canonical_format(raw);
    if (std::find(export_formats().begin(), export_formats().end(), f) == export_formats().end())
      throw InputError("unknown export format '" + raw + "'; use " + format_list());
    if ((f == "gpkg" || f == "geojson") && !MAPPRIOR_HAVE_VECTOR)
      throw InputError("export format '" + raw +
                       "' is not built into this mapprior (the vector writer is missing); "
                       "use geotiff, png, gif or gltf");
  }
  if (stem.empty() || stem.find('/') != std::string::npos)
    throw InputError("export file stem '" + stem + "' must be a plain file name");
  if (overview_max_side < 16) throw InputError("overview size must be at least 16 px");
  geotiff.check();
  strips.check();
  gif.check();
  gltf.check();
}

nlohmann::json ExportReport::to_json() const {
  nlohmann::json j;
  j["files"] = nlohmann::json::array();
  for (const auto& f : files)
    j["files"].push_back({{"format", f.format}, {"path", f.path.string()}, {"bytes", f.bytes}});
  j["timings"] = nlohmann::json::array();
  for (const auto& t : timings)
    j["timings"].push_back(
        {{"format", t.format}, {"seconds", t.seconds}, {"bytes", t.bytes}, {"files", t.files}});
  j["gltf_triangles"] = gltf_triangles;
  j["gif_frames"] = gif_frames;
  j["route_length_m"] = route_length_m;
  return j;
}

std::uint64_t estimate_export_bytes(double mapped_px, bool with_route,
                                    const ExportOptions& options) {
  // Per mapped pixel, about twice what the 30 km benchmark strip measured (docs/benchmarks.md:
  // GeoTIFF 0.93 MB, PNGs 0.93 MB, glTF 14.2 MB for 11.5 Mpx mapped): a noisier map compresses
  // worse.
  std::set<std::string> want;
  for (const auto& f : options.formats) want.insert(canonical_format(f));
  double bytes = 1 << 20;  // route.geojson, run.json, file system slack
  if (want.count("geotiff")) bytes += 0.2 * mapped_px;
  if (want.count("png")) bytes += 0.2 * mapped_px;
  if (want.count("gltf")) bytes += 2.5 * mapped_px;
  if (want.count("gpkg")) bytes += 2.5 * mapped_px;
  if (want.count("geojson")) bytes += 5.0 * mapped_px;
  if (want.count("gif") && with_route)
    bytes += static_cast<double>(options.gif.max_frames) * options.gif.frame_size *
             options.gif.frame_size;  // one byte per pixel before LZW
  return static_cast<std::uint64_t>(std::min(bytes, 1.8e19));
}

ExportReport export_map(const LayoutRaster& map, const Route* route, const fs::path& out_dir,
                        const ExportOptions& options) {
  return export_map(RasterSource(map), route, out_dir, options);
}

ExportReport export_map(const MapSource& map, const Route* route, const fs::path& out_dir,
                        const ExportOptions& options) {
  options.check();
  if (map.width() == 0 || map.height() == 0)
    throw InputError("the map is empty (" + std::to_string(map.width()) + " x " +
                     std::to_string(map.height()) + " px); nothing to export");
  if (!map_has_content(map))
    throw InputError("the map is empty: no mapped pixel has any class set (" +
                     std::to_string(map.width()) + " x " + std::to_string(map.height()) +
                     " px); nothing to export - render or generate a map first");
  std::set<std::string> want;
  for (const auto& f : options.formats) want.insert(canonical_format(f));
  if (want.count("gif") && !route)
    throw InputError("--formats gif needs a route: give --route ROUTE.geojson");
  if (route) check_route_on_map(map, *route, "route", options.min_route_inside);

  const bool existed = fs::exists(out_dir);
  ensure_writable_dir(out_dir);
  // A first Ctrl-C stops between formats and removes the staging directory (a second one exits
  // at once and leaves it, hidden, behind).
  InterruptGuard guard;
  auto stop_if_interrupted = [&] {
    if (interrupted())
      throw Interrupted("export interrupted; nothing was written to " + out_dir.string());
  };
  if (const int n = remove_stale_temporaries(out_dir))
    log::info() << out_dir.string() << ": removed " << n << " temporaries of an earlier killed run";
  const fs::path staging =
      out_dir / (".mapprior-export-" + std::to_string(::getpid()) + "-" + random_tag());
  ExportReport rep;
  try {
    fs::create_directory(staging);
    std::vector<std::pair<std::string, fs::path>> made;  // format, path relative to staging
    for (const auto& f : export_formats()) {
      if (!want.count(f)) continue;
      stop_if_interrupted();
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<fs::path> rel;
      if (f == "geotiff") {
        write_geotiff(map, staging / (options.stem + ".tif"), options.geotiff);
        if (options.geotiff.separate) {
          for (const auto& p : separate_geotiff_paths(staging / (options.stem + ".tif")))
            rel.push_back(p.filename());
        } else {
          rel.push_back(options.stem + ".tif");
        }
      } else if (f == "png") {
        write_overview_png(map, staging / "overview.png", options.overview_max_side);
        rel.push_back("overview.png");
        if (route) {
          write_route_strips(map, *route, staging / "strips", options.strips);
          rel.push_back("strips");
        } else {
          LayoutRaster storage;
          write_tiles(whole_map(map, storage, "PNG tiles (a map without a route)"),
                      staging / "tiles", options.strips);
          rel.push_back("tiles");
        }
      } else if (f == "gif") {
        GifStats s = write_flythrough_gif(map, *route, staging / "flythrough.gif", options.gif);
        rep.gif_frames = s.frames;
        rel.push_back("flythrough.gif");
      } else if (f == "gltf") {
        GltfStats s = write_glb(map, staging / (options.stem + ".glb"), options.gltf);
        rep.gltf_triangles = s.triangles;
        rel.push_back(options.stem + ".glb");
      } else if (f == "gpkg" || f == "geojson") {
#if MAPPRIOR_HAVE_VECTOR
        const fs::path p = staging / (options.stem + "." + f);
        VectorOptions vo;
        LayoutRaster storage;
        write_vector(whole_map(map, storage, "--formats " + f), p, vo);
        rel.push_back(p.filename());
#endif
      }
      ExportTiming t;
      t.format = f;
      t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      for (const auto& r : rel) {
        t.bytes += tree_bytes(staging / r);
        ++t.files;
        made.emplace_back(f, r);
      }
      rep.timings.push_back(t);
      log::info() << "export " << f << ": " << t.files << " output(s), " << t.bytes / 1024
                  << " KiB in " << t.seconds << " s";
    }
    if (route) {
      write_route_geojson(*route, map.geo(), staging / "route.geojson");
      made.emplace_back("route", "route.geojson");
      rep.route_length_m = route->length();
    }

    stop_if_interrupted();
    // Move everything in; an old output of the same name is kept aside until all moves worked.
    std::vector<std::pair<fs::path, fs::path>> moved, backups;  // (target, from/backup)
    try {
      for (const auto& [fmt, r] : made) {
        const fs::path target = out_dir / r;
        if (fs::exists(target)) {
          const fs::path bak = staging / (".old-" + r.filename().string());
          fs::rename(target, bak);
          backups.emplace_back(target, bak);
        }
        fs::rename(staging / r, target);
        moved.emplace_back(target, staging / r);
      }
    } catch (const fs::filesystem_error& e) {
      std::error_code ec;
      for (const auto& [target, from] : moved) fs::rename(target, from, ec);
      for (const auto& [target, bak] : backups) fs::rename(bak, target, ec);
      throw OutputError(out_dir.string() + ": cannot move the finished outputs into place (" +
                        e.code().message() + ")");
    }
    for (const auto& [fmt, r] : made) {
      ExportedFile ef;
      ef.format = fmt;
      ef.path = out_dir / r;
      ef.bytes = tree_bytes(ef.path);
      rep.files.push_back(ef);
    }
    std::error_code ec;
    fs::remove_all(staging, ec);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(staging, ec);
    if (!existed) fs::remove(out_dir, ec);  // only succeeds when empty
    throw;
  }
  return rep;
}

ExportReport export_files(const fs::path& map_path, const fs::path& route_path,
                          const fs::path& out_dir, const ExportOptions& options) {
  options.check();  // before reading: a bad option fails fast
  if (same_file(out_dir / (options.stem + ".tif"), map_path))
    throw InputError(map_path.string() + ": the export would overwrite its input; choose another "
                     "--out directory");
  LayoutRaster map = read_geotiff(map_path);
  if (map.empty() || !map_has_content(RasterSource(map)))
    throw InputError(map_path.string() +
                     ": the map is empty: no mapped pixel has any class set; nothing to export "
                     "- render or generate a map first");
  if (route_path.empty()) return export_map(map, nullptr, out_dir, options);
  Route route = read_route(route_path, map.geo);
  check_route_on_map(RasterSource(map), route, route_path.string(), options.min_route_inside);
  if (!map.metadata.count("route")) map.metadata["route"] = route_path.filename().string();
  return export_map(map, &route, out_dir, options);
}

}  // namespace mapprior
