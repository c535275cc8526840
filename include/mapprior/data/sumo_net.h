#pragma once
// SUMO .net.xml networks: parsed lane geometry and the rasterizer that turns it into the six
// layout classes (DESIGN §2, "Rasterizing a SUMO net").
//
//   MapReadOptions opt;  opt.rebuild_sidewalks = true;    // acosta/pasubio: guess sidewalks first
//   LayoutRaster r = read_sumo_net("acosta_buslanes.net.xml", opt);
//   SumoNet net = parse_sumo_net("osm.net.xml");          // lanes, junctions, connections
//   LayoutRaster b = rasterize_sumo_net(net, opt);
#include <filesystem>
#include <string>
#include <vector>

#include "mapprior/core/geometry.h"
#include "mapprior/core/layout_raster.h"
#include "mapprior/data/map_source.h"

namespace mapprior {

namespace fs = std::filesystem;

enum class SumoEdgeFunction { kNormal, kInternal, kCrossing, kWalkingArea, kOther };

struct SumoLane {
  std::string id;
  int index = 0;          // 0 = rightmost
  Polyline shape;         // centre line (crossing: 2 points; walkingarea: polygon), metres
  double width = 0;       // metres (the net's default when the attribute is missing)
  bool has_width = false; // width attribute present
  bool motor = false;     // allows at least one motor-vehicle class
  bool pedestrian = false;  // allows pedestrians
  bool rail = false;      // allows a rail class (tram, rail ...)
};

struct SumoEdge {
  std::string id;
  SumoEdgeFunction function = SumoEdgeFunction::kNormal;
  std::string from, to;   // junction ids (empty for internal edges)
  std::vector<SumoLane> lanes;  // by index
};

struct SumoJunction {
  std::string id;
  std::string type;       // priority, traffic_light, right_before_left, dead_end, internal ...
  Ring shape;             // may be empty
};

struct SumoConnection {
  std::string from;       // edge id
  int from_lane = 0;
  char state = 0;         // link state: M, m, =, s, w, o, O ...
};

struct SumoNet {
  fs::path path;                  // where it was read from (for messages)
  std::string version;            // <net version="...">
  double default_lane_width = 3.2;  // metres; estimated from lane spacing for pre-1.0 nets
  std::string crs;                // PROJ string from <location projParameter>, empty for "!"
  Vec2 crs_offset = Vec2::Zero(); // -netOffset: CRS coordinate = local + crs_offset
  std::vector<SumoEdge> edges;
  std::vector<SumoJunction> junctions;
  std::vector<SumoConnection> connections;
  std::size_t lane_count() const;
};

// Whether a SUMO vehicle class name (old or new spelling) is a motor vehicle.
bool sumo_is_motor_class(const std::string& vclass);

// Parses the net. Throws InputError naming the file: missing, malformed XML, not a <net>, no lanes.
SumoNet parse_sumo_net(const fs::path& path);

// Rasterizes at options.resolution, cropped to what was drawn plus options.margin.
// Throws InputError when nothing drivable or walkable was drawn.
LayoutRaster rasterize_sumo_net(const SumoNet& net, const MapReadOptions& options = {});

// parse + rasterize; with options.rebuild_sidewalks it first runs
// netconvert --sidewalks.guess --crossings.guess on a temporary copy.
LayoutRaster read_sumo_net(const fs::path& path, const MapReadOptions& options = {});

}  // namespace mapprior
