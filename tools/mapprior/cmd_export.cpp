// mapprior export --in MAP.tif [--route ROUTE.geojson] --formats geotiff,png,gif,gltf --out DIR
#include <iostream>
#include <memory>

#include "commands.h"
#include "mapprior/core/log.h"
#include "mapprior/io/export.h"

namespace mapprior::cli {

void register_export(CLI::App& app, Registry& reg) {
  struct Args {
    std::string input, route, out;
    ExportOptions opt;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "export",
      "Write a 6-band map GeoTIFF as GeoTIFF layers, PNG strips along a route (tiles without "
      "one) plus overview.png, an animated GIF fly-through, glTF road meshes (.glb) and vector "
      "layers. All outputs appear together or not at all.");
  cmd->add_option("--in", a->input, "Map: a 6-band GeoTIFF (mapprior render / generate)")
      ->required();
  cmd->add_option("--route", a->route,
                  "Route: GeoJSON LineString (map CRS, or lon/lat) or GPX track");
  cmd->add_option("--formats", a->opt.formats,
                  "Comma-separated: geotiff, png, gif, gltf, gpkg, geojson")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--out,-o", a->out, "Output directory (created if missing)")->required();
  cmd->add_option("--stem", a->opt.stem, "File name stem of map files")->capture_default_str();
  cmd->add_flag("--separate", a->opt.geotiff.separate, "GeoTIFF: one file per class");
  cmd->add_flag("--cog", a->opt.geotiff.cog, "GeoTIFF: Cloud-Optimized GeoTIFF");
  cmd->add_option("--strip-length", a->opt.strips.strip_length,
                  "PNG: metres of route per strip (tile side without a route)")
      ->capture_default_str();
  cmd->add_option("--frame-step", a->opt.gif.frame_step, "GIF: metres between frames")
      ->capture_default_str();
  cmd->add_option("--frame-delay", a->opt.gif.frame_delay_cs,
                  "GIF: frame delay in hundredths of a second")
      ->capture_default_str();
  cmd->add_option("--max-frames", a->opt.gif.max_frames,
                  "GIF: at most this many frames (evenly subsampled)")
      ->capture_default_str();
  cmd->add_option("--frame-size", a->opt.gif.frame_size, "GIF: frame side in pixels")
      ->capture_default_str();
  cmd->add_option("--tile-size", a->opt.gltf.tile_size, "glTF: metres per tile node")
      ->capture_default_str();
  cmd->add_option("--simplify", a->opt.gltf.simplify_tolerance,
                  "glTF: outline simplification tolerance in metres")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "Print a JSON report (files, bytes, seconds) to stdout");
  reg.push_back({cmd, [a]() {
                   ExportReport r = export_files(a->input, a->route, a->out, a->opt);
                   if (a->json) std::cout << r.to_json().dump(2) << std::endl;
                   log::info() << "exported " << r.files.size() << " output(s) to " << a->out;
                   return 0;
                 }});
}

}  // namespace mapprior::cli
