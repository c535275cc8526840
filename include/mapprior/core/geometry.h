#pragma once
// Plane geometry in metres: polylines, polygons with holes, buffering with flat ends.
//
//   Polyline centre = {{0, 0}, {10, 0}, {20, 5}};
//   std::vector<Polygon> road = buffer_polyline(centre, 3.2 / 2);   // one quad per segment + joins
//   double len = polyline_length(centre);
//   Polyline left = offset_polyline(centre, 1.6);                   // positive = to the left
#include <vector>

#include <Eigen/Core>

namespace mapprior {

using Vec2 = Eigen::Vector2d;
using Polyline = std::vector<Vec2>;
using Ring = std::vector<Vec2>;

struct Polygon {
  Ring outer;
  std::vector<Ring> holes;
};

struct Box2 {
  Vec2 min{1e300, 1e300}, max{-1e300, -1e300};
  void extend(const Vec2& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  bool valid() const { return min.x() <= max.x() && min.y() <= max.y(); }
  Vec2 size() const { return max - min; }
};

double polyline_length(const Polyline& line);
// Signed area (positive for counter-clockwise, in a y-up frame).
double ring_area(const Ring& ring);
bool point_in_ring(const Ring& ring, const Vec2& p);
Box2 bounds(const Polyline& pts);

// Drops consecutive duplicate points (closer than eps metres).
Polyline dedupe(const Polyline& line, double eps = 1e-6);
// Covers the polyline buffered by half_width with flat (butt) ends: one quad per segment, plus a
// triangle wedge at each interior vertex so bends have no gaps.
std::vector<Polygon> buffer_polyline(const Polyline& line, double half_width);
// The polyline shifted sideways by distance metres (positive = left of travel direction), with
// mitred joins (mitre length capped).
Polyline offset_polyline(const Polyline& line, double distance);
// Point and unit tangent at arc length s (clamped to [0, length]).
void point_at(const Polyline& line, double s, Vec2* point, Vec2* tangent);
// Cuts the last `length` metres off the end of the polyline and returns that piece.
Polyline tail(const Polyline& line, double length);
// Douglas-Peucker simplification with tolerance in metres.
Polyline simplify(const Polyline& line, double tolerance);
Ring simplify_ring(const Ring& ring, double tolerance);

}  // namespace mapprior
