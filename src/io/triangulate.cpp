#include "mapprior/io/triangulate.h"

#include <algorithm>
#include <cmath>

namespace mapprior {

namespace {

struct Node {
  double x, y;
  std::uint32_t index;  // vertex index in the input polygon
  int prev = -1, next = -1;
  bool alive = true;
};

// > 0 when c lies left of a->b (counter-clockwise turn in a y-up frame).
inline double orient(const Node& a, const Node& b, const Node& c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}
inline bool same(const Node& a, const Node& b) { return a.x == b.x && a.y == b.y; }

class EarClipper {
 public:
  bool run(const Polygon& poly, std::vector<Triangle>* out) {
    std::uint32_t base = 0;
    int outer = add_ring(poly.outer, base, true);
    base += static_cast<std::uint32_t>(poly.outer.size());
    if (outer < 0) return true;  // nothing with area
    std::vector<int> holes;
    for (const Ring& h : poly.holes) {
      int s = add_ring(h, base, false);
      base += static_cast<std::uint32_t>(h.size());
      if (s >= 0) holes.push_back(rightmost(s));
    }
    // Rightmost holes first, so each bridge only has to see the outer ring and merged holes.
    std::sort(holes.begin(), holes.end(), [&](int a, int b) { return nodes_[a].x > nodes_[b].x; });
    for (int m : holes) {
      int p = find_bridge(m, outer);
      if (p < 0) return false;
      split(p, m);
    }
    build_grid(outer);
    return clip(outer, out);
  }

 private:
  int add_ring(const Ring& ring, std::uint32_t base, bool ccw) {
    if (ring.size() < 3) return -1;
    const bool is_ccw = ring_area(ring) > 0;
    const int n = static_cast<int>(ring.size());
    int first = -1, last = -1;
    for (int k = 0; k < n; ++k) {
      int i = (is_ccw == ccw) ? k : n - 1 - k;
      Node nd{ring[i].x(), ring[i].y(), base + static_cast<std::uint32_t>(i)};
      if (last >= 0 && same(nodes_[last], nd)) continue;  // repeated point
      int id = static_cast<int>(nodes_.size());
      nodes_.push_back(nd);
      if (last >= 0) {
        nodes_[last].next = id;
        nodes_[id].prev = last;
      } else {
        first = id;
      }
      last = id;
    }
    if (last >= 0 && last != first && same(nodes_[last], nodes_[first])) {
      int before = nodes_[last].prev;
      nodes_.pop_back();
      last = before;
    }
    if (first < 0 || last == first || nodes_[first].next == last) return -1;
    nodes_[last].next = first;
    nodes_[first].prev = last;
    return first;
  }

  int rightmost(int start) const {
    int best = start;
    for (int i = nodes_[start].next; i != start; i = nodes_[i].next)
      if (nodes_[i].x > nodes_[best].x ||
          (nodes_[i].x == nodes_[best].x && nodes_[i].y < nodes_[best].y))
        best = i;
    return best;
  }

  // Is q strictly inside the interior wedge of the ring at node v (interior on the left)?
  bool locally_inside(int v, const Node& q) const {
    const Node& a = nodes_[nodes_[v].prev];
    const Node& p = nodes_[v];
    const Node& b = nodes_[nodes_[v].next];
    if (orient(a, p, b) > 0) return orient(a, p, q) > 0 && orient(p, b, q) > 0;
    return orient(a, p, q) > 0 || orient(p, b, q) > 0;
  }

  // A node of the outer ring that the hole vertex m sees (Eberly's ray to +x).
  int find_bridge(int m, int outer) const {
    const Node& M = nodes_[m];
    double hx = INFINITY;
    int cand = -1;
    int i = outer;
    do {
      const Node& p = nodes_[i];
      const Node& q = nodes_[p.next];
      if (p.y == M.y && p.x >= M.x && p.x < hx) {
        hx = p.x;
        cand = i;
      } else if ((p.y < M.y && q.y > M.y) || (p.y > M.y && q.y < M.y)) {
        double x = p.x + (M.y - p.y) * (q.x - p.x) / (q.y - p.y);
        if (x >= M.x && x < hx) {
          hx = x;
          cand = p.x > q.x ? i : p.next;
        }
      }
      i = p.next;
    } while (i != outer);
    if (cand < 0) return -1;
    const Node hit{hx, M.y, 0};
    const Node P = nodes_[cand];
    // Vertices inside the triangle M, hit, P may block the view; take the one nearest in angle.
    if (!(P.x == hx && P.y == M.y)) {
      double best_tan = INFINITY, best_d = INFINITY;
      const bool up = P.y > M.y;
      const Node& t0 = M;
      const Node& t1 = up ? hit : P;
      const Node& t2 = up ? P : hit;  // counter-clockwise
      i = outer;
      do {
        const Node& v = nodes_[i];
        if (!same(v, P) && v.x >= M.x && orient(t0, t1, v) >= 0 && orient(t1, t2, v) >= 0 &&
            orient(t2, t0, v) >= 0 && !same(v, M)) {
          double t = std::abs(v.y - M.y) / std::max(v.x - M.x, 1e-300);
          double d = v.x - M.x;
          if ((t < best_tan || (t == best_tan && d < best_d)) && locally_inside(i, M)) {
            best_tan = t;
            best_d = d;
            cand = i;
          }
        }
        i = v.next;
      } while (i != outer);
    }
    // Where the ring passes the chosen point more than once, use the passage that faces m.
    const Node C = nodes_[cand];
    if (!locally_inside(cand, M)) {
      i = outer;
      do {
        if (same(nodes_[i], C) && locally_inside(i, M)) return i;
        i = nodes_[i].next;
      } while (i != outer);
    }
    return cand;
  }

  // Joins the hole at m into the ring at p: p -> m -> hole ... -> m' -> p' -> p.next.
  void split(int p, int m) {
    int pn = nodes_[p].next, mp = nodes_[m].prev;
    int m2 = static_cast<int>(nodes_.size());
    nodes_.push_back(nodes_[m]);
    int p2 = m2 + 1;
    nodes_.push_back(nodes_[p]);
    nodes_[p].next = m;
    nodes_[m].prev = p;
    nodes_[mp].next = m2;
    nodes_[m2].prev = mp;
    nodes_[m2].next = p2;
    nodes_[p2].prev = m2;
    nodes_[p2].next = pn;
    nodes_[pn].prev = p2;
  }

  void build_grid(int start) {
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    int n = 0;
    int i = start;
    do {
      x0 = std::min(x0, nodes_[i].x);
      y0 = std::min(y0, nodes_[i].y);
      x1 = std::max(x1, nodes_[i].x);
      y1 = std::max(y1, nodes_[i].y);
      ++n;
      i = nodes_[i].next;
    } while (i != start);
    gx0_ = x0;
    gy0_ = y0;
    const double extent = std::max({x1 - x0, y1 - y0, 1e-9});
    const int side = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(n) / 2)));
    cell_ = extent / side * (1 + 1e-9);
    gw_ = std::max(1, static_cast<int>((x1 - x0) / cell_) + 1);
    gh_ = std::max(1, static_cast<int>((y1 - y0) / cell_) + 1);
    grid_.assign(static_cast<std::size_t>(gw_) * gh_, {});
    i = start;
    do {
      grid_[cell(nodes_[i].x, nodes_[i].y)].push_back(i);
      i = nodes_[i].next;
    } while (i != start);
  }
  int cx(double x) const { return std::clamp(static_cast<int>((x - gx0_) / cell_), 0, gw_ - 1); }
  int cy(double y) const { return std::clamp(static_cast<int>((y - gy0_) / cell_), 0, gh_ - 1); }
  std::size_t cell(double x, double y) const {
    return static_cast<std::size_t>(cy(y)) * gw_ + cx(x);
  }

  // Strictly inside the wedge of the triangle (a, b, c) at its corner b.
  static bool in_corner(const Node& a, const Node& b, const Node& c, const Node& q) {
    return orient(a, b, q) > 0 && orient(b, c, q) > 0;
  }

  bool is_ear(int e) const {
    const Node& a = nodes_[nodes_[e].prev];
    const Node& b = nodes_[e];
    const Node& c = nodes_[nodes_[e].next];
    const int ia = nodes_[e].prev, ic = nodes_[e].next;
    const int x0 = cx(std::min({a.x, b.x, c.x})), x1 = cx(std::max({a.x, b.x, c.x}));
    const int y0 = cy(std::min({a.y, b.y, c.y})), y1 = cy(std::max({a.y, b.y, c.y}));
    for (int gy = y0; gy <= y1; ++gy)
      for (int gx = x0; gx <= x1; ++gx)
        for (int i : grid_[static_cast<std::size_t>(gy) * gw_ + gx]) {
          const Node& p = nodes_[i];
          if (!p.alive || i == e || i == ia || i == ic) continue;
          // Another passage through a corner: blocked if it runs into the triangle.
          const Node* corner = same(p, a) ? &a : same(p, b) ? &b : same(p, c) ? &c : nullptr;
          if (corner) {
            for (int q : {p.prev, p.next}) {
              const Node& n = nodes_[q];
              bool inside = corner == &a   ? in_corner(c, a, b, n)
                            : corner == &b ? in_corner(a, b, c, n)
                                           : in_corner(b, c, a, n);
              if (inside) return false;
            }
            continue;
          }
          const double o1 = orient(a, b, p), o2 = orient(b, c, p), o3 = orient(c, a, p);
          if (o1 < 0 || o2 < 0 || o3 < 0) continue;
          if (o1 > 0 && o2 > 0 && o3 > 0) return false;
          // On a side (collinear bridges and touching outlines put vertices there): blocked
          // only if one of its edges runs into the triangle.
          for (int q : {p.prev, p.next}) {
            const Node& n = nodes_[q];
            if ((o1 == 0 && orient(a, b, n) > 0) || (o2 == 0 && orient(b, c, n) > 0) ||
                (o3 == 0 && orient(c, a, n) > 0))
              return false;
          }
        }
    return true;
  }

  void remove(int i) {
    Node& n = nodes_[i];
    nodes_[n.prev].next = n.next;
    nodes_[n.next].prev = n.prev;
    n.alive = false;
  }

  bool clip(int start, std::vector<Triangle>* out) {
    int live = 0;
    int i = start;
    do {
      ++live;
      i = nodes_[i].next;
    } while (i != start);
    int ear = start, stop = start;
    while (live > 2) {
      const int a = nodes_[ear].prev, c = nodes_[ear].next;
      const double o = orient(nodes_[a], nodes_[ear], nodes_[c]);
      if (o == 0 || same(nodes_[a], nodes_[ear])) {
        // Collinear point or zero-width spike: dropping it changes no area.
        remove(ear);
        --live;
        ear = stop = c;
        continue;
      }
      if (o > 0 && is_ear(ear)) {
        out->push_back({nodes_[a].index, nodes_[ear].index, nodes_[c].index});
        remove(ear);
        --live;
        ear = stop = nodes_[c].next;
        continue;
      }
      ear = c;
      if (ear == stop) return false;  // a full turn without an ear: the rings cross
    }
    return true;
  }

  std::vector<Node> nodes_;
  std::vector<std::vector<int>> grid_;
  double gx0_ = 0, gy0_ = 0, cell_ = 1;
  int gw_ = 1, gh_ = 1;
};

const Vec2& vertex(const Polygon& poly, std::uint32_t i) {
  if (i < poly.outer.size()) return poly.outer[i];
  i -= static_cast<std::uint32_t>(poly.outer.size());
  for (const Ring& h : poly.holes) {
    if (i < h.size()) return h[i];
    i -= static_cast<std::uint32_t>(h.size());
  }
  return poly.outer[0];
}

}  // namespace

double triangles_area(const Polygon& poly, const std::vector<Triangle>& tris) {
  double sum = 0;
  for (const Triangle& t : tris) {
    const Vec2 &a = vertex(poly, t[0]), &b = vertex(poly, t[1]), &c = vertex(poly, t[2]);
    sum += std::abs((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x()) / 2;
  }
  return sum;
}

bool triangulate(const Polygon& polygon, std::vector<Triangle>* triangles) {
  triangles->clear();
  EarClipper clipper;
  bool ok = clipper.run(polygon, triangles);
  if (ok) {
    // Overlapping or missing triangles show up as an area mismatch.
    double area = std::abs(ring_area(polygon.outer));
    for (const Ring& h : polygon.holes) area -= std::abs(ring_area(h));
    double got = triangles_area(polygon, *triangles);
    ok = std::abs(got - area) <= 1e-9 * std::max(1.0, std::abs(area)) + 1e-12;
  }
  if (!ok) triangles->clear();
  return ok;
}

}  // namespace mapprior
