// mapprior eval: metrics of DESIGN §7.
//   eval stats MAP [--seam-every N]          layout statistics of a map (GeoTIFF or any source)
//   eval compare --real A.mpw --generated B.mpw   linear + RBF MMD and statistics of both sets
//   eval realism --generated DIR/map.tif --data D  (cmd_eval_realism.cpp)
// `eval` is a parent command; each subcommand lives in its own register function below, so more
// (recon, realism, refine) can be added beside them.
#include <iomanip>
#include <iostream>
#include <memory>

#include "commands.h"
#include "mapprior/data/map_source.h"
#include "mapprior/eval/metrics.h"
#include "mapprior/eval/window_compare.h"

namespace mapprior::cli {

void add_layout_stats_options(CLI::App* cmd, LayoutStatsOptions& stats) {
  cmd->add_option("--spur-prune", stats.spur_prune_m,
                  "Junctions and road length: prune skeleton spurs shorter than this (m; 0 = off)")
      ->capture_default_str();
  cmd->add_option("--fill-holes", stats.fill_holes_m2,
                  "Junctions and road length: fill drivable holes up to this many m² (0 = off)")
      ->capture_default_str();
}

namespace {

void print_stats(const LayoutStats& s, const std::string& indent = "") {
  auto o = [](const std::optional<double>& v) {
    std::ostringstream ss;
    if (v) ss << std::setprecision(4) << *v; else ss << "n/a";
    return ss.str();
  };
  std::cout << indent << "area            " << std::setprecision(4) << s.valid_km2() << " km²\n";
  for (int c = 0; c < kNumClasses; ++c)
    std::cout << indent << "  " << std::left << std::setw(14) << class_name(c) << std::right
              << std::fixed << std::setprecision(4) << s.area_fraction(c) << std::defaultfloat
              << "\n";
  std::cout << indent << "road            " << s.road_km << " km (drivable skeleton)\n"
            << indent << "components/km²  " << o(s.components_per_km2()) << "\n"
            << indent << "junctions/km    " << o(s.junctions_per_km()) << "\n"
            << indent << "divider km/km   " << o(s.divider_per_road_km()) << "\n"
            << indent << "crossings/km    " << o(s.crossings_per_km()) << "\n"
            << indent << "seam score      " << o(s.seam_score()) << "\n";
}

void register_eval_stats(CLI::App& eval, Registry& reg) {
  struct Args {
    std::string input;
    MapReadOptions read;
    LayoutStatsOptions stats;
    int seam_every = 0, seam_offset = 0;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = eval.add_subcommand(
      "stats",
      "Layout statistics of a map: class area fractions, drivable components per km², "
      "junctions, divider length and crossings per km of road, and the seam score");
  cmd->add_option("--in,input", a->input,
                  "Map: a 6-band GeoTIFF (e.g. a generated map) or any map source")
      ->required();
  cmd->add_option("--threshold", a->stats.threshold,
                  "A class value (0..255) at or above this is on")
      ->capture_default_str()
      ->check(CLI::Range(1, 255));
  add_layout_stats_options(cmd, a->stats);
  cmd->add_option("--seam-every", a->seam_every,
                  "Tile/window borders every N px (rows and columns) for the seam score; "
                  "0 = no seam score")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--seam-offset", a->seam_offset, "Pixel offset of the first border")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "Print JSON to stdout");
  reg.push_back({cmd, [a]() {
                   LayoutRaster r = read_map(a->input, a->read);
                   if (a->seam_every > 0)
                     a->stats.seams =
                         SeamLines::every(a->seam_every, r.height(), r.width(), a->seam_offset);
                   LayoutStats s = layout_stats(r, a->stats);
                   if (a->json) {
                     nlohmann::json j = to_json(s);
                     j["input"] = a->input;
                     j["width"] = r.width();
                     j["height"] = r.height();
                     j["resolution"] = r.geo.resolution;
                     std::cout << j.dump(2) << std::endl;
                   } else {
                     std::cout << a->input << ": " << r.width() << " x " << r.height()
                               << " px at " << r.geo.resolution << " m/px\n";
                     print_stats(s);
                   }
                   return 0;
                 }});
}

void register_eval_compare(CLI::App& eval, Registry& reg) {
  struct Args {
    std::string real, generated;
    WindowCompareOptions opt;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = eval.add_subcommand(
      "compare",
      "Compare generated windows with real ones: linear MMD (the paper's: ‖mean(X) − mean(Y)‖² "
      "on binarised windows, every window), RBF MMD² (unbiased, 4x average-pooled, median "
      "bandwidth) and layout statistics of both on a seeded subsample");
  cmd->add_option("--real", a->real, "Real (ground-truth) windows, .mpw")->required();
  cmd->add_option("--generated", a->generated, "Generated or predicted windows, .mpw")
      ->required();
  cmd->add_option("--max-windows", a->opt.max_windows,
                  "Windows per set for RBF MMD and statistics (0 = all)")
      ->capture_default_str();
  cmd->add_option("--seed", a->opt.seed, "Subsample seed")->capture_default_str();
  cmd->add_option("--pool", a->opt.pool, "RBF MMD average-pooling factor")->capture_default_str();
  cmd->add_option("--sigma2", a->opt.sigma2, "RBF bandwidth σ² (0 = median heuristic)")
      ->capture_default_str();
  cmd->add_option("--resolution", a->opt.resolution, "Metres per window pixel")
      ->capture_default_str();
  add_layout_stats_options(cmd, a->opt.stats);
  cmd->add_flag("--json", a->json, "Print JSON to stdout");
  reg.push_back({cmd, [a]() {
                   WindowComparison c = compare_windows(a->real, a->generated, a->opt);
                   if (a->json) {
                     nlohmann::json j = to_json(c);
                     j["real"] = a->real;
                     j["generated"] = a->generated;
                     std::cout << j.dump(2) << std::endl;
                   } else {
                     std::cout << "linear MMD  " << c.linear_mmd << "  (" << c.real_windows
                               << " real, " << c.generated_windows << " generated windows)\n"
                               << "RBF MMD²    " << c.rbf.mmd2 << "  (σ² " << c.rbf.sigma2
                               << ", " << c.rbf.n_real << " + " << c.rbf.n_generated
                               << " windows)\nreal:\n";
                     print_stats(c.real_stats, "  ");
                     std::cout << "generated:\n";
                     print_stats(c.generated_stats, "  ");
                   }
                   return 0;
                 }});
}

}  // namespace

void register_eval(CLI::App& app, Registry& reg) {
  auto* eval = app.add_subcommand("eval", "Metrics: layout statistics, MMD, IoU, ECE");
  eval->require_subcommand(1);
  register_eval_stats(*eval, reg);
  register_eval_compare(*eval, reg);
  register_eval_recon(*eval, reg);    // cmd_eval_recon.cpp
  register_eval_realism(*eval, reg);  // cmd_eval_realism.cpp
  register_eval_refine(*eval, reg);   // cmd_refine.cpp
  // More subcommands (refine) register here: declare
  // `void register_eval_<name>(CLI::App& eval, Registry& reg);` in commands.h, define it in its
  // own file, and call it on *eval.
}

}  // namespace mapprior::cli
