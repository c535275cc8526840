#pragma once
// A route: a polyline in the local metric frame (metres, x east, y north) with cumulative arc
// length, for sampling poses along it.
//
//   Route r({{0, 0}, {100, 0}, {100, 50}});
//   double len = r.length();                 // 150 m
//   Vec2 p = r.point_at(120.0);              // (100, 20)
//   Vec2 t = r.direction_at(120.0, 20.0);    // unit travel direction, smoothed over 20 m
//   Route even = r.resampled(1.0);           // a vertex every metre
#include <string>
#include <vector>

#include "mapprior/core/geometry.h"

namespace mapprior {

class Route {
 public:
  Route() = default;
  // Drops repeated points. Throws InputError (naming `source`) with fewer than 2 distinct points.
  explicit Route(Polyline points, const std::string& source = "route");

  const Polyline& points() const { return pts_; }
  // Arc length at each vertex: s[0] = 0, s.back() = length().
  const std::vector<double>& arc_lengths() const { return s_; }
  double length() const { return s_.empty() ? 0.0 : s_.back(); }
  bool empty() const { return pts_.size() < 2; }

  // Position at arc length s (clamped to [0, length]).
  Vec2 point_at(double s) const;
  // Unit tangent of the segment holding s.
  Vec2 tangent_at(double s) const;
  // Unit travel direction from point_at(s - window / 2) to point_at(s + window / 2): turns
  // smoothly through vertices, so views that follow it do not jump at each polyline corner.
  Vec2 direction_at(double s, double window) const;
  // Heading in radians, counter-clockwise from east (pi / 2 = north).
  double heading_at(double s, double window = 0.0) const;

  // Vertices every `step` metres along the route (plus the end point).
  Route resampled(double step) const;
  Box2 bounds() const;

 private:
  std::size_t segment(double s) const;  // index i with s_[i] <= s <= s_[i + 1]

  Polyline pts_;
  std::vector<double> s_;
};

}  // namespace mapprior
