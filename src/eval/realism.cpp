#include "mapprior/eval/realism.h"

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/io/geotiff.h"
#include "mapprior/io/route_io.h"
#include "mapprior/io/strips.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mapprior {

namespace {

constexpr int kDefaultTokenPx = 16;  // DESIGN §1: 16 px = 8 m per token

nlohmann::json opt(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

std::uint64_t mix(std::uint64_t z) {  // SplitMix64 finaliser: a seeded hash of a window index
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Appends window `src` (n x n planes of the map's class values, with its valid mask) binarised,
// after dihedral transform t (t & 3 quarter turns counter-clockwise, then a left-right mirror
// when t & 4).
void append_window(const LayoutRaster& src, int t, int threshold, std::vector<std::uint8_t>& out) {
  const int n = src.width();
  const std::size_t base = out.size();
  out.resize(base + static_cast<std::size_t>(kNumClasses) * n * n, 0);
  for (int c = 0; c < kNumClasses; ++c) {
    std::uint8_t* dst = out.data() + base + static_cast<std::size_t>(c) * n * n;
    for (int r = 0; r < n; ++r)
      for (int x = 0; x < n; ++x) {
        int sr = r, sc = (t & 4) ? n - 1 - x : x;  // undo the mirror, then the quarter turns
        for (int k = 0; k < (t & 3); ++k) {        // a ccw turn maps (r, c) -> (n-1-c, r)
          const int pr = sr;
          sr = sc;
          sc = n - 1 - pr;
        }
        dst[static_cast<std::size_t>(r) * n + x] =
            src.is_valid(sr, sc) && src.at(c, sr, sc) >= threshold ? 1 : 0;
      }
  }
}

void check_resolution(const LayoutRaster& map, const RealismOptions& o) {
  if (std::abs(map.geo.resolution - o.compare.resolution) > 1e-9)
    throw InputError("the map is " + std::to_string(map.geo.resolution) + " m/px but the real " +
                     "windows are " + std::to_string(o.compare.resolution) +
                     " m/px; resample the map first (gdalwarp -tr)");
}

// A size x size window centred on `centre` (metres), its rows turned by `angle` (radians,
// counter-clockwise) from east; nearest-neighbour, so binary classes stay binary; pixels off the
// map are nodata.
LayoutRaster rotated_window(const LayoutRaster& map, const Vec2& centre, double angle, int size,
                            double res) {
  LayoutRaster w(size, size, GeoReference::local(0, 0, res));
  w.valid().assign(w.plane_size(), 0);
  const double ca = std::cos(angle), sa = std::sin(angle), half = size / 2.0;
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) {
      const double dx = (c + 0.5 - half) * res, dy = (half - r - 0.5) * res;
      const Vec2 p = centre + Vec2(ca * dx - sa * dy, sa * dx + ca * dy);
      const Eigen::Vector2d px = map.geo.world_to_pixel(p.x(), p.y());
      const int mc = static_cast<int>(std::floor(px.x())),
                mr = static_cast<int>(std::floor(px.y()));
      if (mc < 0 || mr < 0 || mc >= map.width() || mr >= map.height() || !map.is_valid(mr, mc))
        continue;
      const std::size_t i = static_cast<std::size_t>(r) * size + c;
      w.valid()[i] = 1;
      for (int k = 0; k < kNumClasses; ++k)
        w.plane(k)[i] = map.plane(k)[static_cast<std::size_t>(mr) * map.width() + mc];
    }
  return w;
}

double unmapped_fraction(const LayoutRaster& w) {
  if (w.valid().empty()) return 0.0;
  const auto off = std::count(w.valid().begin(), w.valid().end(), std::uint8_t{0});
  return static_cast<double>(off) / static_cast<double>(w.plane_size());
}

int token_px_of(const LayoutRaster& map, const RealismOptions& o) {
  if (o.token_px > 0) return o.token_px;
  auto it = map.metadata.find("MAPPRIOR_TOKEN_PX");
  if (it == map.metadata.end()) return kDefaultTokenPx;
  try {
    std::size_t used = 0;
    const int v = std::stoi(it->second, &used);
    if (used == it->second.size() && v > 0) return v;
  } catch (const std::exception&) {
  }
  throw InputError("the map's MAPPRIOR_TOKEN_PX tag is '" + it->second +
                   "', not a positive whole number of pixels; give --token-px");
}

// Stretch of each map pixel: the index of the stretch of route nearest to it, for pixels within
// `radius` metres of the route; -1 elsewhere. The route is walked in pieces of at most 8 m, each
// scanning only the pixels of its box grown by the radius.
std::vector<std::int16_t> stretch_labels(const LayoutRaster& map, const Route& route, double radius,
                                         const std::vector<double>& starts) {
  const int W = map.width(), H = map.height();
  std::vector<std::int16_t> label(map.plane_size(), -1);
  std::vector<float> best(map.plane_size(), std::numeric_limits<float>::infinity());
  const double res = map.geo.resolution, r2 = radius * radius;
  const double L = route.length();
  const int pieces = std::max(1, static_cast<int>(std::ceil(L / 8.0)));
  for (int k = 0; k < pieces; ++k) {
    const double sa = L * k / pieces, sb = L * (k + 1) / pieces;
    const Vec2 a = route.point_at(sa), b = route.point_at(sb), ab = b - a;
    const double len2 = ab.squaredNorm();
    auto pa =
        map.geo.world_to_pixel(std::min(a.x(), b.x()) - radius, std::max(a.y(), b.y()) + radius);
    auto pb =
        map.geo.world_to_pixel(std::max(a.x(), b.x()) + radius, std::min(a.y(), b.y()) - radius);
    const int c0 = std::max(0, static_cast<int>(std::floor(pa.x())));
    const int r0 = std::max(0, static_cast<int>(std::floor(pa.y())));
    const int c1 = std::min(W - 1, static_cast<int>(std::floor(pb.x())));
    const int r1 = std::min(H - 1, static_cast<int>(std::floor(pb.y())));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        const std::size_t i = static_cast<std::size_t>(r) * W + c;
        if (!map.is_valid(r, c)) continue;
        const Vec2 q(map.geo.origin_x + (c + 0.5) * res, map.geo.origin_y - (r + 0.5) * res);
        const double u = len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        const double d2 = (q - (a + ab * u)).squaredNorm();
        if (d2 > r2 || d2 >= best[i]) continue;
        best[i] = static_cast<float>(d2);
        const double s = sa + u * (sb - sa);
        const auto g = std::upper_bound(starts.begin(), starts.end(), s) - starts.begin() - 1;
        label[i] = static_cast<std::int16_t>(std::max<std::ptrdiff_t>(0, g));
      }
  }
  return label;
}

}  // namespace

void RealismOptions::check() const {
  if (!(stride >= 1.0)) throw InputError("--stride must be >= 1 m, got " + std::to_string(stride));
  if (!(max_nodata >= 0.0 && max_nodata <= 1.0))
    throw InputError("--max-nodata must be in [0, 1], got " + std::to_string(max_nodata));
  if (!(grid_min_drivable >= 0.0 && grid_min_drivable <= 1.0))
    throw InputError("--min-drivable must be in [0, 1], got " + std::to_string(grid_min_drivable));
  if (!(segment_m >= 100.0))
    throw InputError("--segment must be >= 100 m, got " + std::to_string(segment_m));
  if (token_px < 0) throw InputError("--token-px must be >= 0 (0 = from the map)");
  if (floor_windows < 0 || floor_windows == 1)
    throw InputError("--floor-windows must be 0 (as many as generated) or >= 2");
  if (!(smoothing >= 0.0)) throw InputError("direction smoothing must be >= 0 m");
  compare.check();
}

CutWindows cut_route_windows(const LayoutRaster& map, const Route& route, int size_px,
                             const RealismOptions& o) {
  o.check();
  check_resolution(map, o);
  const double side = size_px * o.compare.resolution;  // metres
  if (route.length() + 1e-9 < side)
    throw InputError("the route is " + std::to_string(route.length()) +
                     " m long, shorter than one " + std::to_string(side) + " m window");
  StripOptions so;
  so.half_width = side / 2;
  so.resolution = o.compare.resolution;
  so.smoothing = o.smoothing;
  so.strip_length = side;
  CutWindows out;
  out.size_px = size_px;
  std::uint64_t k = 0;
  for (double s0 = 0; s0 + side <= route.length() + 1e-9; s0 += o.stride, ++k) {
    const std::uint64_t h = mix(o.compare.seed * 0x100000001B3ull + k);
    LayoutRaster w =
        o.rotate ? rotated_window(map, route.point_at(s0 + side / 2),
                                  (h >> 11) * 0x1.0p-53 * 2 * M_PI, size_px, o.compare.resolution)
                 : straighten(map, route, s0, s0 + side, so);
    if (w.width() != size_px || w.height() != size_px)
      throw InputError("straightened window is " + std::to_string(w.width()) + "x" +
                       std::to_string(w.height()) + " px, expected " + std::to_string(size_px));
    if (unmapped_fraction(w) > o.max_nodata) {
      ++out.skipped_nodata;
      continue;
    }
    const int t = o.dihedral ? static_cast<int>(h & 7) : 0;
    append_window(w, t, o.compare.stats.threshold, out.values);
    out.centre_s.push_back(s0 + side / 2);
  }
  return out;
}

CutWindows cut_grid_windows(const LayoutRaster& map, int size_px, const RealismOptions& o) {
  o.check();
  check_resolution(map, o);
  CutWindows out;
  out.size_px = size_px;
  std::uint64_t k = 0;
  const int drivable = static_cast<int>(LayoutClass::kDrivable);
  for (int y = 0; y + size_px <= map.height(); y += size_px)
    for (int x = 0; x + size_px <= map.width(); x += size_px, ++k) {
      LayoutRaster w = map.crop(x, y, size_px, size_px);
      if (unmapped_fraction(w) > o.max_nodata) {
        ++out.skipped_nodata;
        continue;
      }
      std::size_t on = 0;
      for (int r = 0; r < size_px; ++r)
        for (int c = 0; c < size_px; ++c)
          on += w.is_valid(r, c) && w.at(drivable, r, c) >= o.compare.stats.threshold;
      if (static_cast<double>(on) < o.grid_min_drivable * w.plane_size()) {
        ++out.skipped_drivable;
        continue;
      }
      const int t =
          o.dihedral ? static_cast<int>(mix(o.compare.seed * 0x100000001B3ull + k) & 7) : 0;
      append_window(w, t, o.compare.stats.threshold, out.values);
    }
  return out;
}

RealismResult evaluate_realism(const LayoutRaster& map, const Route* route,
                               const WindowDataset& train, const WindowDataset& val,
                               const RealismOptions& o) {
  o.check();
  if (!route && !o.grid)
    throw InputError("realism: no route; give one, or use grid mode for a map without a route");
  for (const WindowDataset* d : {&train, &val})
    if (d->classes() != kNumClasses || d->height() != d->width())
      throw InputError(d->path().string() + ": windows are " + std::to_string(d->classes()) +
                       " x " + std::to_string(d->height()) + " x " + std::to_string(d->width()) +
                       ", expected 6 square class planes");
  if (train.height() != val.height())
    throw InputError(train.path().string() + " and " + val.path().string() +
                     " hold windows of different sizes");
  const int size_px = val.height();
  RealismResult r;
  r.mode = route && !o.grid ? "route" : "grid";
  r.cut = r.mode == "grid" ? "grid" : o.rotate ? "rotated" : "straightened";
  r.dihedral = o.dihedral;
  r.token_px = token_px_of(map, o);

  CutWindows cut = r.mode == "route" ? cut_route_windows(map, *route, size_px, o)
                                     : cut_grid_windows(map, size_px, o);
  r.skipped_nodata = cut.skipped_nodata;
  r.skipped_drivable = cut.skipped_drivable;
  const std::uint64_t n = cut.count();
  log::info() << "cut " << n << " windows of " << size_px << " px (" << cut.skipped_nodata
              << " skipped for nodata"
              << (r.mode == "grid" ? ", " + std::to_string(cut.skipped_drivable) +
                                         " for too little drivable area"
                                   : "")
              << ")";
  if (n < 2)
    throw InputError("only " + std::to_string(n) + " window(s) of the map have at most " +
                     std::to_string(static_cast<int>(o.max_nodata * 100)) + "% nodata" +
                     (r.mode == "grid" ? " and enough drivable area" : " along the route") +
                     "; need at least 2 (is the route on the map, in its CRS?)");

  WindowSet gen = WindowSet::of(cut.values, kNumClasses, size_px, size_px, "generated windows");
  std::vector<double> starts;  // stretch starts, metres
  if (r.mode == "route") {
    r.route_length_m = route->length();
    const int count = std::max(1, static_cast<int>(std::ceil(route->length() / o.segment_m - 0.5)));
    for (int g = 0; g < count; ++g) starts.push_back(g * o.segment_m);
    for (double s : cut.centre_s)
      gen.groups.push_back(
          static_cast<int>(std::upper_bound(starts.begin(), starts.end(), s) - starts.begin() - 1));
  }
  const WindowSet real = WindowSet::of(val);
  log::info() << "comparing " << n << " generated windows with " << val.size() << " real ("
              << val.path().string() << ")";
  r.generated = compare_windows(real, gen, o.compare);

  std::uint64_t floor_n = o.floor_windows > 0 ? static_cast<std::uint64_t>(o.floor_windows) : n;
  if (o.compare.max_windows > 0)
    floor_n = std::min<std::uint64_t>(floor_n, static_cast<std::uint64_t>(o.compare.max_windows));
  floor_n = std::max<std::uint64_t>(2, std::min<std::uint64_t>(floor_n, train.size()));
  const WindowSet floor_set =
      WindowSet::of(train).subset(subsample_indices(train.size(), floor_n, o.compare.seed + 2));
  log::info() << "floor: " << floor_n << " train windows against the same real windows";
  r.floor = compare_windows(real, floor_set, o.compare);

  const SeamLines seams = SeamLines::every(r.token_px, map.height(), map.width());
  const std::uint8_t* valid = map.valid().empty() ? nullptr : map.valid().data();
  if (r.mode == "route") {
    const double half = size_px * o.compare.resolution / 2;
    const std::vector<std::int16_t> labels = stretch_labels(map, *route, half, starts);
    const int count = static_cast<int>(starts.size());
    // The whole map in one pass: label 0 for every valid pixel, then the stretches.
    r.seams = seam_stats(map.data().data(), map.height(), map.width(), valid, seams);
    std::vector<SeamStats> by = seam_stats_by_label(map.data().data(), map.height(), map.width(),
                                                    valid, seams, labels.data(), count);
    for (int g = 0; g < count; ++g) {
      RealismSegment seg;
      seg.s0 = starts[g];
      seg.s1 = g + 1 < count ? starts[g + 1] : route->length();
      if (g < static_cast<int>(r.generated.groups.size())) seg.windows = r.generated.groups[g];
      seg.seams = by[g];
      r.segments.push_back(seg);
    }
  } else {
    r.seams = seam_stats(map.data().data(), map.height(), map.width(), valid, seams);
  }
  return r;
}

RealismResult evaluate_realism(const fs::path& map_path, const fs::path& route_path,
                               const fs::path& data_dir, const RealismOptions& o) {
  o.check();
  std::error_code ec;
  if (!fs::is_regular_file(map_path, ec))
    throw InputError(map_path.string() +
                     ": no such map; give the generated map.tif "
                     "(mapprior generate --out DIR writes DIR/map.tif)");
  for (const char* f : {"val.mpw", "train.mpw"})
    if (!fs::is_regular_file(data_dir / f, ec))
      throw InputError(data_dir.string() + ": no " + f +
                       "; give the dataset directory "
                       "(mapprior dataset build --out D writes D/train.mpw and D/val.mpw)");
  LayoutRaster map = read_geotiff(map_path);
  Route route;
  bool have_route = false;
  if (!route_path.empty()) {
    route = read_route(route_path, map.geo);
    have_route = true;
  } else if (!o.grid) {
    const fs::path beside = map_path.parent_path() / "route.geojson";
    if (!fs::is_regular_file(beside, ec))
      throw InputError(map_path.string() +
                       ": no route: give --route ROUTE.geojson, put "
                       "route.geojson beside the map (generate writes one), or use --grid to "
                       "cut axis-aligned windows instead");
    route = read_route(beside, map.geo);
    have_route = true;
  }
  WindowDataset train(data_dir / "train.mpw"), val(data_dir / "val.mpw");
  return evaluate_realism(map, have_route && !o.grid ? &route : nullptr, train, val, o);
}

nlohmann::json to_json(const RealismResult& r) {
  nlohmann::json j;
  j["mode"] = r.mode;
  j["cut"] = r.cut;
  j["dihedral"] = r.dihedral;
  j["route_length_m"] =
      r.mode == "route" ? nlohmann::json(r.route_length_m) : nlohmann::json(nullptr);
  j["mmd_linear"] = r.generated.linear_mmd;
  j["mmd_linear_unbiased"] = r.generated.linear_mmd_unbiased;
  j["mmd_rbf"] = r.generated.rbf.mmd2;
  j["rbf"] = to_json(r.generated.rbf);
  j["stats"] = {{"generated", to_json(r.generated.generated_stats)},
                {"real", to_json(r.generated.real_stats)}};
  j["seam_score"] = opt(r.seams.score());
  j["seam_border"] = opt(r.seams.border_mean());
  j["seam_interior"] = opt(r.seams.interior_mean());
  j["token_px"] = r.token_px;
  j["floor"] = {
      {"mmd_linear", r.floor.linear_mmd},
      {"mmd_linear_unbiased", r.floor.linear_mmd_unbiased},
      {"mmd_rbf", r.floor.rbf.mmd2},
      {"rbf", to_json(r.floor.rbf)},
      {"stats",
       {{"train", to_json(r.floor.generated_stats)}, {"val", to_json(r.floor.real_stats)}}},
      {"windows", {{"train", r.floor.generated_windows}, {"val", r.floor.real_windows}}}};
  nlohmann::json seg = nlohmann::json::array();
  for (const RealismSegment& s : r.segments) {
    nlohmann::json e;
    e["s0_m"] = s.s0;
    e["s1_m"] = s.s1;
    e["windows"] = s.windows.windows;
    e["mmd_linear"] = opt(s.windows.linear_mmd);
    e["mmd_linear_unbiased"] = opt(s.windows.linear_mmd_unbiased);
    e["mmd_rbf"] = s.windows.rbf ? nlohmann::json(s.windows.rbf->mmd2) : nlohmann::json(nullptr);
    e["seam_score"] = opt(s.seams.score());
    e["seam_border"] = opt(s.seams.border_mean());
    e["seam_interior"] = opt(s.seams.interior_mean());
    e["stats"] = to_json(s.windows.stats);
    seg.push_back(e);
  }
  j["per_5km"] = seg;
  j["windows"] = {{"generated", r.generated.generated_windows},
                  {"real", r.generated.real_windows},
                  {"skipped_nodata", r.skipped_nodata},
                  {"skipped_drivable", r.skipped_drivable}};
  return j;
}

}  // namespace mapprior
