// longest_road_chain on a hand-made net whose chains can be measured by hand.
#include "mapprior/data/road_chain.h"

#include "mapprior/core/error.h"
#include "mapprior/data/sumo_net.h"

#include <cmath>

#include <gtest/gtest.h>

namespace mapprior {
namespace {

SumoEdge edge(const std::string& id, const std::string& from, const std::string& to,
              std::vector<Polyline> lanes, bool motor = true) {
  SumoEdge e;
  e.id = id;
  e.from = from;
  e.to = to;
  for (std::size_t i = 0; i < lanes.size(); ++i) {
    SumoLane l;
    l.id = id + "_" + std::to_string(i);
    l.index = static_cast<int>(i);
    l.shape = lanes[i];
    l.motor = motor;
    l.pedestrian = !motor;
    e.lanes.push_back(l);
  }
  return e;
}

//   A(0,0) -e1-> B(100,0) -e2-> C(200,0) -e4-> E(280,50)      (C -> E turns 32°)
//                B -e3-> D(100,100) -e5-> F(100,400) -e6-> G(150,400)   (B -> D and F -> G: 90°)
//   e2r: C -> B (the reverse of e2); e7: a 1 km footway from A.
// e3 has two lanes, at x = 101.6 (index 0, right) and 98.4 (index 1, left): the chain uses 98.4.
// From e1 the chain goes straight on at B (cos 1 beats 0), on to E (cos .848), never back along
// e2r: 100 + 100 + 94.34 = 294.3 m. From e3: e3, e5 = 100 + 1.6 (the step across to x = 100)
// + 300 = 401.6 m. With turns up to 90°, the walk from e2r (C -> B) turns onto e3 and runs on
// through e5 and e6: 100 + 1.6 + 100 + 1.6 + 300 + 50 = 553.2 m.
SumoNet hand_net() {
  SumoNet n;
  n.path = "hand.net.xml";
  n.edges.push_back(edge("e1", "A", "B", {{{0, 0}, {100, 0}}}));
  n.edges.push_back(edge("e2", "B", "C", {{{100, 0}, {200, 0}}}));
  n.edges.push_back(edge("e2r", "C", "B", {{{200, 0}, {100, 0}}}));
  n.edges.push_back(edge("e3", "B", "D", {{{101.6, 0}, {101.6, 100}}, {{98.4, 0}, {98.4, 100}}}));
  n.edges.push_back(edge("e4", "C", "E", {{{200, 0}, {280, 50}}}));
  n.edges.push_back(edge("e5", "D", "F", {{{100, 100}, {100, 400}}}));
  n.edges.push_back(edge("e6", "F", "G", {{{100, 400}, {150, 400}}}));
  n.edges.push_back(edge("e7", "A", "H", {{{0, 0}, {0, -1000}}}, false));
  SumoEdge internal = edge(":B_0", "", "", {{{99, 0}, {101, 0}}});
  internal.function = SumoEdgeFunction::kInternal;
  n.edges.push_back(internal);
  return n;
}

TEST(RoadChain, LongestStraightOnChainByHand) {
  const SumoNet net = hand_net();
  Route r = longest_road_chain(net);  // 60°
  EXPECT_NEAR(r.length(), 401.6, 1e-9);
  ASSERT_EQ(r.points().size(), 4u);
  EXPECT_NEAR(r.points()[0].x(), 98.4, 1e-12);
  EXPECT_NEAR(r.points()[3].y(), 400, 1e-12);
  RoadChainOptions wide;
  wide.max_turn_deg = 90;
  EXPECT_NEAR(longest_road_chain(net, wide).length(), 553.2, 1e-9);
  // Without e3 and e5 the best is the straight run from A: e1, e2, e4.
  SumoNet rest = net;
  rest.edges.erase(rest.edges.begin() + 5);
  rest.edges.erase(rest.edges.begin() + 3);
  EXPECT_NEAR(longest_road_chain(rest).length(), 200 + std::hypot(80.0, 50.0), 1e-9);
}

TEST(RoadChain, NoVehicleEdgeIsAnInputError) {
  SumoNet n;
  n.path = "foot.net.xml";
  n.edges.push_back(edge("f", "A", "B", {{{0, 0}, {10, 0}}}, false));
  try {
    longest_road_chain(n);
    FAIL() << "no throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("foot.net.xml"), std::string::npos);
  }
  RoadChainOptions bad;
  bad.max_turn_deg = 200;
  EXPECT_THROW(longest_road_chain(hand_net(), bad), InputError);
}

}  // namespace
}  // namespace mapprior
