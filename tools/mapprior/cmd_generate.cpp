// mapprior generate: a perpetual map along a route with the frontier-expansion sampler, then
// every export. The models live in `model` (LibTorch) and the writers in `io` (GDAL); no library
// module links both, so this file composes them and holds no algorithm of its own.
//   mapprior generate --length 30km --route curvy --seed 7 --out DIR
//   -> DIR/map.tif, overview.png, strips/, flythrough.gif, map.glb, route.geojson, run.json
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.h"
#include "mapprior/core/atomic_file.h"
#include "mapprior/core/dir_cleanup.h"
#include "mapprior/core/classes.h"
#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/log.h"
#include "mapprior/core/procedural_route.h"
#include "mapprior/core/sketch.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/version.h"
#include "mapprior/io/export.h"
#include "mapprior/io/gdal_util.h"
#include "mapprior/io/map_spool.h"
#include "mapprior/io/route_io.h"
#ifdef MAPPRIOR_HAVE_MODEL
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/frontier_sampler.h"
#include "mapprior/model/omp_env.h"
#include "mapprior/model/route_guide.h"
#include "mapprior/model/sampler_trainer.h"
#endif

namespace mapprior::cli {

namespace {

struct GenerateArgs {
  std::string length = "30km";  // with km or m
  std::string route = "curvy";  // straight | curvy | FILE.geojson | FILE.gpx
  std::string origin;           // "lat,lon": georeferences the result (transverse Mercator there)
  std::string prior = (fs::path(MAPPRIOR_ASSETS_DIR) / "models" / "prior.safetensors").string();
  std::string sampler =
      (fs::path(MAPPRIOR_ASSETS_DIR) / "models" / "sampler-uncond.safetensors").string();
  std::string route_guide =
      (fs::path(MAPPRIOR_ASSETS_DIR) / "models" / "prior-codes.safetensors").string();
  std::string sketch_model =
      (fs::path(MAPPRIOR_ASSETS_DIR) / "models" / "sampler-sketch.safetensors").string();
  std::string follow_with = "sketch";  // sketch | codes | both
  std::string road_width = "auto";     // auto | narrow | medium | wide (width-coded sketch models)
  std::string out;
  bool unconditional = false;
  bool follow_route = false;  // the default; the flag only says so explicitly
  double min_drivable = 0.5;
  bool json = false;
  std::vector<std::string> formats = {"geotiff", "png", "gif", "gltf"};
#ifdef MAPPRIOR_HAVE_MODEL
  FrontierOptions frontier;
#endif
};

// "52.52,13.40" -> a transverse Mercator frame centred there. The false easting keeps CRS
// coordinates far from degree ranges, so read_route never mistakes metres for lon/lat.
GeoReference geo_from_origin(const std::string& origin) {
  GeoReference g;
  if (origin.empty()) return g;
  double lat = 0, lon = 0;
  char comma = 0;
  std::istringstream in(origin);
  std::string rest;
  if (!(in >> lat >> comma >> lon) || comma != ',' || (in >> rest) || !(lat >= -85 && lat <= 85) ||
      !(lon >= -180 && lon <= 180))
    throw InputError("--origin '" + origin + "': expected lat,lon in degrees, like 52.52,13.405");
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "+proj=tmerc +lat_0=%.9f +lon_0=%.9f +k=1 +x_0=500000 +y_0=0 +datum=WGS84 "
                "+units=m +no_defs",
                lat, lon);
  g.crs = buf;
  g.crs_offset = Eigen::Vector2d(500000.0, 0.0);
  return g;
}

#ifdef MAPPRIOR_HAVE_MODEL
// Before any model is loaded: the exports must fit on the disk.
void check_generate_resources(const Route& route, double width, const fs::path& out,
                              const ExportOptions& eo) {
  // The map streams to disk a tile at a time (MapSpool), so memory is not bounded by the
  // route's bounding box; GeoTIFF's 2^31 px a side is beyond kMaxRouteLength.
  const double res = kMetersPerPixel;
  const double mapped_px = route.length() / res * std::max(0.0, width) / res;
  char what[64];
  std::snprintf(what, sizeof what, "the outputs of a %.1f km map", route.length() / 1000);
  // Plus the spool the exports are read from (DEFLATE level 1: a little over the GeoTIFF).
  require_free_space(out, estimate_export_bytes(mapped_px, true, eo) +
                              static_cast<std::uint64_t>(0.3 * mapped_px), what);
}

void require_model(const std::string& path, const char* what, const char* train) {
  if (!fs::exists(path))
    throw ModelError(path + ": the " + std::string(what) + " weights do not exist; train them with `" +
                     train + "` and copy the run's .safetensors there, or pass --" +
                     (std::string(what) == "prior" ? "prior" : "sampler") + " FILE");
}

// The sampling temperature with the sketch when --temperature is not given. Adding weight 1.5
// times the sketch model's log-probabilities to the sampler's makes a product of two experts,
// sharper than either, and it drew about half the real share of crossings and stop lines.
// Chosen on 10 km routes measured against train windows: 1.25 with the plain sketch model
// (docs/realism.md, "Sampler and temperature (session 7)"), 1.5 with the width-coded one, whose
// specks the decoder's island removal now takes away ("Width-coded sketches (session 8)").
constexpr float kSketchTemperature = 1.5f;

int run_generate(const GenerateArgs& a, const CLI::Option* length_opt,
                 const CLI::Option* temperature_opt) {
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  nlohmann::json timings;
  auto t_all = Clock::now();

  // Inputs first: nothing is written until the route, options and models are known to be good.
  auto t = Clock::now();
  a.frontier.check();
  ExportOptions eo;
  eo.formats = a.formats;
  eo.check();
  if (a.out.empty()) throw InputError("--out: give an output directory");
  GeoReference geo = geo_from_origin(a.origin);
  Route route;
  std::string route_kind = a.route;
  const bool length_given = length_opt && length_opt->count() > 0;
  if (a.route == "straight" || a.route == "curvy") {
    const double len = parse_length(a.length);
    if (a.route == "straight") {
      route = straight_route(len);
    } else {
      CurvyRouteOptions co;
      co.seed = a.frontier.seed;
      route = curvy_route(len, co);
    }
  } else {
    if (!fs::exists(a.route))
      throw InputError("--route '" + a.route + "': not straight or curvy, and no such file; give "
                       "straight, curvy, a .geojson LineString or a .gpx track");
    route = read_route(a.route, geo);
    if (length_given) {
      const double len = parse_length(a.length);
      if (len < route.length()) {
        Polyline cut;
        for (std::size_t i = 0; i < route.points().size() && route.arc_lengths()[i] < len; ++i)
          cut.push_back(route.points()[i]);
        cut.push_back(route.point_at(len));
        route = Route(cut, a.route);
      }
    }
    route_kind = "file";
  }
  if (route.length() > kMaxRouteLength)
    throw InputError(
        a.route + ": the route is " + std::to_string(static_cast<long>(route.length() / 1000)) +
        " km, more than the limit of " + std::to_string(static_cast<long>(kMaxRouteLength / 1000)) +
        " km; cut it with --length or generate it in pieces");
  check_generate_resources(route, a.frontier.width, a.out, eo);
  timings["route_s"] = since(t);

  t = Clock::now();
  require_model(a.prior, "prior", "mapprior train prior --data D --out RUN");
  require_model(a.sampler, "sampler",
                "mapprior train sampler --mode uncond --prior P --data D --out RUN");
  VQAutoencoder prior = load_prior(a.prior);
  std::string mode;
  TokenTransformer sampler = load_sampler(a.sampler, &mode);
  if (mode != "uncond")
    throw ModelError(a.sampler + ": a '" + mode + "' sampler; generate runs the unconditional "
                     "sampler (--mode uncond) only so far");
  FrontierSampler fs(prior, sampler);  // ModelError when the codebooks differ
  const std::string prior_id = weights_id(a.prior), sampler_id = weights_id(a.sampler);
  // Models record the prior whose codes they learned; a decoder fine-tune keeps those codes.
  const std::vector<std::string> code_ids = prior_code_ids(a.prior);
  auto same_codes = [&](const std::string& id) {
    return std::find(code_ids.begin(), code_ids.end(), id) != code_ids.end();
  };
  if (a.follow_route && a.unconditional)
    throw InputError("--follow-route and --unconditional exclude each other; pass one");
  FrontierOptions frontier = a.frontier;
  frontier.follow_route = !a.unconditional;
  std::string guide_id, sketch_id;
  const bool use_sketch = frontier.follow_route && a.follow_with != "codes";
  const bool use_codes = frontier.follow_route && a.follow_with != "sketch";
  if (use_sketch && !(temperature_opt && temperature_opt->count() > 0))
    frontier.sampling.temperature = kSketchTemperature;
  if (a.road_width != "auto" && !use_sketch)
    throw InputError("--road-width " + a.road_width + " draws the route into the sketch, which " +
                     (a.unconditional ? std::string("--unconditional") : "--follow-with codes") +
                     " does not use; drop one of them");
  if (use_sketch) {
    require_model(a.sketch_model, "sketch model",
                  "mapprior train sampler --mode refine --preset sketch-widths --one-step --prior P --data D "
                  "--out RUN, or pass --follow-with codes");
    std::string sketch_mode;
    TokenTransformer sketch = load_sampler(a.sketch_model, &sketch_mode);
    // The refine trainer names its models "refine-" + preset + "-1step" (with --one-step).
    const std::string pre = "refine-", post = "-1step";
    const bool framed = sketch_mode.size() > pre.size() + post.size() &&
                        sketch_mode.compare(0, pre.size(), pre) == 0 &&
                        sketch_mode.compare(sketch_mode.size() - post.size(), post.size(), post) == 0;
    const std::string preset =
        framed ? sketch_mode.substr(pre.size(), sketch_mode.size() - pre.size() - post.size()) : "";
    if (!is_sketch_preset(preset))
      throw ModelError(a.sketch_model + ": a '" + sketch_mode + "' model, not the sketch model "
                       "(train sampler --mode refine --preset sketch-widths --one-step)");
    frontier.sketch_widths = preset == kSketchWidthsPreset;
    frontier.road_width = -1;
    for (int k = 0; k < kRoadWidthClasses; ++k)
      if (a.road_width == kRoadWidthNames[k]) frontier.road_width = k;
    if (frontier.road_width >= 0 && !frontier.sketch_widths)
      throw InputError("--road-width " + a.road_width + ": " + a.sketch_model + " draws every road "
                       "alike (a --preset sketch model); pass a --preset sketch-widths model or "
                       "leave --road-width at auto");
    auto card = read_safetensors_metadata(a.sketch_model);
    auto it = card.find(kCardKey);
    if (it != card.end()) {
      auto j = nlohmann::json::parse(it->second, nullptr, false);
      if (j.is_object() && j.contains("prior_id") && !same_codes(j["prior_id"]))
        throw ModelError(a.sketch_model + " was trained on prior " + j["prior_id"].get<std::string>() +
                         " but " + a.prior + " is " + prior_id +
                         "; pass the sketch model of this prior or --follow-with codes");
    }
    try {
      fs.set_sketch_model(sketch);
    } catch (const ModelError& e) {
      throw ModelError(a.sketch_model + ": " + e.what());
    }
    sketch_id = weights_id(a.sketch_model);
  }
  if (use_codes) {
    CodeStats cs = load_code_stats(a.route_guide);  // ModelError with the fix when missing
    if (!same_codes(cs.prior_id))
      throw ModelError(a.route_guide + " was measured on prior " + cs.prior_id + " but " + a.prior +
                       " is " + prior_id + "; remake it with `mapprior train route-guide --prior " +
                       a.prior + " --data D --out " + a.route_guide + "` or pass --unconditional");
    if (cs.drivable.size(0) != prior->config().codebook_size)
      throw ModelError(a.route_guide + ": code statistics for " +
                       std::to_string(cs.drivable.size(0)) + " codes, the prior has " +
                       std::to_string(prior->config().codebook_size));
    fs.set_route_guide(RouteGuide(std::move(cs), a.min_drivable));
    guide_id = weights_id(a.route_guide);
  }
  {
    // Codes mean different things in different priors, even with the same codebook size.
    auto card = read_safetensors_metadata(a.sampler);
    auto it = card.find(kCardKey);
    if (it != card.end()) {
      auto j = nlohmann::json::parse(it->second, nullptr, false);
      if (j.is_object() && j.contains("prior_id") && !same_codes(j["prior_id"]))
        log::warn() << a.sampler << " was trained on prior " << j["prior_id"].get<std::string>()
                    << " but " << a.prior << " is " << prior_id
                    << "; if that is another prior the map will be noise: pass the prior it was "
                       "trained with";
    }
  }
  timings["load_s"] = since(t);
  // A failed or interrupted run leaves no --out directory it made (export_map cleans its own).
  RemoveIfEmpty cleanup(a.out);
  ensure_writable_dir(a.out);
  // The first Ctrl-C stops sampling, decoding or export at the next window, tile or format.
  InterruptGuard guard;
  torch::set_num_threads(thread_count());

  t = Clock::now();
  TokenCanvas canvas;
  FrontierStats st = fs.sample(route, canvas, frontier);
  timings["sampling_s"] = since(t);
  // Decoded tiles stream into a sparse tiled GeoTIFF beside the outputs (removed at the end),
  // and every export reads it back a window at a time: memory grows with the route, not with
  // its bounding box.
  t = Clock::now();
  limit_gdal_cache(256u << 20);
  const FrontierSampler::MapExtent extent = fs.map_extent(route, a.frontier);
  GeoReference map_geo = extent.geo;
  map_geo.crs = geo.crs;
  map_geo.crs_offset = geo.crs_offset;
  AtomicFile spool_file(fs::path(a.out) / "map.spool.tif");  // never committed: a temporary
  long islands = 0;  // drivable islands the decoder removed (--min-island)
  std::map<std::string, std::string> tags;
  // Only deterministic values: the same seed, models and route give byte-identical files.
  tags["MAPPRIOR_PRIOR_ID"] = prior_id;
  tags["MAPPRIOR_SAMPLER_ID"] = sampler_id;
  tags["MAPPRIOR_MODE"] = frontier.follow_route ? "follow-route" : "unconditional";
  tags["MAPPRIOR_SEED"] = std::to_string(a.frontier.seed);
  tags["MAPPRIOR_ROUTE"] = route_kind == "file" ? fs::path(a.route).filename().string() : route_kind;
  tags["MAPPRIOR_LENGTH_M"] = std::to_string(route.length());
  // The map's origin lies on the token grid: seams (tile and window borders) fall on multiples
  // of this many pixels (eval realism's seam score reads it).
  tags["MAPPRIOR_TOKEN_PX"] = std::to_string(fs.pixels_per_token());
  tags["MAPPRIOR_TILE_TOKENS"] = std::to_string(a.frontier.tile);
  {
    // One spool block per decoded tile when that is a valid TIFF tile (a multiple of 16 px,
    // as with the shipped prior: 192 px); otherwise GDAL merges partial blocks in its cache.
    const int tile_px = (a.frontier.tile - 2 * a.frontier.margin) * fs.pixels_per_token();
    MapSpool spool(spool_file.temp_path(), extent.width, extent.height, map_geo,
                   tile_px % 16 == 0 ? tile_px : 256);
    spool.set_metadata(tags);
    fs.decode_to(canvas, route, a.frontier,
                 [&](int x0, int y0, LayoutRaster& tile) { spool.write(x0, y0, tile); }, &islands);
    spool.close();
  }
  const GeoTiffSource map(spool_file.temp_path());
  timings["decoding_s"] = since(t);

  t = Clock::now();
  ExportReport rep = export_map(map, &route, a.out, eo);
  timings["export_s"] = since(t);
  for (const auto& et : rep.timings) timings["export_" + et.format + "_s"] = et.seconds;
  timings["total_s"] = since(t_all);

  nlohmann::json run;
  run["version"] = MAPPRIOR_VERSION;
  run["seed"] = a.frontier.seed;
  run["mode"] = frontier.follow_route ? "follow-route" : "unconditional";
  run["route"] = {{"kind", route_kind},
                  {"source", a.route},
                  {"length_m", route.length()},
                  {"origin", a.origin.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.origin)}};
  run["models"] = {{"prior", {{"path", a.prior}, {"id", prior_id}, {"card", read_model_card(a.prior)["card"]}}},
                   {"sampler", {{"path", a.sampler}, {"id", sampler_id}, {"mode", mode}}},
                   {"route_guide", use_codes
                                       ? nlohmann::json{{"path", a.route_guide}, {"id", guide_id},
                                                        {"min_drivable", a.min_drivable}}
                                       : nlohmann::json(nullptr)},
                   {"sketch_model", use_sketch ? nlohmann::json{{"path", a.sketch_model}, {"id", sketch_id}}
                                               : nlohmann::json(nullptr)}};
  run["sampling"] = {{"step_m", a.frontier.step},
                     {"width_m", a.frontier.width},
                     {"follow_route", frontier.follow_route},
                     {"follow_with", frontier.follow_route ? nlohmann::json(a.follow_with) : nlohmann::json(nullptr)},
                     {"guide_strength", a.frontier.guide_strength},
                     {"sketch_weight", a.frontier.sketch_weight},
                     {"side_streets_m", a.frontier.side_streets},
                     {"side_streets", st.side_streets},
                     {"road_width", use_sketch && frontier.sketch_widths ? nlohmann::json(a.road_width)
                                                                          : nlohmann::json(nullptr)},
                     {"route_width_m", use_sketch && frontier.sketch_widths
                                           ? nlohmann::json{{"narrow", st.route_width_m[0]},
                                                            {"medium", st.route_width_m[1]},
                                                            {"wide", st.route_width_m[2]}}
                                           : nlohmann::json(nullptr)},
                     {"temperature", frontier.sampling.temperature},
                     {"top_k", a.frontier.sampling.top_k},
                     {"top_p", a.frontier.sampling.top_p},
                     {"segment_m", a.frontier.segment},
                     {"lanes", st.lanes},
                     {"passes", st.passes},
                     {"guided_tokens", st.guided},
                     {"sketched_tokens", st.sketched},
                     {"windows", st.windows},
                     {"cleanup_windows", st.cleanup_windows},
                     {"sampled_tokens", st.sampled},
                     {"min_island_m2", a.frontier.min_island_m2},
                     {"islands_removed", islands},
                     {"fed_tokens", st.fed},
                     {"canvas_chunks", canvas.chunk_count()},
                     {"canvas_bytes", canvas.memory_bytes()}};
  run["map"] = {{"width_px", map.width()}, {"height_px", map.height()},
                {"resolution_m", map.geo().resolution},
                // The route-following check: share of the centre line on drivable area.
                {"route_on_drivable",
                 route_on_class_fraction(map, route, static_cast<int>(LayoutClass::kDrivable))}};
  run["timings"] = timings;
  const double km = route.length() / 1000.0;
  run["km_per_s"] = {{"sampling", km / std::max(1e-9, timings["sampling_s"].get<double>())},
                     {"decoding", km / std::max(1e-9, timings["decoding_s"].get<double>())},
                     {"total", km / std::max(1e-9, timings["total_s"].get<double>())}};
  run["exports"] = rep.to_json();
  write_file_atomic(fs::path(a.out) / "run.json", run.dump(2) + "\n");
  cleanup.armed = false;
  if (frontier.follow_route)
    log::info() << "route centre line on drivable area: "
                << 100.0 * run["map"]["route_on_drivable"].get<double>() << "%";
  log::info() << "generated " << km << " km (" << st.sampled << " tokens, " << st.windows
              << " windows) in " << timings["total_s"].get<double>() << " s -> " << a.out;
  if (a.json) std::cout << run.dump(2) << std::endl;
  return 0;
}
#endif

}  // namespace

void register_generate(CLI::App& app, Registry& reg) {
  auto a = std::make_shared<GenerateArgs>();
  auto* cmd = app.add_subcommand(
      "generate",
      "Generate a perpetual map along a route with the frontier-expansion sampler and export it: "
      "DIR/map.tif, overview.png, strips/, flythrough.gif, map.glb, route.geojson and run.json");
  auto* length = cmd->add_option("--length", a->length,
                                 "Route length with km or m (procedural routes; cuts a file route)");
  cmd->add_option("--route", a->route, "straight, curvy, or a .geojson LineString / .gpx track");
  cmd->add_option("--origin", a->origin,
                  "lat,lon of the route start: georeferences the map (and reads lon/lat routes)");
  cmd->add_option("--prior", a->prior, "The map prior's .safetensors");
  cmd->add_option("--sampler", a->sampler, "The sampler's .safetensors");
  cmd->add_flag("--unconditional", a->unconditional,
                "Run the pure prior along the route (the paper's mode); by default the route is "
                "followed (--follow-with)");
  cmd->add_flag("--follow-route", a->follow_route,
                "Keep a road on the route (the default; see --follow-with)");
  cmd->add_option("--follow-with", a->follow_with,
                  "Route following: sketch (the route drawn as a corridor sketch, which the sketch "
                  "model turns into per-token log-probabilities added to the sampler's), codes "
                  "(tokens under the centre line keep only codes drivable there) or both")
      ->check(CLI::IsMember({"sketch", "codes", "both"}));
  cmd->add_option("--sketch-model", a->sketch_model,
                  "The sketch model for --follow-with sketch (train sampler --mode refine --preset "
                  "sketch --one-step)");
  cmd->add_option("--route-guide", a->route_guide,
                  "The prior's code statistics for --follow-with codes (mapprior train route-guide)");
  cmd->add_option("--out,-o", a->out, "Output directory (created if missing)")->required();
  cmd->add_option("--formats", a->formats, "Exports: geotiff, png, gif, gltf, gpkg, geojson")
      ->delimiter(',');
  cmd->add_flag("--json", a->json, "Print run.json to stdout");
#ifdef MAPPRIOR_HAVE_MODEL
  cmd->add_option("--seed", a->frontier.seed, "Seed of the route (curvy) and the sampling");
  cmd->add_option("--step", a->frontier.step, "Metres between windows along the route");
  cmd->add_option("--width", a->frontier.width, "Width of the generated strip in metres");
  cmd->add_option("--sketch-weight", a->frontier.sketch_weight,
                  "Route following with the sketch: weight of its log-probabilities (0 = off)")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--side-streets", a->frontier.side_streets,
                  "Route following with the sketch: procedural side streets drawn into the sketch, "
                  "on average this many metres apart (0 = none)");
  cmd->add_option("--road-width", a->road_width,
                  "Route following with a width-coded sketch model: the route's road width class "
                  "(narrow: up to 2 lanes, medium: 3, wide: 4 or more), or auto: stretches of "
                  "400-1600 m drawn with the training data's shares (side streets are always drawn "
                  "so)")
      ->check(CLI::IsMember({"auto", "narrow", "medium", "wide"}));
  cmd->add_option("--min-island", a->frontier.min_island_m2,
                  "Decoding: drivable islands (specks off the roads, touching nothing) smaller than "
                  "this many m² are removed with their paint; real maps have almost none between 1 "
                  "and 64 m². 0 keeps them")
      ->check(CLI::Range(0.0, 10000.0));
  cmd->add_option("--min-drivable", a->min_drivable,
                  "Route following: the least mean drivable fraction a code needs under the route")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--guide-strength", a->frontier.guide_strength,
                  "Route following: 0 keeps only codes drivable under the route; > 0 adds this "
                  "times log(drivable fraction) to the logits instead (softer)")
      ->check(CLI::NonNegativeNumber);
  auto* temperature = cmd->add_option(
      "--temperature", a->frontier.sampling.temperature,
      "Sampling temperature (default: 1.5 when following the route with the sketch, whose "
      "product with the sampler is sharper than either; 1 otherwise)");
  cmd->add_option("--top-k", a->frontier.sampling.top_k, "Keep the k most likely codes (0 = all)");
  cmd->add_option("--top-p", a->frontier.sampling.top_p, "Nucleus mass (1 = all)");
  cmd->add_option("--segment", a->frontier.segment,
                  "Metres per lane: route pieces whose frontiers advance side by side in one "
                  "batched pass, joined afterwards (0 = one frontier)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--batch", a->frontier.batch, "Most windows per batched pass (with --segment)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--sampling-threads", a->frontier.sampling_threads,
                  "Threads for autoregressive sampling (0 = --threads); decoding uses --threads");
  cmd->add_option("--tile", a->frontier.tile, "Decoding tile side in tokens");
  cmd->add_option("--margin", a->frontier.margin, "Tokens decoded around each tile and discarded");
  reg.push_back({cmd, [a, length, temperature]() {
                   reexec_with_passive_omp_wait();  // see omp_env.h
                   return run_generate(*a, length, temperature);
                 }});
#else
  (void)length;
  reg.push_back({cmd, []() -> int {
                   throw ModelError("this mapprior was built without LibTorch; rebuild with it "
                                    "(libtorch-dev) to generate");
                 }});
#endif
}

}  // namespace mapprior::cli
