#include "mapprior/core/route.h"

#include <algorithm>
#include <cmath>

#include "mapprior/core/error.h"

namespace mapprior {

Route::Route(Polyline points, const std::string& source) : pts_(dedupe(points, 1e-9)) {
  if (pts_.size() < 2)
    throw InputError(source + ": the route has " + std::to_string(pts_.size()) +
                     " distinct point" + (pts_.size() == 1 ? "" : "s") +
                     ", need at least 2; give a LineString with two or more positions");
  s_.resize(pts_.size());
  s_[0] = 0.0;
  for (std::size_t i = 1; i < pts_.size(); ++i) {
    if (!pts_[i].allFinite())
      throw InputError(source + ": route point " + std::to_string(i) + " is not a finite number");
    s_[i] = s_[i - 1] + (pts_[i] - pts_[i - 1]).norm();
  }
  if (!pts_[0].allFinite()) throw InputError(source + ": route point 0 is not a finite number");
}

std::size_t Route::segment(double s) const {
  auto it = std::upper_bound(s_.begin(), s_.end(), s);
  std::size_t i = it == s_.begin() ? 0 : static_cast<std::size_t>(it - s_.begin()) - 1;
  return std::min(i, pts_.size() - 2);
}

Vec2 Route::point_at(double s) const {
  if (empty()) return Vec2::Zero();
  s = std::clamp(s, 0.0, length());
  std::size_t i = segment(s);
  double len = s_[i + 1] - s_[i];
  double t = len > 0 ? (s - s_[i]) / len : 0.0;
  return pts_[i] + (pts_[i + 1] - pts_[i]) * t;
}

Vec2 Route::tangent_at(double s) const {
  if (empty()) return Vec2(1, 0);
  std::size_t i = segment(std::clamp(s, 0.0, length()));
  return (pts_[i + 1] - pts_[i]).normalized();
}

Vec2 Route::direction_at(double s, double window) const {
  if (window <= 0) return tangent_at(s);
  Vec2 d = point_at(s + window / 2) - point_at(s - window / 2);
  double n = d.norm();
  // Near a hairpin the chord can vanish; the local segment is the honest fallback.
  return n > 1e-6 * window ? Vec2(d / n) : tangent_at(s);
}

double Route::heading_at(double s, double window) const {
  Vec2 d = direction_at(s, window);
  return std::atan2(d.y(), d.x());
}

Route Route::resampled(double step) const {
  if (!(step > 0)) throw InputError("route resampling step must be > 0 metres");
  Polyline out;
  const double len = length();
  const std::size_t n = static_cast<std::size_t>(std::floor(len / step));
  for (std::size_t k = 0; k <= n; ++k) out.push_back(point_at(static_cast<double>(k) * step));
  if (len - static_cast<double>(n) * step > 1e-9) out.push_back(pts_.back());
  return Route(out);
}

Box2 Route::bounds() const { return mapprior::bounds(pts_); }

}  // namespace mapprior
