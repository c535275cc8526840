#pragma once
// Realism of a generated map (issue 5): 192 x 192 windows cut along the route from the
// route-straightened view, compared with the held-out real windows (linear and RBF MMD, layout
// statistics), the seam score on the token grid of the map itself, per-stretch ("drift") figures
// every 5 km, and the real-vs-real floor (train against val) measured the same way.
//
//   RealismOptions opt;                                   // stride 96 m, 5 km stretches ...
//   RealismResult r = evaluate_realism("out/gen/map.tif", "", "data/ds", opt);  // route.geojson
//   beside std::cout << r.generated.linear_mmd << " vs floor " << r.floor.linear_mmd << "\n";
//   nlohmann::json j = to_json(r);                       // mmd_linear, mmd_rbf, stats, floor ...
#include "mapprior/core/layout_raster.h"
#include "mapprior/core/route.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/eval/metrics.h"
#include "mapprior/eval/window_compare.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace mapprior {

namespace fs = std::filesystem;

struct RealismOptions {
  double stride = 96;        // metres of route between the starts of consecutive windows
  double max_nodata = 0.05;  // skip windows with a larger unmapped fraction
  // No route: non-overlapping axis-aligned windows over the whole map (a rendered city, a
  // procedural net), keeping those with at least grid_min_drivable drivable area, as the dataset
  // does. No per-stretch figures then.
  bool grid = false;
  double grid_min_drivable = 0.05;
  // Give each window one of the 8 flips/rotations of the square (seeded), as every real window
  // has: straightened windows all run along the route, real ones at every angle.
  bool dihedral = true;
  // Route mode: instead of the straightened view, cut each window from the map itself, centred
  // on the route and turned by a seeded uniform angle, as the real windows are (centred on a road
  // pixel, any angle). Needs a strip at least window·√2 wide (136 m: generate --width 136) or
  // the corners are nodata.
  bool rotate = false;
  double segment_m = 5000;  // stretch of route for the drift figures (a last stretch shorter
                            // than half of this joins the one before)
  // Seam lines every token_px rows and columns of the map, from its first row and column (the
  // generator aligns the map origin to its token grid). 0 = the map's MAPPRIOR_TOKEN_PX tag,
  // else 16.
  int token_px = 0;
  // Train windows in the floor. 0 = as many as generated windows were cut (at most
  // compare.max_windows, at least 2), so the biased linear MMD carries the same Σ p(1 − p) / n
  // small-sample term in both; the unbiased figures do not depend on it.
  int floor_windows = 0;
  double smoothing = 20;         // metres: direction smoothing of the straightened view (strips.h)
  WindowCompareOptions compare;  // max_windows, seed, pool, sigma2, resolution, stats
  void check() const;            // throws InputError naming the option
};

// Windows cut from a map, 0/1 values (count x classes x size x size, plane-major).
struct CutWindows {
  int size_px = 0;
  std::vector<std::uint8_t> values;
  std::vector<double> centre_s;  // route mode: arc length of each window's centre, metres
  std::uint64_t skipped_nodata = 0, skipped_drivable = 0;
  std::uint64_t count() const {
    const std::size_t per = static_cast<std::size_t>(kNumClasses) * size_px * size_px;
    return per ? values.size() / per : 0;
  }
};

// Route mode: windows [s, s + size_px * resolution) of straighten(map, route) every
// options.stride metres from s = 0 while the window fits on the route; half width = half the
// window (options.rotate: the window of the same centre, turned). Values >=
// options.compare.stats.threshold are on. map.geo.resolution must equal options.compare.resolution.
CutWindows cut_route_windows(const LayoutRaster& map, const Route& route, int size_px,
                             const RealismOptions& options);
// Grid mode: windows at columns and rows 0, size_px, 2 size_px ... that fit in the map.
CutWindows cut_grid_windows(const LayoutRaster& map, int size_px, const RealismOptions& options);

struct RealismSegment {
  double s0 = 0, s1 = 0;    // metres along the route
  GroupComparison windows;  // the windows centred in [s0, s1) against the real val windows
  SeamStats seams;          // map pixels within half a window of the route, nearest to [s0, s1)
};

struct RealismResult {
  std::string mode;      // "route" or "grid"
  std::string cut;       // "straightened", "rotated" (RealismOptions::rotate) or "grid"
  bool dihedral = true;  // windows got a seeded flip/rotation of the square
  double route_length_m = 0;
  int token_px = 16;
  std::uint64_t skipped_nodata = 0, skipped_drivable = 0;
  WindowComparison generated;            // real = val windows, generated = the cut windows
  WindowComparison floor;                // real = val windows, generated = a train subsample
  SeamStats seams;                       // the whole map, seam lines every token_px
  std::vector<RealismSegment> segments;  // route mode
};

// In-memory form: route may be null only with options.grid. val and train are the held-out and
// training windows of one dataset.
RealismResult evaluate_realism(const LayoutRaster& map, const Route* route,
                               const WindowDataset& train, const WindowDataset& val,
                               const RealismOptions& options = {});
// Reads the 6-band GeoTIFF map, the route (route_path, else route.geojson beside the map; none
// with options.grid) and data_dir/train.mpw, data_dir/val.mpw. Throws InputError: map missing or
// not 6 bands, no route, route shorter than one window, dataset missing, no usable window.
RealismResult evaluate_realism(const fs::path& map_path, const fs::path& route_path,
                               const fs::path& data_dir, const RealismOptions& options = {});

// Keys: mmd_linear, mmd_linear_unbiased, mmd_rbf, rbf, stats {generated, real}, seam_score,
// seam_border, seam_interior, token_px, floor {mmd_linear, mmd_linear_unbiased, mmd_rbf, rbf,
// stats {train, val}, windows {train, val}}, per_5km [...], windows {generated, real, skipped_*},
// mode, cut, dihedral, route_length_m.
nlohmann::json to_json(const RealismResult& r);

}  // namespace mapprior
