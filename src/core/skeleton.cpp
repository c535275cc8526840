#include "mapprior/core/skeleton.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace mapprior {

namespace {
constexpr int kDr[8] = {-1, -1, 0, 1, 1, 1, 0, -1};
constexpr int kDc[8] = {0, 1, 1, 1, 0, -1, -1, -1};
}  // namespace

std::size_t BinaryMask::count() const {
  return static_cast<std::size_t>(std::count_if(data.begin(), data.end(), [](auto v) {
    return v != 0;
  }));
}

void ring_neighbours(const BinaryMask& m, int r, int c, int nb[8]) {
  for (int k = 0; k < 8; ++k) {
    const int rr = r + kDr[k], cc = c + kDc[k];
    nb[k] = rr >= 0 && rr < m.height && cc >= 0 && cc < m.width && m.at(rr, cc) ? 1 : 0;
  }
}

// A(P): 0 -> 1 transitions around the ring N, NE, ..., NW, N.
int ring_runs(const int nb[8]) {
  int a = 0;
  for (int k = 0; k < 8; ++k) a += !nb[k] && nb[(k + 1) % 8];
  return a;
}

BinaryMask zhang_suen_thin(const BinaryMask& mask) {
  BinaryMask m(mask.width, mask.height);
  for (std::size_t i = 0; i < m.data.size(); ++i) m.data[i] = mask.data[i] ? 1 : 0;
  std::vector<std::size_t> del;
  int nb[8];
  for (bool changed = true; changed;) {
    changed = false;
    for (int step = 0; step < 2; ++step) {
      del.clear();
      for (int r = 0; r < m.height; ++r)
        for (int c = 0; c < m.width; ++c) {
          if (!m.at(r, c)) continue;
          ring_neighbours(m, r, c, nb);
          const int b = std::accumulate(nb, nb + 8, 0);
          if (b < 2 || b > 6 || ring_runs(nb) != 1) continue;
          // nb indices: 0 N(P2), 2 E(P4), 4 S(P6), 6 W(P8).
          const bool ok = step == 0 ? !(nb[0] && nb[2] && nb[4]) && !(nb[2] && nb[4] && nb[6])
                                    : !(nb[0] && nb[2] && nb[6]) && !(nb[0] && nb[4] && nb[6]);
          if (ok) del.push_back(static_cast<std::size_t>(r) * m.width + c);
        }
      for (std::size_t i : del) m.data[i] = 0;
      changed |= !del.empty();
    }
  }
  // Zhang-Suen leaves 2-px staircases on diagonals. Remove a pixel that sits in the corner of two
  // on 4-neighbours at a right angle while the three pixels opposite that corner are off: its
  // neighbours stay 8-connected without it, so topology and end points are kept. In place, so
  // each removal sees the previous ones.
  for (int r = 0; r < m.height; ++r)
    for (int c = 0; c < m.width; ++c) {
      if (!m.at(r, c)) continue;
      ring_neighbours(m, r, c, nb);
      // Corner (a, b) with a, b orthogonal ring indices; opposite = the three ring cells
      // centred on the direction opposite their diagonal.
      for (int a = 0; a < 8; a += 2) {
        const int b = (a + 2) % 8, o = (a + 5) % 8;  // e.g. N, E -> opposite SW (S, SW, W)
        if (nb[a] && nb[b] && !nb[(o + 7) % 8] && !nb[o] && !nb[(o + 1) % 8]) {
          m.at(r, c) = 0;
          break;
        }
      }
    }
  return m;
}

double skeleton_length_px(const BinaryMask& s) {
  auto at = [&](int r, int c) {
    return r >= 0 && r < s.height && c >= 0 && c < s.width && s.at(r, c) != 0;
  };
  double len = 0;
  const double diag = std::sqrt(2.0);
  for (int r = 0; r < s.height; ++r)
    for (int c = 0; c < s.width; ++c) {
      if (!s.at(r, c)) continue;
      if (at(r, c + 1)) len += 1;
      if (at(r + 1, c)) len += 1;
      if (at(r + 1, c + 1) && !at(r, c + 1) && !at(r + 1, c)) len += diag;
      if (at(r + 1, c - 1) && !at(r, c - 1) && !at(r + 1, c)) len += diag;
    }
  return len;
}

BinaryMask prune_spurs(const BinaryMask& s, double max_length_px) {
  BinaryMask out(s.width, s.height);
  for (std::size_t i = 0; i < s.data.size(); ++i) out.data[i] = s.data[i] ? 1 : 0;
  if (!(max_length_px > 0) || s.data.empty()) return out;
  const int W = s.width, H = s.height;
  auto idx = [W](int r, int c) { return static_cast<std::size_t>(r) * W + c; };
  auto on = [&](int r, int c) { return r >= 0 && r < H && c >= 0 && c < W && out.at(r, c); };
  // Branch pixels (>= 3 neighbour runs, as count_junctions) and end points (a single run).
  std::vector<std::uint8_t> branch(s.data.size(), 0), near_branch(s.data.size(), 0);
  std::vector<std::pair<int, int>> ends;
  int nb[8];
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      if (!out.at(r, c)) continue;
      ring_neighbours(out, r, c, nb);
      const int runs = ring_runs(nb);
      if (runs >= 3) branch[idx(r, c)] = 1;
      else if (runs == 1) ends.emplace_back(r, c);
    }
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c)
      if (branch[idx(r, c)])
        for (int k = 0; k < 8; ++k)
          if (on(r + kDr[k], c + kDc[k])) near_branch[idx(r + kDr[k], c + kDc[k])] = 1;
  // Walk from each end point until a pixel next to a branch pixel: that walk is a spur. A walk
  // that ends elsewhere (another end point, a fork without branch pixels) is no spur.
  const double diag = std::sqrt(2.0);
  std::vector<std::uint8_t> seen(s.data.size(), 0), remove(s.data.size(), 0);
  std::vector<std::size_t> path;
  for (auto [r, c] : ends) {
    if (seen[idx(r, c)]) continue;  // the far end of a free-standing line already walked
    path.clear();
    double length = 0;
    bool spur = false;
    for (;;) {
      seen[idx(r, c)] = 1;
      path.push_back(idx(r, c));
      if (near_branch[idx(r, c)]) {
        spur = true;
        length += 1;  // the step onto the junction
        break;
      }
      // Unvisited neighbours; 4-neighbours first (a diagonal one beside a 4-neighbour is the
      // same run, and joins the walk).
      int next = -1;
      for (int k : {0, 2, 4, 6, 1, 3, 5, 7}) {
        const int rr = r + kDr[k], cc = c + kDc[k];
        if (!on(rr, cc) || seen[idx(rr, cc)]) continue;
        if (next < 0) next = k;
        else if (!(k & 1) || std::abs(next - k) == 1 || (next == 0 && k == 7)) {
          seen[idx(rr, cc)] = 1;  // the same run: part of the walk
          path.push_back(idx(rr, cc));
        } else {
          next = -2;  // a fork without branch pixels: stop, no spur
          break;
        }
      }
      if (next < 0) break;
      length += (next & 1) ? diag : 1.0;
      r += kDr[next];
      c += kDc[next];
    }
    if (spur && length < max_length_px)
      for (std::size_t i : path) remove[i] = 1;
  }
  for (std::size_t i = 0; i < out.data.size(); ++i)
    if (remove[i]) out.data[i] = 0;
  return out;
}

BinaryMask thin_padded(const BinaryMask& m, int pad, double spur_px) {
  pad = std::max(0, pad);
  if (spur_px > 0) pad = std::max(pad, static_cast<int>(std::ceil(spur_px)) + 4);
  BinaryMask big(m.width + 2 * pad, m.height + 2 * pad);
  for (int r = 0; r < big.height; ++r)
    for (int c = 0; c < big.width; ++c)
      big.at(r, c) = m.at(std::clamp(r - pad, 0, m.height - 1), std::clamp(c - pad, 0, m.width - 1));
  BinaryMask t = zhang_suen_thin(big), out(m.width, m.height);
  if (spur_px > 0) t = prune_spurs(t, spur_px);
  for (int r = 0; r < m.height; ++r)
    for (int c = 0; c < m.width; ++c) out.at(r, c) = t.at(r + pad, c + pad);
  return out;
}

}  // namespace mapprior
