#include "mapprior/core/map_source.h"

#include <algorithm>
#include <cmath>

#include "mapprior/core/route.h"

namespace mapprior {

LayoutRaster RasterSource::window(int x0, int y0, int w, int h) const {
  return r_.crop(x0, y0, w, h);
}

LayoutRaster window_around(const MapSource& map, const Box2& world, double pad) {
  const Eigen::Vector2d nw = map.geo().world_to_pixel(world.min.x() - pad, world.max.y() + pad);
  const Eigen::Vector2d se = map.geo().world_to_pixel(world.max.x() + pad, world.min.y() - pad);
  // Clamped to the map (plus one pixel) so a box far outside stays small.
  auto clamp = [](double v, int lo, int hi) {
    return static_cast<int>(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
  };
  const int x0 = clamp(std::floor(nw.x()), -1, map.width());
  const int y0 = clamp(std::floor(nw.y()), -1, map.height());
  const int x1 = clamp(std::ceil(se.x()), -1, map.width() + 1);
  const int y1 = clamp(std::ceil(se.y()), -1, map.height() + 1);
  return map.window(x0, y0, std::max(1, x1 - x0), std::max(1, y1 - y0));
}

const LayoutRaster& view_around(const MapSource& map, const Box2& world, double pad,
                                LayoutRaster& storage) {
  if (const LayoutRaster* whole = map.in_memory()) return *whole;
  storage = window_around(map, world, pad);
  return storage;
}

Box2 route_piece_box(const Route& route, double s0, double s1) {
  Box2 b;
  s0 = std::clamp(s0, 0.0, route.length());
  s1 = std::clamp(s1, s0, route.length());
  const int n = std::max(1, static_cast<int>(std::ceil(s1 - s0)));
  for (int k = 0; k <= n; ++k) b.extend(route.point_at(s0 + (s1 - s0) * k / n));
  return b;
}

bool map_has_content(const MapSource& map) {
  constexpr int kBlock = 1024;
  for (int y0 = 0; y0 < map.height(); y0 += kBlock)
    for (int x0 = 0; x0 < map.width(); x0 += kBlock) {
      const int w = std::min(kBlock, map.width() - x0), h = std::min(kBlock, map.height() - y0);
      if (!map.may_have_data(x0, y0, w, h)) continue;
      const LayoutRaster b = map.window(x0, y0, w, h);
      for (std::size_t i = 0; i < b.plane_size(); ++i) {
        if (!b.valid().empty() && !b.valid()[i]) continue;
        for (int c = 0; c < kNumClasses; ++c)
          if (b.plane(c)[i] >= 128) return true;
      }
    }
  return false;
}

double route_on_class_fraction(const MapSource& map, const Route& route, int cls, double spacing) {
  if (route.empty() || !(spacing > 0)) return 0.0;
  const double L = route.length();
  const long n = std::max(1L, static_cast<long>(std::ceil(L / spacing)));
  constexpr long kPerPiece = 512;  // samples per window read
  long on = 0;
  std::vector<Vec2> pts;
  for (long i0 = 0; i0 < n; i0 += kPerPiece) {
    const long i1 = std::min(n, i0 + kPerPiece);
    pts.clear();
    Box2 box;
    for (long i = i0; i < i1; ++i) {
      pts.push_back(route.point_at((static_cast<double>(i) + 0.5) * L / static_cast<double>(n)));
      box.extend(pts.back());
    }
    const LayoutRaster w = window_around(map, box, 1.0);
    for (const Vec2& p : pts) {
      const Eigen::Vector2d px = w.geo.world_to_pixel(p.x(), p.y());
      const long c = static_cast<long>(std::floor(px.x())), r = static_cast<long>(std::floor(px.y()));
      if (c < 0 || r < 0 || c >= w.width() || r >= w.height()) continue;
      if (!w.is_valid(static_cast<int>(r), static_cast<int>(c))) continue;
      on += cls < 0 || w.at(cls, static_cast<int>(r), static_cast<int>(c)) >= 128;
    }
  }
  return static_cast<double>(on) / static_cast<double>(n);
}

StripMask::StripMask(const Route& route, double width) : half_(std::max(0.0, width) / 2) {
  const auto& pts = route.points();
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const Vec2 p0 = pts[i], p1 = pts[i + 1];
    const int n = std::max(1, static_cast<int>(std::ceil((p1 - p0).norm() / 16.0)));
    for (int k = 0; k < n; ++k) {
      Piece pc;
      pc.a = p0 + (p1 - p0) * (static_cast<double>(k) / n);
      pc.b = p0 + (p1 - p0) * (static_cast<double>(k + 1) / n);
      pc.box.extend(pc.a);
      pc.box.extend(pc.b);
      pc.box.min -= Vec2(half_, half_);
      pc.box.max += Vec2(half_, half_);
      const int id = static_cast<int>(pieces_.size());
      pieces_.push_back(pc);
      for (long bx = static_cast<long>(std::floor(pc.box.min.x() / cell_));
           bx <= static_cast<long>(std::floor(pc.box.max.x() / cell_)); ++bx)
        for (long by = static_cast<long>(std::floor(pc.box.min.y() / cell_));
             by <= static_cast<long>(std::floor(pc.box.max.y() / cell_)); ++by)
          buckets_[{bx, by}].push_back(id);
    }
  }
}

void StripMask::apply(LayoutRaster& out) const {
  const int W = out.width(), H = out.height();
  auto& valid = out.valid();
  valid.assign(out.plane_size(), 0);
  if (out.empty()) return;
  const GeoReference& g = out.geo;
  const double res = g.resolution, h2 = half_ * half_;
  const Vec2 nw = g.pixel_to_world(0, 0), se = g.pixel_to_world(W, H);
  std::vector<int> ids;
  for (long bx = static_cast<long>(std::floor(nw.x() / cell_));
       bx <= static_cast<long>(std::floor(se.x() / cell_)); ++bx)
    for (long by = static_cast<long>(std::floor(se.y() / cell_));
         by <= static_cast<long>(std::floor(nw.y() / cell_)); ++by) {
      auto it = buckets_.find({bx, by});
      if (it != buckets_.end()) ids.insert(ids.end(), it->second.begin(), it->second.end());
    }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  for (int id : ids) {
    const Piece& pc = pieces_[static_cast<std::size_t>(id)];
    const Eigen::Vector2d pa = g.world_to_pixel(pc.box.min.x(), pc.box.max.y());
    const Eigen::Vector2d pb = g.world_to_pixel(pc.box.max.x(), pc.box.min.y());
    const long c0 = std::max(0L, static_cast<long>(std::floor(pa.x())));
    const long r0 = std::max(0L, static_cast<long>(std::floor(pa.y())));
    const long c1 = std::min<long>(W - 1, static_cast<long>(std::floor(pb.x())));
    const long r1 = std::min<long>(H - 1, static_cast<long>(std::floor(pb.y())));
    const Vec2 ab = pc.b - pc.a;
    const double len2 = ab.squaredNorm();
    for (long r = r0; r <= r1; ++r)
      for (long c = c0; c <= c1; ++c) {
        std::uint8_t& v = valid[static_cast<std::size_t>(r) * W + c];
        if (v) continue;
        const Vec2 q(g.origin_x + (c + 0.5) * res, g.origin_y - (r + 0.5) * res);
        const double u = len2 > 0 ? std::clamp((q - pc.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        if ((q - (pc.a + ab * u)).squaredNorm() <= h2) v = 1;
      }
  }
}

}  // namespace mapprior
