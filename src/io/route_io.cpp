#include "mapprior/io/route_io.h"

#include <cmath>
#include <memory>
#include <set>

#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <ogr_geometry.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/io/gdal_util.h"

namespace mapprior {

namespace {

using json = nlohmann::json;
const char* kWgs84 = "EPSG:4326";

struct RawRoute {
  Polyline pts;     // in the source CRS
  std::string crs;  // source CRS; empty = the raster's CRS coordinates
};

Vec2 position(const json& p, const std::string& name, std::size_t i) {
  if (!p.is_array() || p.size() < 2 || !p[0].is_number() || !p[1].is_number())
    throw InputError(name + ": LineString position " + std::to_string(i) +
                     " is not [x, y] numbers");
  return {p[0].get<double>(), p[1].get<double>()};
}

void collect_lines(const json& g, const std::string& name, std::vector<Polyline>& lines,
                   std::set<std::string>& others) {
  if (!g.is_object() || !g.contains("type") || !g["type"].is_string()) return;
  const std::string type = g["type"];
  auto coords = [&](const json& c, Polyline& out) {
    if (!c.is_array()) throw InputError(name + ": LineString coordinates are not an array");
    for (std::size_t i = 0; i < c.size(); ++i) out.push_back(position(c[i], name, i));
  };
  if (type == "FeatureCollection") {
    if (g.contains("features") && g["features"].is_array())
      for (const auto& f : g["features"]) collect_lines(f, name, lines, others);
  } else if (type == "Feature") {
    if (g.contains("geometry")) collect_lines(g["geometry"], name, lines, others);
  } else if (type == "GeometryCollection") {
    if (g.contains("geometries") && g["geometries"].is_array())
      for (const auto& f : g["geometries"]) collect_lines(f, name, lines, others);
  } else if (type == "LineString") {
    Polyline l;
    coords(g.value("coordinates", json::array()), l);
    lines.push_back(std::move(l));
  } else if (type == "MultiLineString") {
    Polyline l;  // parts joined in order: a route split at a map tile boundary
    for (const auto& part : g.value("coordinates", json::array())) coords(part, l);
    lines.push_back(std::move(l));
  } else {
    others.insert(type);
  }
}

// GeoJSON 2008 "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::25833"}}.
std::string declared_crs(const json& j) {
  if (!j.is_object() || !j.contains("crs") || !j["crs"].is_object()) return "";
  const json& c = j["crs"];
  if (c.contains("properties") && c["properties"].is_object()) {
    const json& p = c["properties"];
    if (p.contains("name") && p["name"].is_string()) return p["name"];
    if (p.contains("code")) return "EPSG:" + p["code"].dump();
  }
  return "";
}

RawRoute read_geojson(const fs::path& path) {
  const std::string name = path.string();
  json j;
  try {
    j = json::parse(read_file(path));
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e400
    throw InputError(name + ": not valid JSON (" + e.what() + ")");
  }
  std::vector<Polyline> lines;
  std::set<std::string> others;
  collect_lines(j, name, lines, others);
  if (lines.empty()) {
    std::string found;
    for (const auto& t : others) found += (found.empty() ? "" : ", ") + t;
    throw InputError(name + ": no LineString found" +
                     (found.empty() ? std::string() : " (found " + found + ")") +
                     "; a route is a GeoJSON LineString");
  }
  if (lines.size() > 1)
    log::warn() << name << ": " << lines.size() << " LineStrings; using the first";
  if (lines[0].size() < 2)
    throw InputError(name + ": LineString has " + std::to_string(lines[0].size()) +
                     " point" + (lines[0].size() == 1 ? "" : "s") + ", need at least 2");
  return {lines[0], declared_crs(j)};
}

// GPX and anything else OGR reads: the first line feature of any layer.
RawRoute read_ogr(const fs::path& path) {
  const std::string name = path.string();
  install_gdal_error_handler();
  gdal_clear_error();
  std::unique_ptr<GDALDataset> ds(
      GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  if (!ds) throw_gdal_error<InputError>(name + ": not a vector file GDAL can read (GPX, GeoJSON)");
  std::set<std::string> others;
  for (OGRLayer* layer : ds->GetLayers()) {
    layer->ResetReading();
    while (OGRFeature* f = layer->GetNextFeature()) {
      std::unique_ptr<OGRFeature> own(f);
      const OGRGeometry* g = f->GetGeometryRef();
      if (!g) continue;
      Polyline pts;
      auto add = [&](const OGRLineString* ls) {
        for (int i = 0; i < ls->getNumPoints(); ++i) pts.emplace_back(ls->getX(i), ls->getY(i));
      };
      OGRwkbGeometryType t = wkbFlatten(g->getGeometryType());
      if (t == wkbLineString) {
        add(g->toLineString());
      } else if (t == wkbMultiLineString) {
        for (const OGRLineString* part : *g->toMultiLineString()) add(part);
      } else {
        others.insert(OGRGeometryTypeToName(t));
        continue;
      }
      if (pts.size() < 2)
        throw InputError(name + ": line has " + std::to_string(pts.size()) +
                         " point(s), need at least 2");
      RawRoute r{pts, ""};
      if (const OGRSpatialReference* srs = layer->GetSpatialRef()) {
        char* wkt = nullptr;
        if (srs->exportToWkt(&wkt) == OGRERR_NONE && wkt) r.crs = wkt;
        CPLFree(wkt);
      }
      if (path.extension() == ".gpx") r.crs = kWgs84;
      return r;
    }
  }
  std::string found;
  for (const auto& t : others) found += (found.empty() ? "" : ", ") + t;
  throw InputError(name + ": no track, route or LineString found" +
                   (found.empty() ? std::string() : " (found " + found + ")") +
                   "; a route is one line");
}

std::unique_ptr<OGRCoordinateTransformation> transform(const std::string& from,
                                                       const std::string& to,
                                                       const std::string& name) {
  OGRSpatialReference a, b;
  if (a.SetFromUserInput(from.c_str(),
                         OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) != OGRERR_NONE)
    throw InputError(name + ": its CRS '" + from.substr(0, 80) +
                     "' cannot be parsed; give an EPSG code, urn:ogc:def:crs, WKT or a PROJ "
                     "string (file names and URLs are not read)");
  if (b.SetFromUserInput(to.c_str(), OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
      OGRERR_NONE)
    throw InputError(name + ": the map's CRS cannot be parsed");
  a.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // x = longitude
  b.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> t(OGRCreateCoordinateTransformation(&a, &b));
  if (!t) throw_gdal_error<InputError>(name + ": cannot transform its CRS into the map's CRS");
  return t;
}

bool looks_like_degrees(const Polyline& pts) {
  for (const auto& p : pts)
    if (std::abs(p.x()) > 180.0 || std::abs(p.y()) > 90.0) return false;
  return true;
}

// True when the map's own CRS coordinates cannot be mistaken for degrees.
bool map_is_metric_far_from_origin(const GeoReference& geo) {
  if (geo.crs.empty() || crs_is_geographic(geo.crs)) return false;
  Vec2 o(geo.origin_x + geo.crs_offset.x(), geo.origin_y + geo.crs_offset.y());
  return std::abs(o.x()) > 180.0 || std::abs(o.y()) > 90.0;
}

}  // namespace

Route read_route(const fs::path& path, const GeoReference& geo) {
  require_input_file(path, "route file");
  // A 10^4 km track every metre is ~300 MB of GeoJSON; beyond that it is not a route.
  constexpr std::uint64_t kMaxRouteBytes = 256ull << 20;
  require_input_size(path, kMaxRouteBytes, "route file");
  const std::string name = path.string();
  std::string ext = path.extension().string();
  for (auto& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  RawRoute raw = (ext == ".geojson" || ext == ".json") ? read_geojson(path) : read_ogr(path);
  if (raw.crs.empty() && (ext == ".geojson" || ext == ".json") && looks_like_degrees(raw.pts) &&
      map_is_metric_far_from_origin(geo)) {
    log::debug() << name << ": coordinates look like degrees; reading them as WGS 84 lon/lat";
    raw.crs = kWgs84;
  }
  Polyline local;
  if (!raw.crs.empty() && !(geo.crs.empty() ? false : same_crs(raw.crs, geo.crs))) {
    if (geo.crs.empty())
      throw InputError(name + ": the route is in a CRS (" + raw.crs.substr(0, 60) +
                       ") but the map has none; give the route in the map's local metres");
    install_gdal_error_handler();
    auto t = transform(raw.crs, geo.crs, name);
    for (const auto& p : raw.pts) {
      double x = p.x(), y = p.y();
      if (!t->Transform(1, &x, &y))
        throw InputError(name + ": point (" + std::to_string(p.x()) + ", " +
                         std::to_string(p.y()) + ") cannot be transformed into the map's CRS");
      local.emplace_back(x - geo.crs_offset.x(), y - geo.crs_offset.y());
    }
  } else {
    for (const auto& p : raw.pts) local.push_back(p - geo.crs_offset);
  }
  return Route(local, name);
}

void write_route_geojson(const Route& route, const GeoReference& geo, const fs::path& path) {
  json coords = json::array();
  std::unique_ptr<OGRCoordinateTransformation> t;
  if (!geo.crs.empty()) {
    install_gdal_error_handler();
    t = transform(geo.crs, kWgs84, path.string());
  }
  for (const auto& p : route.points()) {
    double x = p.x() + geo.crs_offset.x(), y = p.y() + geo.crs_offset.y();
    if (t && !t->Transform(1, &x, &y))
      throw OutputError(path.string() + ": a route point cannot be transformed to WGS 84");
    coords.push_back({x, y});
  }
  json feature = {{"type", "Feature"},
                  {"properties", {{"length_m", route.length()}}},
                  {"geometry", {{"type", "LineString"}, {"coordinates", coords}}}};
  json fc = {{"type", "FeatureCollection"}, {"features", json::array({feature})}};
  write_file_atomic(path, fc.dump(1) + "\n");
}

}  // namespace mapprior
