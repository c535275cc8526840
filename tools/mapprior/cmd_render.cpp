// mapprior render IN --out DIR: a whole map source as DIR/overview.png and DIR/map.tif
// (+ DIR/route.geojson with --route-chain).
#include <iostream>
#include <memory>

#include "commands.h"
#include "mapprior/data/map_source.h"

namespace mapprior::cli {

void register_render(CLI::App& app, Registry& reg) {
  struct Args {
    std::string input, out;
    RenderOptions opt;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "render",
      "Render a whole map source (SUMO .net.xml, OpenStreetMap .osm, nuScenes map-expansion "
      ".json, 6-band GeoTIFF) as DIR/overview.png (class colours) and DIR/map.tif (6 uint8 "
      "bands, 0/255, georeferenced)");
  cmd->add_option("input", a->input, "Map source file")->required();
  cmd->add_option("--out,-o", a->out, "Output directory (created if missing)")->required();
  cmd->add_option("--resolution", a->opt.read.resolution, "Metres per pixel")
      ->capture_default_str();
  cmd->add_option("--margin", a->opt.read.margin, "Metres of empty border around the map")
      ->capture_default_str();
  cmd->add_flag("--rebuild-sidewalks", a->opt.read.rebuild_sidewalks,
                "SUMO nets: guess sidewalks and crossings with netconvert first (nets without "
                "sidewalks, like Bologna acosta/pasubio)");
  cmd->add_option("--max-side", a->opt.max_side, "Longest side of overview.png in pixels")
      ->capture_default_str();
  cmd->add_flag("--route-chain", a->opt.route_chain,
                "SUMO nets: also write DIR/route.geojson along the net's longest straight-on "
                "road chain (for eval realism, as along a generated strip)");
  cmd->add_option("--chain-max-turn", a->opt.chain.max_turn_deg,
                  "Road chain: the largest heading change (degrees) it takes at a junction")
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "Print a JSON summary (size, class fractions, timings)");
  reg.push_back({cmd, [a]() {
                   nlohmann::json j = render_map(a->input, a->out, a->opt);
                   if (a->json) std::cout << j.dump(2) << std::endl;
                   return 0;
                 }});
}

}  // namespace mapprior::cli
