// mapprior eval realism --generated DIR/map.tif --data D [--route R.geojson | --grid] [--json]
// Windows along the generated strip against real val windows, the seam score, per-5-km drift,
// and the real-vs-real floor (eval/realism.h).
#include "mapprior/eval/realism.h"

#include <cstdio>
#include <iostream>
#include <memory>

#include "commands.h"

namespace mapprior::cli {

namespace {

std::string num(const std::optional<double>& v, const char* f = "%.4g") {
  if (!v) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, f, *v);
  return b;
}

void print_table(const RealismResult& r, const std::string& map) {
  const LayoutStats& g = r.generated.generated_stats;
  const LayoutStats& v = r.generated.real_stats;
  const LayoutStats& t = r.floor.generated_stats;
  std::printf("%s: %s mode (%s), %llu windows (%llu skipped for nodata", map.c_str(),
              r.mode.c_str(), r.cut.c_str(),
              static_cast<unsigned long long>(r.generated.generated_windows),
              static_cast<unsigned long long>(r.skipped_nodata));
  if (r.mode == "grid")
    std::printf(", %llu for little drivable area",
                static_cast<unsigned long long>(r.skipped_drivable));
  std::printf(")");
  if (r.mode == "route") std::printf(", route %.0f m", r.route_length_m);
  std::printf("\n\n%-26s %12s %12s\n", "", "generated", "floor");
  std::printf("%-26s %12s %12s\n", "", "vs val", "train vs val");
  std::printf("%-26s %12.4g %12.4g\n", "linear MMD", r.generated.linear_mmd, r.floor.linear_mmd);
  std::printf("%-26s %12.4g %12.4g\n", "linear MMD (unbiased)", r.generated.linear_mmd_unbiased,
              r.floor.linear_mmd_unbiased);
  std::printf("%-26s %12.4g %12.4g\n", "RBF MMD²", r.generated.rbf.mmd2, r.floor.rbf.mmd2);
  std::printf("%-26s %12llu %12llu\n", "windows",
              static_cast<unsigned long long>(r.generated.generated_windows),
              static_cast<unsigned long long>(r.floor.generated_windows));
  std::printf("\n%-26s %12s %12s %12s\n", "layout statistics", "generated", "real val",
              "real train");
  for (int c = 0; c < kNumClasses; ++c)
    std::printf("  %-24s %12.4f %12.4f %12.4f\n", class_name(c).c_str(), g.area_fraction(c),
                v.area_fraction(c), t.area_fraction(c));
  auto row = [](const char* name, const std::optional<double>& a, const std::optional<double>& b,
                const std::optional<double>& c) {
    std::printf("%-26s %12s %12s %12s\n", name, num(a).c_str(), num(b).c_str(), num(c).c_str());
  };
  row("components per km²", g.components_per_km2(), v.components_per_km2(), t.components_per_km2());
  row("junctions per road km", g.junctions_per_km(), v.junctions_per_km(), t.junctions_per_km());
  row("divider km per road km", g.divider_per_road_km(), v.divider_per_road_km(),
      t.divider_per_road_km());
  row("crossings per road km", g.crossings_per_km(), v.crossings_per_km(), t.crossings_per_km());
  std::printf("\nseam score %s (mean |Δp| %s across token borders every %d px, %s inside)\n",
              num(r.seams.score()).c_str(), num(r.seams.border_mean()).c_str(), r.token_px,
              num(r.seams.interior_mean()).c_str());
  if (!r.segments.empty()) {
    std::printf("\n%-16s %8s %12s %12s %12s %10s\n", "stretch (km)", "windows", "linear MMD",
                "unbiased", "RBF MMD²", "seam");
    for (const RealismSegment& s : r.segments) {
      char span[32];
      std::snprintf(span, sizeof span, "%.1f-%.1f", s.s0 / 1000, s.s1 / 1000);
      std::printf(
          "%-16s %8llu %12s %12s %12s %10s\n", span,
          static_cast<unsigned long long>(s.windows.windows), num(s.windows.linear_mmd).c_str(),
          num(s.windows.linear_mmd_unbiased).c_str(),
          num(s.windows.rbf ? std::optional<double>(s.windows.rbf->mmd2) : std::nullopt).c_str(),
          num(s.seams.score()).c_str());
    }
  }
}

}  // namespace

void register_eval_realism(CLI::App& eval, Registry& reg) {
  struct Args {
    std::string map, route, data;
    RealismOptions opt;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = eval.add_subcommand(
      "realism",
      "Realism of a generated map: 192 x 192 windows every --stride m along the "
      "route-straightened strip against the real val windows of --data (linear MMD, RBF MMD², "
      "layout statistics), the seam score on the map's token grid, the same per 5 km of route, "
      "and the floor: real train windows against the same val windows");
  cmd->add_option("--generated,--map", a->map, "The map: a 6-band GeoTIFF (generate's DIR/map.tif)")
      ->required();
  cmd->add_option("--data", a->data, "Dataset directory with train.mpw and val.mpw")->required();
  cmd->add_option("--route", a->route,
                  "Route: GeoJSON LineString or GPX (default: route.geojson beside the map)");
  cmd->add_flag("--grid", a->opt.grid,
                "No route: non-overlapping axis-aligned windows over the whole map, keeping "
                "those with at least --min-drivable drivable area (as the dataset does)");
  cmd->add_option("--stride", a->opt.stride, "Metres of route between window starts")
      ->capture_default_str();
  cmd->add_option("--max-nodata", a->opt.max_nodata, "Skip windows with more unmapped pixels")
      ->capture_default_str();
  cmd->add_option("--min-drivable", a->opt.grid_min_drivable,
                  "--grid: skip windows with less drivable area (fraction)")
      ->capture_default_str();
  cmd->add_flag("!--no-dihedral", a->opt.dihedral,
                "Keep every window in the route's direction (default: one of the 8 "
                "flips/rotations each, seeded, as the real windows have)");
  cmd->add_flag("--rotate", a->opt.rotate,
                "Cut each window from the map turned by a seeded random angle about its route "
                "point, like the real windows, instead of from the straightened view (needs a "
                "strip >= 136 m wide)");
  cmd->add_option("--segment", a->opt.segment_m, "Metres of route per drift stretch (per_5km)")
      ->capture_default_str();
  cmd->add_option("--token-px", a->opt.token_px,
                  "Seam lines every N px (0: the map's MAPPRIOR_TOKEN_PX tag, else 16)")
      ->capture_default_str();
  cmd->add_option("--floor-windows", a->opt.floor_windows,
                  "Train windows in the floor (0: as many as generated windows)")
      ->capture_default_str();
  cmd->add_option("--max-windows", a->opt.compare.max_windows,
                  "Windows per set for RBF MMD and statistics (0 = all)")
      ->capture_default_str();
  cmd->add_option("--seed", a->opt.compare.seed, "Subsample and orientation seed")
      ->capture_default_str();
  add_layout_stats_options(cmd, a->opt.compare.stats);
  cmd->add_flag("--json", a->json, "Print JSON to stdout");
  reg.push_back({cmd, [a]() {
                   RealismResult r = evaluate_realism(a->map, a->route, a->data, a->opt);
                   if (a->json) {
                     nlohmann::json j = to_json(r);
                     j["generated"] = a->map;
                     j["data"] = a->data;
                     std::cout << j.dump(2) << std::endl;
                   } else {
                     print_table(r, a->map);
                   }
                   return 0;
                 }});
}

}  // namespace mapprior::cli
