#include "mapprior/core/geometry.h"

#include <algorithm>
#include <cmath>

namespace mapprior {

double polyline_length(const Polyline& line) {
  double len = 0;
  for (std::size_t i = 1; i < line.size(); ++i) len += (line[i] - line[i - 1]).norm();
  return len;
}

double ring_area(const Ring& ring) {
  double a = 0;
  for (std::size_t i = 0, n = ring.size(); i < n; ++i) {
    const Vec2& p = ring[i];
    const Vec2& q = ring[(i + 1) % n];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

bool point_in_ring(const Ring& ring, const Vec2& p) {
  bool inside = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const Vec2& a = ring[i];
    const Vec2& b = ring[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

Box2 bounds(const Polyline& pts) {
  Box2 b;
  for (const auto& p : pts) b.extend(p);
  return b;
}

Polyline dedupe(const Polyline& line, double eps) {
  Polyline out;
  for (const auto& p : line)
    if (out.empty() || (p - out.back()).norm() > eps) out.push_back(p);
  return out;
}

namespace {
Vec2 left_normal(const Vec2& d) { return Vec2(-d.y(), d.x()); }
}  // namespace

std::vector<Polygon> buffer_polyline(const Polyline& raw, double half_width) {
  std::vector<Polygon> out;
  Polyline line = dedupe(raw);
  if (line.size() < 2 || half_width <= 0) return out;
  for (std::size_t i = 1; i < line.size(); ++i) {
    Vec2 d = (line[i] - line[i - 1]).normalized();
    Vec2 n = left_normal(d) * half_width;
    out.push_back({{line[i - 1] + n, line[i] + n, line[i] - n, line[i - 1] - n}, {}});
  }
  // Wedges fill the outer side of each bend.
  for (std::size_t i = 1; i + 1 < line.size(); ++i) {
    Vec2 d0 = (line[i] - line[i - 1]).normalized();
    Vec2 d1 = (line[i + 1] - line[i]).normalized();
    Vec2 n0 = left_normal(d0) * half_width, n1 = left_normal(d1) * half_width;
    out.push_back({{line[i], line[i] + n0, line[i] + n1}, {}});
    out.push_back({{line[i], line[i] - n0, line[i] - n1}, {}});
  }
  return out;
}

Polyline offset_polyline(const Polyline& raw, double distance) {
  Polyline line = dedupe(raw);
  Polyline out;
  if (line.size() < 2) return out;
  const std::size_t n = line.size();
  for (std::size_t i = 0; i < n; ++i) {
    Vec2 d_in = i > 0 ? (line[i] - line[i - 1]).normalized() : (line[1] - line[0]).normalized();
    Vec2 d_out = i + 1 < n ? (line[i + 1] - line[i]).normalized() : d_in;
    Vec2 n_in = left_normal(d_in), n_out = left_normal(d_out);
    Vec2 m = n_in + n_out;
    double mn = m.norm();
    if (mn < 1e-9) {
      out.push_back(line[i] + n_in * distance);
      continue;
    }
    m /= mn;
    double cos_half = std::max(0.25, m.dot(n_in));  // caps the mitre at 4x the distance
    out.push_back(line[i] + m * (distance / cos_half));
  }
  return out;
}

void point_at(const Polyline& line, double s, Vec2* point, Vec2* tangent) {
  if (line.empty()) return;
  if (line.size() == 1) {
    *point = line[0];
    if (tangent) *tangent = Vec2(1, 0);
    return;
  }
  s = std::max(0.0, s);
  for (std::size_t i = 1; i < line.size(); ++i) {
    Vec2 d = line[i] - line[i - 1];
    double len = d.norm();
    if (len <= 0) continue;
    if (s <= len || i + 1 == line.size()) {
      double t = std::min(1.0, s / len);
      *point = line[i - 1] + d * t;
      if (tangent) *tangent = d / len;
      return;
    }
    s -= len;
  }
  *point = line.back();
  if (tangent) *tangent = Vec2(1, 0);
}

Polyline tail(const Polyline& line, double length) {
  double total = polyline_length(line);
  if (total <= length) return line;
  double s0 = total - length;
  Polyline out;
  double acc = 0;
  for (std::size_t i = 1; i < line.size(); ++i) {
    double len = (line[i] - line[i - 1]).norm();
    if (out.empty() && acc + len >= s0) {
      double t = len > 0 ? (s0 - acc) / len : 0;
      out.push_back(line[i - 1] + (line[i] - line[i - 1]) * t);
    }
    if (!out.empty()) out.push_back(line[i]);
    acc += len;
  }
  return out;
}

namespace {
void dp(const Polyline& l, std::size_t a, std::size_t b, double tol, std::vector<char>* keep) {
  if (b <= a + 1) return;
  Vec2 d = l[b] - l[a];
  double len = d.norm();
  double best = -1;
  std::size_t idx = a;
  for (std::size_t i = a + 1; i < b; ++i) {
    Vec2 v = l[i] - l[a];
    double dist = len > 0 ? std::abs(d.x() * v.y() - d.y() * v.x()) / len : v.norm();
    if (dist > best) {
      best = dist;
      idx = i;
    }
  }
  if (best > tol) {
    (*keep)[idx] = 1;
    dp(l, a, idx, tol, keep);
    dp(l, idx, b, tol, keep);
  }
}
}  // namespace

Polyline simplify(const Polyline& line, double tolerance) {
  if (line.size() < 3 || tolerance <= 0) return line;
  std::vector<char> keep(line.size(), 0);
  keep.front() = keep.back() = 1;
  dp(line, 0, line.size() - 1, tolerance, &keep);
  Polyline out;
  for (std::size_t i = 0; i < line.size(); ++i)
    if (keep[i]) out.push_back(line[i]);
  return out;
}

Ring simplify_ring(const Ring& ring, double tolerance) {
  if (ring.size() < 4 || tolerance <= 0) return ring;
  // Split at the point farthest from the first one so both halves are open polylines.
  std::size_t far = 0;
  double best = -1;
  for (std::size_t i = 1; i < ring.size(); ++i) {
    double d = (ring[i] - ring[0]).squaredNorm();
    if (d > best) {
      best = d;
      far = i;
    }
  }
  Polyline a(ring.begin(), ring.begin() + static_cast<long>(far) + 1);
  Polyline b(ring.begin() + static_cast<long>(far), ring.end());
  b.push_back(ring[0]);
  a = simplify(a, tolerance);
  b = simplify(b, tolerance);
  Ring out(a.begin(), a.end());
  out.insert(out.end(), b.begin() + 1, b.end() - 1);
  if (out.size() < 3) return ring;
  return out;
}

}  // namespace mapprior
