// nuScenes map-expansion JSON -> LayoutRaster. Schema (map expansion v1.x):
//   node:    {token, x, y}                       metres, x east, y north, map-local frame
//   polygon: {token, exterior_node_tokens, holes: [{node_tokens}]}
//   line:    {token, node_tokens}
//   drivable_area {polygon_tokens: [...]}; ped_crossing, walkway, stop_line, carpark_area
//   {polygon_token}; road_divider, lane_divider {line_token}.
// Rasterized as the devkit's get_map_mask does: cv::fillPoly for areas (holes cleared), and
// cv::polylines with thickness 2 for the line layers, both into the divider class.
#include "mapprior/core/atomic_file.h"
#include "mapprior/data/nuscenes_map.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "mapprior/core/error.h"
#include "mapprior/core/geometry.h"
#include "mapprior/core/log.h"

namespace mapprior {

namespace {

using nlohmann::json;

constexpr int kShift = 8;  // sub-pixel bits for OpenCV drawing

struct Reader {
  std::string file;  // for messages

  [[noreturn]] void fail(const std::string& what) const { throw InputError(file + ": " + what); }

  const json& table(const json& root, const char* name) const {
    auto it = root.find(name);
    if (it == root.end())
      fail(std::string("missing table '") + name +
           "'; a nuScenes map-expansion file has node, polygon and line tables "
           "(is this a map-expansion JSON such as boston-seaport.json?)");
    if (!it->is_array()) fail(std::string("table '") + name + "' is not a list");
    return *it;
  }
  static std::string where(const char* table, std::size_t i, const json& rec) {
    std::string w = std::string(table) + "[" + std::to_string(i) + "]";
    auto t = rec.find("token");
    if (t != rec.end() && t->is_string()) w += " (token " + t->get<std::string>() + ")";
    return w;
  }
  const json& field(const json& rec, const char* name, const std::string& where) const {
    if (!rec.is_object()) fail(where + " is not an object");
    auto it = rec.find(name);
    if (it == rec.end()) fail(where + " has no field '" + name + "'");
    return *it;
  }
  std::string str(const json& rec, const char* name, const std::string& where) const {
    const json& v = field(rec, name, where);
    if (!v.is_string()) fail(where + ": field '" + name + "' is not a string");
    return v.get<std::string>();
  }
  double num(const json& rec, const char* name, const std::string& where) const {
    const json& v = field(rec, name, where);
    if (!v.is_number()) fail(where + ": field '" + name + "' is not a number");
    double d = v.get<double>();
    if (!std::isfinite(d)) fail(where + ": field '" + name + "' is not finite");
    return d;
  }
  std::vector<std::string> strs(const json& rec, const char* name,
                                const std::string& where) const {
    const json& v = field(rec, name, where);
    if (!v.is_array()) fail(where + ": field '" + name + "' is not a list");
    std::vector<std::string> out;
    for (const json& s : v) {
      if (!s.is_string()) fail(where + ": field '" + name + "' holds a non-string token");
      out.push_back(s.get<std::string>());
    }
    return out;
  }
};

struct Index {
  std::unordered_map<std::string, Vec2> nodes;
  std::unordered_map<std::string, const json*> polygons, lines;
};

}  // namespace

LayoutRaster read_nuscenes_map(const fs::path& path, const MapReadOptions& options) {
  Reader rd{path.string()};
  std::error_code ec;
  if (!fs::exists(path, ec)) rd.fail("no such file; check the path");
  if (fs::is_directory(path, ec)) rd.fail("is a directory, expected a nuScenes map JSON file");
  if (!(options.resolution > 0)) rd.fail("resolution must be > 0 m per pixel");
  if (options.margin < 0) rd.fail("margin must be >= 0 m");
  // nlohmann's DOM takes about 10x the text: a 1 GB file needs ~10 GB.
  constexpr std::uint64_t kMaxNuScenesBytes = 1ull << 30;
  require_input_size(path, kMaxNuScenesBytes, "nuScenes map JSON");
  std::string text;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) rd.fail("cannot be opened for reading; check its permissions");
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    rd.fail("the file is empty; expected a nuScenes map-expansion JSON");
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e400
    rd.fail("not valid JSON (" + std::string(e.what()) + "); is the file complete?");
  }
  text.clear();
  if (!root.is_object()) rd.fail("the top level is not a JSON object");

  Index idx;
  {
    const json& nodes = rd.table(root, "node");
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const std::string w = Reader::where("node", i, nodes[i]);
      idx.nodes[rd.str(nodes[i], "token", w)] = Vec2(rd.num(nodes[i], "x", w),
                                                     rd.num(nodes[i], "y", w));
    }
    const json& polys = rd.table(root, "polygon");
    for (std::size_t i = 0; i < polys.size(); ++i)
      idx.polygons[rd.str(polys[i], "token", Reader::where("polygon", i, polys[i]))] = &polys[i];
    const json& lines = rd.table(root, "line");
    for (std::size_t i = 0; i < lines.size(); ++i)
      idx.lines[rd.str(lines[i], "token", Reader::where("line", i, lines[i]))] = &lines[i];
  }

  auto ring_of = [&](const std::vector<std::string>& tokens, const std::string& who) {
    Ring r;
    for (const std::string& t : tokens) {
      auto it = idx.nodes.find(t);
      if (it == idx.nodes.end()) rd.fail(who + ": node token '" + t + "' is not in table 'node'");
      r.push_back(it->second);
    }
    return r;
  };
  auto polygon_of = [&](const std::string& token, const std::string& who) {
    auto it = idx.polygons.find(token);
    if (it == idx.polygons.end())
      rd.fail(who + ": polygon token '" + token + "' is not in table 'polygon'");
    const json& p = *it->second;
    const std::string pw = "polygon " + token + " (used by " + who + ")";
    Polygon out;
    out.outer = dedupe(ring_of(rd.strs(p, "exterior_node_tokens", pw), pw));
    if (out.outer.size() < 3)
      rd.fail(pw + ": exterior has " + std::to_string(out.outer.size()) +
              " distinct nodes, need at least 3");
    auto holes = p.find("holes");
    if (holes != p.end()) {
      if (!holes->is_array()) rd.fail(pw + ": field 'holes' is not a list");
      for (const json& h : *holes) {
        Ring ring = dedupe(ring_of(rd.strs(h, "node_tokens", pw + " hole"), pw + " hole"));
        if (ring.size() >= 3) out.holes.push_back(std::move(ring));
      }
    }
    return out;
  };

  // Gather geometry per class.
  std::vector<Polygon> areas[kNumClasses];
  std::vector<Polyline> dividers;
  int layers_found = 0;
  std::string missing;  // layers absent from the file, warned about once
  struct AreaLayer {
    const char* name;
    LayoutClass cls;
    bool many;  // polygon_tokens (a list) instead of polygon_token
  };
  const AreaLayer area_layers[] = {{"drivable_area", LayoutClass::kDrivable, true},
                                   {"ped_crossing", LayoutClass::kPedCrossing, false},
                                   {"walkway", LayoutClass::kWalkway, false},
                                   {"stop_line", LayoutClass::kStopLine, false},
                                   {"carpark_area", LayoutClass::kCarpark, false}};
  for (const AreaLayer& layer : area_layers) {
    auto it = root.find(layer.name);
    if (it == root.end()) {
      missing += missing.empty() ? layer.name : std::string(", ") + layer.name;
      continue;
    }
    if (!it->is_array()) rd.fail(std::string("layer '") + layer.name + "' is not a list");
    ++layers_found;
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& rec = (*it)[i];
      const std::string w = Reader::where(layer.name, i, rec);
      std::vector<std::string> tokens =
          layer.many ? rd.strs(rec, "polygon_tokens", w)
                     : std::vector<std::string>{rd.str(rec, "polygon_token", w)};
      for (const std::string& t : tokens)
        areas[int(layer.cls)].push_back(polygon_of(t, w));
    }
  }
  for (const char* name : {"road_divider", "lane_divider"}) {
    auto it = root.find(name);
    if (it == root.end()) {
      missing += missing.empty() ? name : std::string(", ") + name;
      continue;
    }
    if (!it->is_array()) rd.fail(std::string("layer '") + name + "' is not a list");
    ++layers_found;
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& rec = (*it)[i];
      const std::string w = Reader::where(name, i, rec);
      const std::string token = rd.str(rec, "line_token", w);
      auto li = idx.lines.find(token);
      if (li == idx.lines.end()) rd.fail(w + ": line token '" + token + "' is not in table 'line'");
      const std::string lw = "line " + token + " (used by " + w + ")";
      Polyline line = dedupe(ring_of(rd.strs(*li->second, "node_tokens", lw), lw));
      if (line.size() >= 2) dividers.push_back(std::move(line));
    }
  }
  if (layers_found && !missing.empty())
    log::warn() << rd.file << ": no layer " << missing << "; those classes stay empty";
  if (!layers_found)
    rd.fail("none of the layers drivable_area, ped_crossing, walkway, stop_line, carpark_area, "
            "road_divider, lane_divider is present; nothing to rasterize");

  // Extent: every node used, plus the margin, snapped to whole pixels of the map frame.
  Box2 box;
  for (const auto& v : areas)
    for (const Polygon& p : v)
      for (const Vec2& q : p.outer) box.extend(q);
  for (const Polyline& l : dividers)
    for (const Vec2& q : l) box.extend(q);
  if (!box.valid()) rd.fail("the map layers hold no polygons or lines; nothing to rasterize");
  const double res = options.resolution;
  const double x0 = std::floor((box.min.x() - options.margin) / res) * res;
  const double y1 = std::ceil((box.max.y() + options.margin) / res) * res;
  const double w_px = std::ceil((box.max.x() + options.margin - x0) / res);
  const double h_px = std::ceil((y1 - (box.min.y() - options.margin)) / res);
  if (w_px * h_px * kNumClasses > 4e9)
    rd.fail("the map is " + std::to_string(w_px * res) + " x " + std::to_string(h_px * res) +
            " m, too large to rasterize at " + std::to_string(res) +
            " m/px; use a coarser resolution");
  const int width = std::max(1, static_cast<int>(w_px)),
            height = std::max(1, static_cast<int>(h_px));
  LayoutRaster out(width, height, GeoReference::local(x0, y1, res));  // crs empty: map frame

  const double scale = static_cast<double>(1 << kShift);
  // OpenCV pixel centres sit at integer coordinates; ours at +0.5 (corner-based).
  auto to_cv = [&](const Vec2& p, int dx, int dy) {
    Vec2 q = out.geo.world_to_pixel(p.x(), p.y());
    return cv::Point(static_cast<int>(std::lround((q.x() - 0.5 - dx) * scale)),
                     static_cast<int>(std::lround((q.y() - 0.5 - dy) * scale)));
  };
  for (int c = 0; c < kNumClasses; ++c) {
    if (areas[c].empty()) continue;
    cv::Mat plane(height, width, CV_8U, out.plane(c));
    for (const Polygon& poly : areas[c]) {
      // Draw each polygon in its own bounding box so its holes clear only itself.
      Box2 b = bounds(poly.outer);
      Vec2 lo = out.geo.world_to_pixel(b.min.x(), b.max.y()),
           hi = out.geo.world_to_pixel(b.max.x(), b.min.y());
      const int cx0 = std::max(0, static_cast<int>(std::floor(lo.x())) - 1),
                cy0 = std::max(0, static_cast<int>(std::floor(lo.y())) - 1);
      const int cx1 = std::min(width, static_cast<int>(std::ceil(hi.x())) + 1),
                cy1 = std::min(height, static_cast<int>(std::ceil(hi.y())) + 1);
      if (cx1 <= cx0 || cy1 <= cy0) continue;
      cv::Mat tmp = cv::Mat::zeros(cy1 - cy0, cx1 - cx0, CV_8U);
      std::vector<cv::Point> pts;
      for (const Vec2& p : poly.outer) pts.push_back(to_cv(p, cx0, cy0));
      cv::fillPoly(tmp, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255), cv::LINE_8,
                   kShift);
      for (const Ring& h : poly.holes) {
        pts.clear();
        for (const Vec2& p : h) pts.push_back(to_cv(p, cx0, cy0));
        cv::fillPoly(tmp, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(0), cv::LINE_8,
                     kShift);
      }
      cv::Mat roi = plane(cv::Rect(cx0, cy0, cx1 - cx0, cy1 - cy0));
      cv::bitwise_or(roi, tmp, roi);
    }
  }
  {
    cv::Mat plane(height, width, CV_8U, out.plane(static_cast<int>(LayoutClass::kDivider)));
    for (const Polyline& l : dividers) {
      std::vector<cv::Point> pts;
      for (const Vec2& p : l) pts.push_back(to_cv(p, 0, 0));
      cv::polylines(plane, std::vector<std::vector<cv::Point>>{pts}, false, cv::Scalar(255), 2,
                    cv::LINE_8, kShift);
    }
  }

  out.metadata["source"] = path.filename().string();
  out.metadata["source_format"] = "nuscenes_map";
  // nuScenes maps carry no CRS: coordinates are metres in the map's own frame, so crs stays empty.
  // canvas_edge is the map's [width, height] in metres from the frame origin; kept for reference.
  auto ver = root.find("version");
  if (ver != root.end() && ver->is_string()) out.metadata["nuscenes_version"] = ver->get<std::string>();
  auto canvas = root.find("canvas_edge");
  if (canvas != root.end() && canvas->is_array() && canvas->size() == 2 &&
      (*canvas)[0].is_number() && (*canvas)[1].is_number())
    out.metadata["nuscenes_canvas_edge"] =
        std::to_string((*canvas)[0].get<double>()) + "," + std::to_string((*canvas)[1].get<double>());
  std::size_t n_areas = 0;
  for (const auto& v : areas) n_areas += v.size();
  log::debug() << rd.file << ": " << n_areas << " polygons, " << dividers.size()
               << " divider lines -> " << width << " x " << height << " px";
  return out;
}

}  // namespace mapprior
