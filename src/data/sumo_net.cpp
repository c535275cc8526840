#include "mapprior/core/atomic_file.h"
#include "mapprior/data/sumo_net.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include <opencv2/imgproc.hpp>
#include <pugixml.hpp>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/data/netconvert.h"

namespace mapprior {

namespace {

// Vehicle classes, old (pre-1.0) and new spellings. Anything not listed as motor or rail
// (pedestrian, bicycle, ship, custom ...) is neither.
const std::set<std::string>& motor_classes() {
  static const std::set<std::string> s = {
      "private", "emergency", "authority", "army", "vip", "passenger", "hov", "taxi", "bus",
      "coach", "delivery", "truck", "trailer", "motorcycle", "moped", "evehicle",
      // old names
      "public_transport", "public_emergency", "public_authority", "public_army", "transport"};
  return s;
}
const std::set<std::string>& rail_classes() {
  static const std::set<std::string> s = {"tram",      "rail_urban", "rail",     "rail_electric",
                                          "rail_fast", "lightrail",  "cityrail", "rail_slow",
                                          "subway",    "cable_car"};
  return s;
}
const std::set<std::string>& other_classes() {
  static const std::set<std::string> s = {"ignoring", "pedestrian", "bicycle",  "ship",
                                          "custom1",  "custom2",    "container", "aircraft",
                                          "wheelchair", "scooter",  "drone"};
  return s;
}

std::vector<std::string> split_ws(const char* s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

// Which classes a lane allows: allow and disallow are exclusive; neither means all.
void classify_lane(const pugi::xml_node& lane, SumoLane* out) {
  std::set<std::string> allowed;
  auto add_all = [&] {
    for (const auto* s : {&motor_classes(), &rail_classes(), &other_classes()})
      allowed.insert(s->begin(), s->end());
  };
  pugi::xml_attribute allow = lane.attribute("allow"), disallow = lane.attribute("disallow");
  if (allow) {
    for (const auto& t : split_ws(allow.value())) {
      if (t == "all")
        add_all();
      else
        allowed.insert(t);
    }
  } else {
    add_all();
    if (disallow)
      for (const auto& t : split_ws(disallow.value())) {
        if (t == "all")
          allowed.clear();
        else
          allowed.erase(t);
      }
  }
  out->motor = out->pedestrian = out->rail = false;
  for (const auto& c : allowed) {
    if (motor_classes().count(c)) out->motor = true;
    if (rail_classes().count(c)) out->rail = true;
    if (c == "pedestrian") out->pedestrian = true;
  }
}

// "x,y[,z] x,y[,z] ..." -> points (z dropped). Returns false on a malformed number.
bool parse_shape(const char* s, Polyline* out) {
  out->clear();
  const char* p = s;
  while (*p) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
    if (!*p) break;
    char* end = nullptr;
    double x = std::strtod(p, &end);
    if (end == p || *end != ',') return false;
    p = end + 1;
    double y = std::strtod(p, &end);
    if (end == p) return false;
    p = end;
    if (*p == ',') {  // z
      ++p;
      std::strtod(p, &end);
      if (end == p) return false;
      p = end;
    }
    if (!std::isfinite(x) || !std::isfinite(y)) return false;
    out->emplace_back(x, y);
  }
  return true;
}

double point_segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  Vec2 d = b - a;
  double l2 = d.squaredNorm();
  double t = l2 > 0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (a + d * t - p).norm();
}

double point_polyline_distance(const Vec2& p, const Polyline& line) {
  double best = 1e300;
  for (std::size_t i = 1; i < line.size(); ++i)
    best = std::min(best, point_segment_distance(p, line[i - 1], line[i]));
  return best;
}

int major_version(const std::string& v) { return v.empty() ? 1 : std::atoi(v.c_str()); }

// Pre-1.0 nets space lanes without a width attribute 3.3 m apart: the median distance between
// adjacent lane centre lines of multi-lane edges.
double estimate_lane_spacing(const std::vector<SumoEdge>& edges, double fallback) {
  std::vector<double> d;
  for (const auto& e : edges) {
    if (e.function != SumoEdgeFunction::kNormal) continue;
    for (std::size_t i = 1; i < e.lanes.size(); ++i) {
      const SumoLane &a = e.lanes[i - 1], &b = e.lanes[i];
      if (a.has_width || b.has_width || a.shape.size() < 2 || b.shape.size() < 2) continue;
      Vec2 mid, tan;
      point_at(a.shape, polyline_length(a.shape) / 2, &mid, &tan);
      d.push_back(point_polyline_distance(mid, b.shape));
    }
  }
  if (d.empty()) return fallback;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  double m = d[d.size() / 2];
  return (m >= 2.0 && m <= 5.0) ? m : fallback;
}

std::string junction_of_internal(const std::string& edge_id) {
  // ":J_w0" -> "J"; junction ids may themselves contain underscores.
  std::size_t us = edge_id.rfind('_');
  if (edge_id.empty() || edge_id[0] != ':' || us == std::string::npos || us < 1) return {};
  return edge_id.substr(1, us - 1);
}

// Whole metres for a message; sizes past 1e15 m (corrupt coordinates, or inf) as printed by
// ostream, because the cast to an integer would be undefined there.
std::string metres_str(double m) {
  std::ostringstream s;
  if (std::abs(m) < 1e15)
    s << static_cast<long long>(m);
  else
    s << m;
  return s.str();
}

bool is_traffic_light(const std::string& type) {
  return type.rfind("traffic_light", 0) == 0;  // traffic_light, _right_on_red, _unregulated
}

// ---- rasterization ------------------------------------------------------------------------

constexpr int kShift = 8;  // fixed-point bits for sub-pixel vertex positions
constexpr double kScale = 1 << kShift;

struct Frame {
  double ox, oy, res;
  int width, height;
  // cv pixel centres are integers: continuous corner-based coordinates minus 0.5.
  cv::Point to_cv(const Vec2& p) const {
    double c = (p.x() - ox) / res - 0.5, r = (oy - p.y()) / res - 0.5;
    return {static_cast<int>(std::lround(c * kScale)), static_cast<int>(std::lround(r * kScale))};
  }
  bool sample(const cv::Mat& m, const Vec2& p) const {
    int c = static_cast<int>(std::floor((p.x() - ox) / res));
    int r = static_cast<int>(std::floor((oy - p.y()) / res));
    return c >= 0 && r >= 0 && c < width && r < height && m.at<std::uint8_t>(r, c) != 0;
  }
};

// A layer: convex pieces (lane quads, wedges) and general polygons.
struct Layer {
  std::vector<Ring> convex;
  std::vector<Ring> general;
  void add_buffer(const Polyline& line, double half_width) {
    for (auto& p : buffer_polyline(line, half_width)) convex.push_back(std::move(p.outer));
  }
  void extend(Box2* b) const {
    for (const auto* v : {&convex, &general})
      for (const auto& r : *v)
        for (const auto& p : r) b->extend(p);
  }
};

// Fills the pixels whose centre lies inside the ring (even-odd rule; a centre on a left edge is
// in, on a right edge out), so polygons sharing an edge neither overlap nor leave a gap.
// cv::fillPoly also paints every pixel its outline touches, which widens a 3.2 m lane by ~0.6 m.
void fill_ring(const Ring& ring, const Frame& f, cv::Mat* m, std::vector<double>* xs) {
  const std::size_t n = ring.size();
  if (n < 3) return;
  thread_local std::vector<Vec2> px;
  px.clear();
  double ymin = 1e300, ymax = -1e300;
  for (const auto& p : ring) {
    px.emplace_back((p.x() - f.ox) / f.res, (f.oy - p.y()) / f.res);
    ymin = std::min(ymin, px.back().y());
    ymax = std::max(ymax, px.back().y());
  }
  int r0 = std::max(0, static_cast<int>(std::ceil(ymin - 0.5)));
  int r1 = std::min(f.height - 1, static_cast<int>(std::floor(ymax - 0.5)));
  for (int row = r0; row <= r1; ++row) {
    const double yc = row + 0.5;
    xs->clear();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const Vec2 &a = px[i], &b = px[j];
      if ((a.y() <= yc) != (b.y() <= yc))
        xs->push_back(a.x() + (yc - a.y()) * (b.x() - a.x()) / (b.y() - a.y()));
    }
    std::sort(xs->begin(), xs->end());
    std::uint8_t* line = m->ptr<std::uint8_t>(row);
    for (std::size_t k = 0; k + 1 < xs->size(); k += 2) {
      int c0 = std::max(0, static_cast<int>(std::ceil((*xs)[k] - 0.5)));
      int c1 = std::min(f.width, static_cast<int>(std::ceil((*xs)[k + 1] - 0.5)));
      if (c1 > c0) std::memset(line + c0, 255, static_cast<std::size_t>(c1 - c0));
    }
  }
}

void fill(const Layer& layer, const Frame& f, cv::Mat* m) {
  std::vector<double> xs;
  for (const auto* v : {&layer.convex, &layer.general})
    for (const auto& r : *v) fill_ring(r, f, m, &xs);
}

void draw_line(const Polyline& line, const Frame& f, cv::Mat* m, int thickness) {
  if (line.size() < 2) return;
  std::vector<cv::Point> pts;
  for (const auto& p : line) pts.push_back(f.to_cv(p));
  cv::polylines(*m, pts, false, cv::Scalar(255), thickness, cv::LINE_8, kShift);
}

// The parts of a left lane boundary that have drivable lane area `probe` metres beyond them.
std::vector<Polyline> centre_line_runs(const Polyline& boundary, const cv::Mat& edge_lanes,
                                       const Frame& f, double probe) {
  std::vector<Polyline> runs;
  Polyline cur;
  double step = f.res;
  for (std::size_t i = 1; i < boundary.size(); ++i) {
    Vec2 a = boundary[i - 1], b = boundary[i];
    double len = (b - a).norm();
    if (len <= 1e-9) continue;
    Vec2 d = (b - a) / len, n(-d.y(), d.x());
    int steps = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int k = (i == 1 ? 0 : 1); k <= steps; ++k) {
      Vec2 p = a + d * (len * k / steps);
      if (f.sample(edge_lanes, p + n * probe)) {
        cur.push_back(p);
      } else {
        if (cur.size() >= 2) runs.push_back(cur);
        cur.clear();
      }
    }
  }
  if (cur.size() >= 2) runs.push_back(cur);
  return runs;
}

cv::Mat plane_mat(LayoutRaster& r, LayoutClass c) {
  return cv::Mat(r.height(), r.width(), CV_8UC1, r.plane(static_cast<int>(c)));
}

}  // namespace

std::size_t SumoNet::lane_count() const {
  std::size_t n = 0;
  for (const auto& e : edges) n += e.lanes.size();
  return n;
}

bool sumo_is_motor_class(const std::string& vclass) { return motor_classes().count(vclass) > 0; }

SumoNet parse_sumo_net(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw InputError(path.string() + ": no such file; check the path");
  if (!fs::is_regular_file(path, ec))
    throw InputError(path.string() + ": not a regular file; pass a SUMO .net.xml file");
  // pugixml holds the whole text and its DOM in memory: about 3x the file.
  constexpr std::uint64_t kMaxNetBytes = 2ull << 30;
  require_input_size(path, kMaxNetBytes, "SUMO net");
  pugi::xml_document doc;
  pugi::xml_parse_result res = doc.load_file(path.c_str(), pugi::parse_default, pugi::encoding_utf8);
  if (!res)
    throw InputError(path.string() + ": malformed XML at byte " + std::to_string(res.offset) +
                     " (" + res.description() + "); is the file truncated or not a SUMO net?");
  pugi::xml_node root = doc.child("net");
  if (!root)
    throw InputError(path.string() + ": no <net> root element; this is not a SUMO .net.xml file");

  SumoNet net;
  net.path = path;
  net.version = root.attribute("version").as_string();
  if (pugi::xml_node loc = root.child("location")) {
    std::string proj = loc.attribute("projParameter").as_string("!");
    if (proj != "!") net.crs = proj;
    Polyline off;
    if (parse_shape(loc.attribute("netOffset").as_string("0,0"), &off) && off.size() == 1)
      net.crs_offset = -off[0];
  }

  for (pugi::xml_node e : root.children("edge")) {
    SumoEdge edge;
    edge.id = e.attribute("id").as_string();
    std::string fn = e.attribute("function").as_string("normal");
    edge.function = fn == "normal"        ? SumoEdgeFunction::kNormal
                    : fn == "internal"    ? SumoEdgeFunction::kInternal
                    : fn == "crossing"    ? SumoEdgeFunction::kCrossing
                    : fn == "walkingarea" ? SumoEdgeFunction::kWalkingArea
                                          : SumoEdgeFunction::kOther;
    edge.from = e.attribute("from").as_string();
    edge.to = e.attribute("to").as_string();
    for (pugi::xml_node l : e.children("lane")) {
      SumoLane lane;
      lane.id = l.attribute("id").as_string();
      lane.index = l.attribute("index").as_int(static_cast<int>(edge.lanes.size()));
      if (!parse_shape(l.attribute("shape").as_string(), &lane.shape))
        throw InputError(path.string() + ": lane '" + lane.id +
                         "' has a malformed shape (expected \"x,y x,y ...\")");
      lane.shape = dedupe(lane.shape);
      if (pugi::xml_attribute w = l.attribute("width")) {
        lane.width = w.as_double();
        lane.has_width = lane.width > 0;
      }
      classify_lane(l, &lane);
      edge.lanes.push_back(std::move(lane));
    }
    std::sort(edge.lanes.begin(), edge.lanes.end(),
              [](const SumoLane& a, const SumoLane& b) { return a.index < b.index; });
    net.edges.push_back(std::move(edge));
  }
  for (pugi::xml_node j : root.children("junction")) {
    SumoJunction junction;
    junction.id = j.attribute("id").as_string();
    junction.type = j.attribute("type").as_string();
    if (!parse_shape(j.attribute("shape").as_string(), &junction.shape))
      throw InputError(path.string() + ": junction '" + junction.id + "' has a malformed shape");
    net.junctions.push_back(std::move(junction));
  }
  for (pugi::xml_node c : root.children("connection")) {
    SumoConnection con;
    con.from = c.attribute("from").as_string();
    con.from_lane = c.attribute("fromLane").as_int();
    std::string st = c.attribute("state").as_string();
    con.state = st.size() == 1 ? st[0] : 0;
    net.connections.push_back(std::move(con));
  }
  if (net.lane_count() == 0)
    throw InputError(path.string() + ": the net has no lanes (no <edge><lane .../></edge>); " +
                     "nothing to rasterize");

  net.default_lane_width = major_version(net.version) < 1
                               ? estimate_lane_spacing(net.edges, 3.2)
                               : 3.2;
  for (auto& e : net.edges)
    for (auto& l : e.lanes)
      if (!l.has_width)
        l.width = e.function == SumoEdgeFunction::kCrossing ? 4.0 : net.default_lane_width;
  log::debug() << path.string() << ": SUMO net version " << net.version << ", "
               << net.edges.size() << " edges, " << net.lane_count() << " lanes, "
               << net.junctions.size() << " junctions, default lane width "
               << net.default_lane_width << " m";
  return net;
}

LayoutRaster rasterize_sumo_net(const SumoNet& net, const MapReadOptions& options) {
  if (!(options.resolution > 0) || !(options.margin >= 0))
    throw InputError("map options: resolution must be > 0 and margin >= 0 (got " +
                     std::to_string(options.resolution) + ", " + std::to_string(options.margin) +
                     ")");
  const std::string name = net.path.string();

  std::unordered_map<std::string, const SumoJunction*> junctions;
  for (const auto& j : net.junctions) junctions[j.id] = &j;

  // Junctions touching an edge with a motor-vehicle lane; the rest are footway or rail nodes.
  // Junctions touching only footways are path nodes: walkway, so paths have no gaps.
  std::unordered_set<std::string> vehicle_junctions, foot_junctions;
  for (const auto& e : net.edges) {
    if (e.function != SumoEdgeFunction::kNormal) continue;
    bool motor = std::any_of(e.lanes.begin(), e.lanes.end(), [](const auto& l) { return l.motor; });
    bool foot = std::any_of(e.lanes.begin(), e.lanes.end(),
                            [](const auto& l) { return l.pedestrian && !l.motor && !l.rail; });
    if (motor) {
      vehicle_junctions.insert(e.from);
      vehicle_junctions.insert(e.to);
    } else if (foot) {
      foot_junctions.insert(e.from);
      foot_junctions.insert(e.to);
    }
  }

  // Lanes (edge id, index) that must yield or stop: link states m (minor), s (stop), w (all-way).
  std::set<std::pair<std::string, int>> yielding;
  for (const auto& c : net.connections)
    if (c.state == 'm' || c.state == 's' || c.state == 'w') yielding.insert({c.from, c.from_lane});

  Layer lanes, edge_lanes, junction_area, walk, crossing, stop;
  std::vector<Polyline> dividers, leftmost;  // leftmost: kept only with drivable beyond

  for (const auto& e : net.edges) {
    switch (e.function) {
      case SumoEdgeFunction::kNormal: {
        int top = -1;  // highest vehicle lane index
        for (std::size_t i = 0; i < e.lanes.size(); ++i)
          if (e.lanes[i].motor) top = static_cast<int>(i);
        auto jt = junctions.find(e.to);
        bool signal = jt != junctions.end() && is_traffic_light(jt->second->type);
        for (std::size_t i = 0; i < e.lanes.size(); ++i) {
          const SumoLane& l = e.lanes[i];
          if (l.shape.size() < 2) continue;
          if (l.motor) {
            lanes.add_buffer(l.shape, l.width / 2);
            edge_lanes.add_buffer(l.shape, l.width / 2);
            Polyline left = offset_polyline(l.shape, l.width / 2);
            (static_cast<int>(i) == top ? leftmost : dividers).push_back(std::move(left));
            if (signal || yielding.count({e.id, l.index}))
              stop.add_buffer(tail(l.shape, 2.0), l.width / 2);
          } else if (l.pedestrian && !l.rail) {
            walk.add_buffer(l.shape, l.width / 2);
          }
        }
        break;
      }
      case SumoEdgeFunction::kInternal:
        for (const auto& l : e.lanes)
          if (l.motor && l.shape.size() >= 2) lanes.add_buffer(l.shape, l.width / 2);
        break;
      case SumoEdgeFunction::kCrossing:
        for (const auto& l : e.lanes)
          if (l.shape.size() >= 2) crossing.add_buffer(l.shape, l.width / 2);
        break;
      case SumoEdgeFunction::kWalkingArea:
        for (const auto& l : e.lanes) {
          if (l.shape.size() < 3) continue;
          // Shared space: a walkingarea covering most of its junction is not a sidewalk.
          auto jt = junctions.find(junction_of_internal(e.id));
          if (jt != junctions.end() && jt->second->shape.size() >= 3) {
            double ja = std::abs(ring_area(jt->second->shape));
            if (ja > 0 && std::abs(ring_area(l.shape)) > 0.7 * ja) continue;
          }
          walk.general.push_back(l.shape);
        }
        break;
      case SumoEdgeFunction::kOther:
        break;
    }
  }
  for (const auto& j : net.junctions) {
    if (j.type == "internal" || j.shape.size() < 3) continue;
    if (vehicle_junctions.count(j.id))
      junction_area.general.push_back(j.shape);
    else if (foot_junctions.count(j.id))
      walk.general.push_back(j.shape);
  }

  // Extent: what was drawn (rail lines and footway-only junctions stretch convBoundary).
  Box2 box;
  for (const Layer* l : {&lanes, &junction_area, &walk, &crossing}) l->extend(&box);
  if (!box.valid())
    throw InputError(name + ": no drivable or walkable lanes to rasterize (only rail, bicycle "
                            "or empty lanes?)");
  const double res = options.resolution;
  double ox = std::floor((box.min.x() - options.margin) / res) * res;
  double oy = std::ceil((box.max.y() + options.margin) / res) * res;
  double w = std::ceil((box.max.x() + options.margin - ox) / res);
  double h = std::ceil((oy - (box.min.y() - options.margin)) / res);
  constexpr double kMaxPixels = 4e8;  // ~10 km x 10 km at 0.5 m/px, 2.4 GB of planes
  if (!(w * h <= kMaxPixels))  // NaN too (inf x 0): the int casts below need a finite size
    throw InputError(name + ": the map is " + metres_str(w * res) + " m x " +
                     metres_str(h * res) + " m, too large at " +
                     std::to_string(res) + " m/px; use a coarser --resolution or crop the net");
  Frame f{ox, oy, res, static_cast<int>(w), static_cast<int>(h)};

  GeoReference geo = GeoReference::local(ox, oy, res);
  geo.crs = net.crs;
  geo.crs_offset = net.crs_offset;
  LayoutRaster out(f.width, f.height, geo);
  out.metadata["source"] = net.path.filename().string();
  out.metadata["source_format"] = "sumo_net";
  out.metadata["sumo_version"] = net.version;

  cv::Mat m_lanes = cv::Mat::zeros(f.height, f.width, CV_8UC1);
  cv::Mat m_edge = cv::Mat::zeros(f.height, f.width, CV_8UC1);
  cv::Mat m_junction = cv::Mat::zeros(f.height, f.width, CV_8UC1);
  cv::Mat m_walk = cv::Mat::zeros(f.height, f.width, CV_8UC1);
  fill(lanes, f, &m_lanes);
  fill(edge_lanes, f, &m_edge);
  fill(junction_area, f, &m_junction);
  fill(walk, f, &m_walk);

  // drivable = vehicle lanes + (vehicle junctions minus their walkingareas);
  // walkway = sidewalks + walkingareas minus vehicle lanes.
  cv::Mat drivable = plane_mat(out, LayoutClass::kDrivable);
  cv::Mat walkway = plane_mat(out, LayoutClass::kWalkway);
  cv::Mat tmp;
  cv::bitwise_not(m_walk, tmp);
  cv::bitwise_and(m_junction, tmp, tmp);
  cv::bitwise_or(m_lanes, tmp, drivable);
  cv::bitwise_not(m_lanes, tmp);
  cv::bitwise_and(m_walk, tmp, walkway);

  cv::Mat ped = plane_mat(out, LayoutClass::kPedCrossing);
  fill(crossing, f, &ped);
  cv::Mat stop_mat = plane_mat(out, LayoutClass::kStopLine);
  fill(stop, f, &stop_mat);

  // Dividers 2 px thick (the nuScenes devkit's line thickness). A leftmost lane's left edge is a
  // centre line only where another edge's lanes lie beyond it; otherwise it is a road edge.
  cv::Mat div = plane_mat(out, LayoutClass::kDivider);
  const int thickness = std::max(1, static_cast<int>(std::lround(1.0 / res)));
  for (const auto& d : dividers) draw_line(d, f, &div, thickness);
  for (const auto& d : leftmost)
    for (const auto& run : centre_line_runs(d, m_edge, f, 1.5)) draw_line(run, f, &div, thickness);
  return out;
}

LayoutRaster read_sumo_net(const fs::path& path, const MapReadOptions& options) {
  using clock = std::chrono::steady_clock;
  auto t0 = clock::now();
  NetconvertResult rebuilt;
  SumoNet net;
  if (options.rebuild_sidewalks) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) parse_sumo_net(path);  // the usual missing-file message
    rebuilt = netconvert_rebuild_sidewalks(path);
    net = parse_sumo_net(rebuilt.net_path);
    net.path = path;
  } else {
    net = parse_sumo_net(path);
  }
  auto t1 = clock::now();
  LayoutRaster r = rasterize_sumo_net(net, options);
  auto t2 = clock::now();
  if (options.rebuild_sidewalks) r.metadata["sumo_rebuild"] = "netconvert --sidewalks.guess --crossings.guess";
  log::info() << path.filename().string() << ": "
              << (options.rebuild_sidewalks ? "rebuilt and parsed " : "parsed ")
              << net.lane_count() << " lanes in "
              << std::chrono::duration<double>(t1 - t0).count() << " s, rasterized "
              << r.width() << " x " << r.height() << " px in "
              << std::chrono::duration<double>(t2 - t1).count() << " s";
  return r;
}

}  // namespace mapprior
