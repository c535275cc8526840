#include "mapprior/data/road_chain.h"

#include "mapprior/core/error.h"
#include "mapprior/data/sumo_net.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <unordered_map>

namespace mapprior {

namespace {

struct ChainEdge {
  std::string from, to;
  const Polyline* shape = nullptr;  // leftmost lane
  double length = 0;
  Vec2 start_dir, end_dir;  // unit directions of the first and last segment
  int road = 0;             // an edge and its reverse share a road id
};

Vec2 unit(const Vec2& v) {
  const double n = v.norm();
  return n > 0 ? Vec2(v / n) : Vec2(1, 0);
}

}  // namespace

void RoadChainOptions::check() const {
  if (!(max_turn_deg >= 0 && max_turn_deg <= 180))
    throw InputError("road chain: max_turn_deg must be in [0, 180], got " +
                     std::to_string(max_turn_deg));
}

Route longest_road_chain(const SumoNet& net, const RoadChainOptions& options) {
  options.check();
  std::vector<ChainEdge> edges;
  std::map<std::pair<std::string, std::string>, int> road_of;  // unordered junction pair
  for (const SumoEdge& e : net.edges) {
    if (e.function != SumoEdgeFunction::kNormal || e.from.empty() || e.to.empty()) continue;
    const SumoLane* left = nullptr;
    for (const SumoLane& l : e.lanes)
      if (l.motor && l.shape.size() >= 2 && (!left || l.index > left->index)) left = &l;
    if (!left) continue;
    ChainEdge c;
    c.from = e.from;
    c.to = e.to;
    c.shape = &left->shape;
    c.length = polyline_length(left->shape);
    if (!(c.length > 0)) continue;
    const Polyline& p = left->shape;
    c.start_dir = unit(p[1] - p[0]);
    c.end_dir = unit(p.back() - p[p.size() - 2]);
    auto key = std::minmax(e.from, e.to);
    auto it =
        road_of.emplace(std::make_pair(key.first, key.second), static_cast<int>(road_of.size()))
            .first;
    c.road = it->second;
    edges.push_back(c);
  }
  if (edges.empty())
    throw InputError(net.path.string() + ": no vehicle edges to build a route along");
  std::unordered_map<std::string, std::vector<int>> out_of;  // junction -> outgoing edges
  for (int i = 0; i < static_cast<int>(edges.size()); ++i) out_of[edges[i].from].push_back(i);
  const double min_cos = std::cos(options.max_turn_deg * M_PI / 180.0);

  std::vector<int> best;
  double best_len = -1;
  std::vector<int> used(road_of.size(), -1);  // start index that last used the road
  for (int start = 0; start < static_cast<int>(edges.size()); ++start) {
    std::vector<int> chain{start};
    double len = edges[start].length;
    used[edges[start].road] = start;
    for (int cur = start;;) {
      int next = -1;
      double next_cos = -2;
      for (int j : out_of[edges[cur].to]) {
        if (used[edges[j].road] == start) continue;  // no road twice (nor its reverse)
        const double c = edges[cur].end_dir.dot(edges[j].start_dir);
        if (c > next_cos + 1e-12) next = j, next_cos = c;  // ties: the first in file order
      }
      if (next < 0 || next_cos < min_cos - 1e-9) break;  // 1e-9: exactly max_turn_deg is allowed
      used[edges[next].road] = start;
      chain.push_back(next);
      len += edges[next].length;
      cur = next;
    }
    if (len > best_len + 1e-9) best_len = len, best = chain;
  }
  Polyline pts;
  for (int i : best)
    for (const Vec2& p : *edges[i].shape)
      if (pts.empty() || (p - pts.back()).norm() > 1e-6) pts.push_back(p);
  return Route(pts, net.path.string() + " road chain");
}

}  // namespace mapprior
