#include "mapprior/io/contours.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace mapprior {

namespace {
// Edge directions in y-down pixel-corner coordinates: E, S, W, N. Turning left is d + 3.
constexpr int kDx[4] = {1, 0, -1, 0};
constexpr int kDy[4] = {0, 1, 0, -1};
}  // namespace

MaskRegions trace_regions(const std::uint8_t* mask, int width, int height, std::ptrdiff_t stride,
                          std::uint8_t threshold, const std::uint8_t* valid,
                          std::ptrdiff_t valid_stride) {
  MaskRegions out;
  out.width = width;
  out.height = height;
  if (width <= 0 || height <= 0) return out;
  cv::Mat bin(height, width, CV_8U);
  for (int r = 0; r < height; ++r) {
    const std::uint8_t* m = mask + r * stride;
    const std::uint8_t* v = valid ? valid + r * valid_stride : nullptr;
    std::uint8_t* b = bin.ptr<std::uint8_t>(r);
    for (int c = 0; c < width; ++c) b[c] = (m[c] >= threshold && (!v || v[c])) ? 1 : 0;
  }
  cv::Mat labels;
  int n = cv::connectedComponents(bin, labels, 4, CV_32S);
  out.labels.assign(labels.begin<std::int32_t>(), labels.end<std::int32_t>());
  out.polygons.resize(static_cast<std::size_t>(std::max(0, n - 1)));
  if (n <= 1) return out;

  // Directed boundary edges with the set pixel on their left, as bits per corner vertex.
  const int vw = width + 1;
  std::vector<std::uint8_t> edges(static_cast<std::size_t>(vw) * (height + 1), 0);
  auto set = [&](int c, int r) {
    return c >= 0 && r >= 0 && c < width && r < height && bin.at<std::uint8_t>(r, c);
  };
  auto vid = [&](int x, int y) { return static_cast<std::size_t>(y) * vw + x; };
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      if (!bin.at<std::uint8_t>(r, c)) continue;
      if (!set(c, r - 1)) edges[vid(c + 1, r)] |= 1 << 2;      // top, westward
      if (!set(c, r + 1)) edges[vid(c, r + 1)] |= 1 << 0;      // bottom, eastward
      if (!set(c - 1, r)) edges[vid(c, r)] |= 1 << 1;          // left, southward
      if (!set(c + 1, r)) edges[vid(c + 1, r + 1)] |= 1 << 3;  // right, northward
    }

  std::vector<Ring> holes;
  std::vector<int> hole_labels;
  for (int y = 0; y <= height; ++y)
    for (int x = 0; x <= width; ++x) {
      while (edges[vid(x, y)]) {
        int d0 = 0;
        while (!(edges[vid(x, y)] & (1 << d0))) ++d0;
        // The pixel left of the first edge names the region: its centre is the edge midpoint
        // moved half a pixel to the left.
        const int pc = static_cast<int>(std::floor(x + 0.5 * kDx[d0] + 0.5 * kDy[d0]));
        const int pr = static_cast<int>(std::floor(y + 0.5 * kDy[d0] - 0.5 * kDx[d0]));
        int label = labels.at<std::int32_t>(pr, pc);
        Ring ring;
        ring.emplace_back(x, -y);
        int cx = x, cy = y, d = d0;
        for (;;) {
          edges[vid(cx, cy)] &= static_cast<std::uint8_t>(~(1 << d));
          cx += kDx[d];
          cy += kDy[d];
          const bool at_start = cx == x && cy == y;
          // The start edge counts as present so the ring closes where the rule says it does.
          const std::uint8_t here =
              edges[vid(cx, cy)] | (at_start ? static_cast<std::uint8_t>(1 << d0) : 0);
          // Left first keeps diagonal neighbours apart (4-connected foreground).
          int next = -1;
          for (int turn : {3, 0, 1}) {
            int nd = (d + turn) & 3;
            if (here & (1 << nd)) {
              next = nd;
              break;
            }
          }
          if (at_start && next == d0) {
            if (d == d0 && ring.size() > 1) ring.erase(ring.begin());  // start is no corner
            break;
          }
          if (next == -1) break;  // cannot happen on a closed boundary
          if (next != d) ring.emplace_back(cx, -cy);
          d = next;
        }
        if (ring.size() < 3) continue;
        if (ring_area(ring) > 0) {
          out.polygons[static_cast<std::size_t>(label - 1)].outer = std::move(ring);
        } else {
          holes.push_back(std::move(ring));
          hole_labels.push_back(label);
        }
      }
    }
  for (std::size_t i = 0; i < holes.size(); ++i)
    out.polygons[static_cast<std::size_t>(hole_labels[i] - 1)].holes.push_back(
        std::move(holes[i]));
  return out;
}

std::vector<Box2> region_rectangles(const MaskRegions& regions, int label) {
  struct Run {
    int c0, c1, r0;  // [c0, c1) columns, first row
  };
  std::vector<Box2> boxes;
  std::vector<Run> open, next;
  auto emit = [&](const Run& run, int r1) {
    Box2 b;
    b.extend(Vec2(run.c0, -r1));
    b.extend(Vec2(run.c1, -run.r0));
    boxes.push_back(b);
  };
  for (int r = 0; r <= regions.height; ++r) {
    next.clear();
    std::vector<std::pair<int, int>> runs;
    if (r < regions.height) {
      const std::int32_t* row = regions.labels.data() + static_cast<std::size_t>(r) * regions.width;
      for (int c = 0; c < regions.width;) {
        if (row[c] != label) {
          ++c;
          continue;
        }
        int c0 = c;
        while (c < regions.width && row[c] == label) ++c;
        runs.emplace_back(c0, c);
      }
    }
    // A run continues an open box only when both ends match.
    for (const Run& o : open) {
      auto it = std::find(runs.begin(), runs.end(), std::make_pair(o.c0, o.c1));
      if (it != runs.end()) {
        next.push_back(o);
        runs.erase(it);
      } else {
        emit(o, r);
      }
    }
    for (auto& [c0, c1] : runs) next.push_back({c0, c1, r});
    std::swap(open, next);
  }
  return boxes;
}

Ring chamfer_corners(const Ring& ring, const std::function<bool(const Vec2&)>& keep) {
  const std::size_t n = ring.size();
  if (n < 3) return ring;
  Ring out;
  out.reserve(2 * n);
  auto push = [&](const Vec2& p) {
    if (out.empty() || out.back() != p) out.push_back(p);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& prev = ring[(i + n - 1) % n];
    const Vec2& v = ring[i];
    const Vec2& next = ring[(i + 1) % n];
    // Only staircase corners (one edge a single pixel long) are cut; rectangle corners stay.
    const double shortest = std::min((prev - v).norm(), (next - v).norm());
    if ((keep && keep(v)) || shortest > 1.0) {
      push(v);
    } else {
      // Half a pixel along each edge at most: the midpoint of a 1-px staircase step.
      auto toward = [&](const Vec2& q) {
        const Vec2 d = q - v;
        const double len = d.norm();
        return len <= 1.0 ? Vec2(0.5 * (v + q)) : Vec2(v + d * (0.5 / len));
      };
      push(toward(prev));
      push(toward(next));
    }
  }
  while (out.size() > 1 && out.front() == out.back()) out.pop_back();
  return out.size() >= 3 ? out : ring;
}

std::vector<std::uint8_t> thin_mask(const std::uint8_t* mask, int width, int height,
                                    std::ptrdiff_t stride, std::uint8_t threshold) {
  // Padded by one pixel so neighbour reads need no bounds checks.
  const int pw = width + 2;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(pw) * (height + 2), 0);
  std::vector<std::size_t> fg;
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      if (mask[r * stride + c] >= threshold) {
        std::size_t i = static_cast<std::size_t>(r + 1) * pw + c + 1;
        img[i] = 1;
        fg.push_back(i);
      }
  const std::ptrdiff_t off[8] = {-pw, -pw + 1, 1, pw + 1, pw, pw - 1, -1, -pw - 1};  // P2..P9
  auto neighbours = [&](std::size_t i, int* b, int* a, std::array<int, 8>* p) {
    for (int k = 0; k < 8; ++k) (*p)[k] = img[i + off[k]];
    *b = 0;
    *a = 0;
    for (int k = 0; k < 8; ++k) {
      *b += (*p)[k];
      *a += (*p)[k] == 0 && (*p)[(k + 1) & 7] == 1;
    }
  };
  std::vector<std::size_t> remove;
  for (bool changed = true; changed;) {
    changed = false;
    for (int step = 0; step < 2; ++step) {
      remove.clear();
      for (std::size_t i : fg) {
        if (!img[i]) continue;
        int a, b;
        std::array<int, 8> p;
        neighbours(i, &b, &a, &p);
        if (b < 2 || b > 6 || a != 1) continue;
        // p[0]=P2 (N), p[2]=P4 (E), p[4]=P6 (S), p[6]=P8 (W)
        if (step == 0 && ((p[0] && p[2] && p[4]) || (p[2] && p[4] && p[6]))) continue;
        if (step == 1 && ((p[0] && p[2] && p[6]) || (p[0] && p[4] && p[6]))) continue;
        remove.push_back(i);
      }
      for (std::size_t i : remove) img[i] = 0;
      changed = changed || !remove.empty();
    }
    fg.erase(std::remove_if(fg.begin(), fg.end(), [&](std::size_t i) { return !img[i]; }),
             fg.end());
  }
  // Corner pixels whose two perpendicular 4-neighbours touch diagonally are redundant and would
  // read as junctions.
  for (std::size_t i : fg) {
    int a, b;
    std::array<int, 8> p;
    neighbours(i, &b, &a, &p);
    if (b < 2 || a != 1) continue;
    bool corner = (p[0] && p[2]) || (p[2] && p[4]) || (p[4] && p[6]) || (p[6] && p[0]);
    if (corner) img[i] = 0;
  }
  std::vector<std::uint8_t> out(static_cast<std::size_t>(width) * height);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      out[static_cast<std::size_t>(r) * width + c] = img[static_cast<std::size_t>(r + 1) * pw + c + 1];
  return out;
}

std::vector<Polyline> trace_skeleton(const std::vector<std::uint8_t>& sk, int width, int height,
                                     int min_pixels) {
  std::vector<Polyline> lines;
  auto on = [&](int c, int r) {
    return c >= 0 && r >= 0 && c < width && r < height &&
           sk[static_cast<std::size_t>(r) * width + c];
  };
  auto degree = [&](int c, int r) {
    int n = 0;
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc)
        if ((dr || dc) && on(c + dc, r + dr)) ++n;
    return n;
  };
  std::vector<std::uint8_t> used(sk.size(), 0);  // chain pixels already in a line
  auto idx = [&](int c, int r) { return static_cast<std::size_t>(r) * width + c; };
  auto centre = [](int c, int r) { return Vec2(c + 0.5, r + 0.5); };
  // Walk from node (c, r) through its neighbour (nc, nr) until the next node.
  auto walk = [&](int c, int r, int nc, int nr, bool closed_ok) {
    Polyline line{centre(c, r)};
    int pc = c, pr = r;
    int count = 1;
    for (;;) {
      line.push_back(centre(nc, nr));
      ++count;
      if (degree(nc, nr) != 2) break;  // reached a node
      used[idx(nc, nr)] = 1;
      int fc = -1, fr = -1;
      for (int dr = -1; dr <= 1 && fc < 0; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (!(dr || dc)) continue;
          int qc = nc + dc, qr = nr + dr;
          if ((qc == pc && qr == pr) || !on(qc, qr)) continue;
          if (degree(qc, qr) == 2 && used[idx(qc, qr)] && !(closed_ok && qc == c && qr == r))
            continue;
          fc = qc;
          fr = qr;
          break;
        }
      if (fc < 0) break;
      pc = nc;
      pr = nr;
      nc = fc;
      nr = fr;
      if (nc == c && nr == r) {
        line.push_back(centre(nc, nr));
        break;
      }
    }
    if (count >= min_pixels) lines.push_back(std::move(line));
  };
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      if (!on(c, r) || degree(c, r) == 2) continue;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (!(dr || dc) || !on(c + dc, r + dr)) continue;
          int nc = c + dc, nr = r + dr;
          if (degree(nc, nr) == 2) {
            if (used[idx(nc, nr)]) continue;
            walk(c, r, nc, nr, false);
          } else if (idx(nc, nr) > idx(c, r)) {
            walk(c, r, nc, nr, false);  // two adjacent nodes: a one-step link, once
          }
        }
    }
  // Loops of chain pixels only.
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      if (!on(c, r) || used[idx(c, r)] || degree(c, r) != 2) continue;
      used[idx(c, r)] = 1;
      for (int dr = -1, done = 0; dr <= 1 && !done; ++dr)
        for (int dc = -1; dc <= 1; ++dc)
          if ((dr || dc) && on(c + dc, r + dr)) {
            walk(c, r, c + dc, r + dr, true);
            done = 1;
            break;
          }
    }
  return lines;
}

}  // namespace mapprior
