#pragma once
// A route through a real or procedural SUMO net that runs like a drive along one long street:
// the longest chain of vehicle edges that goes on as straight as it can at every junction. Used
// to evaluate a whole net the way generated strips are evaluated (eval realism along a route).
//
//   SumoNet net = parse_sumo_net("random.net.xml");
//   RoadChainOptions opt;  opt.max_turn_deg = 60;
//   Route r = longest_road_chain(net, opt);      // metres, in the net's (= the raster's) frame
#include "mapprior/core/route.h"

namespace mapprior {

struct SumoNet;  // data/sumo_net.h (not included: sumo_net.h -> map_source.h -> this header)

struct RoadChainOptions {
  // At a junction the chain takes the outgoing vehicle edge with the smallest heading change, if
  // that change is at most this many degrees; otherwise it ends there.
  double max_turn_deg = 60;
  void check() const;  // throws InputError naming the field
};

// Walks from every normal vehicle edge (function normal, a motor lane) forward, never using a
// road twice (an edge and its reverse are one road) and never turning back onto the reverse
// edge; returns the longest walk. The polyline is the leftmost lane of each edge (next to the
// road's centre), joined straight across junctions. Deterministic. Throws InputError naming the
// net when it has no vehicle edge.
Route longest_road_chain(const SumoNet& net, const RoadChainOptions& options = {});

}  // namespace mapprior
