// mapprior generate end to end: each bad input named in issue 5 gives its exit code, a message
// naming the problem and no output; and a 300 m run with tiny models trained for one step (through
// `mapprior train prior` and `mapprior train sampler`) writes map.tif, route.geojson and run.json,
// with a byte-identical map.tif for the same seed.
#include <cstdlib>
#include <fstream>
#include <random>

#include <gdal_priv.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "mapprior/core/classes.h"
#include "mapprior/core/window_dataset.h"

namespace fs = std::filesystem;
using mapprior_test::count_entries;
using mapprior_test::run_cli;
using mapprior_test::TempDir;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// 32 x 32 road-like windows: a band of drivable area with walkways and a divider.
void write_dataset(const fs::path& dir) {
  using namespace mapprior;
  fs::create_directories(dir);
  std::mt19937 rng(3);
  const int size = 32;
  for (auto [name, n] : {std::pair<const char*, int>{"train.mpw", 16}, {"val.mpw", 8}}) {
    WindowDatasetWriter w(dir / name, kNumClasses, size, size);
    for (int i = 0; i < n; ++i) {
      std::vector<std::uint8_t> v(static_cast<std::size_t>(kNumClasses) * size * size, 0);
      const bool vertical = rng() % 2;
      const int centre = 8 + static_cast<int>(rng() % 16);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const int d = std::abs((vertical ? x : y) - centre);
          if (d < 4) v[(0 * size + y) * size + x] = 1;
          if (d >= 4 && d < 6) v[(2 * static_cast<std::size_t>(size) + y) * size + x] = 1;
          if (d == 0) v[(5 * static_cast<std::size_t>(size) + y) * size + x] = 1;
        }
      w.append(v.data(), {});
    }
    w.close();
  }
}

void write_prior_config(const fs::path& p, int codes) {
  std::ofstream(p) << "{\"image_size\":32,\"channels\":[8,16],\"res_blocks\":[1,1],\"groups\":4,"
                      "\"codebook_size\":"
                   << codes << ",\"code_dim\":8,\"restart_every\":5,\"disc_channels\":8,"
                               "\"disc_layers\":2}";
}

// Tiny models, trained for one step each, shared by the tests of this file.
struct Models {
  TempDir dir;
  fs::path prior, prior32, sampler, guide, guide32, sketch, sketch32, sketch_plain;
  std::string error;
  Models() {
    write_dataset(dir / "ds");
    write_prior_config(dir / "prior.json", 16);
    write_prior_config(dir / "prior32.json", 32);
    std::ofstream(dir / "sampler.json") << "{\"n_layer\":1,\"n_head\":2,\"n_embd\":32,\"dropout\":0}";
    const std::string common = " --data " + (dir / "ds").string() + " --steps 1 --batch-size 2 ";
    auto r = run_cli("train prior --out " + (dir / "p").string() + " --config " +
                         (dir / "prior.json").string() + common + "--val-batch 2",
                     dir);
    if (r.code != 0) error += "train prior: " + r.err;
    r = run_cli("train prior --out " + (dir / "p32").string() + " --config " +
                    (dir / "prior32.json").string() + common + "--val-batch 2",
                dir);
    if (r.code != 0) error += "train prior (32 codes): " + r.err;
    prior = dir / "p" / "prior.safetensors";
    prior32 = dir / "p32" / "prior.safetensors";
    r = run_cli("train sampler --mode uncond --prior " + prior.string() + " --out " +
                    (dir / "s").string() + " --config " + (dir / "sampler.json").string() + common +
                    "--val-batch 8",
                dir);
    if (r.code != 0) error += "train sampler: " + r.err;
    sampler = dir / "s" / "sampler.safetensors";
    // Sketch models (one-step refine models on centre-line sketches): width-coded as shipped,
    // for each prior, and a plain one.
    struct SketchRun {
      fs::path prior;
      std::string run, preset;
    };
    for (const SketchRun& k : {SketchRun{prior, "sk", "sketch-widths"}, SketchRun{prior32, "sk32", "sketch-widths"},
                               SketchRun{prior, "skp", "sketch"}}) {
      r = run_cli("train sampler --mode refine --preset " + k.preset + " --one-step --output-loss 0 --prior " +
                      k.prior.string() + " --out " + (dir / k.run).string() + " --config " +
                      (dir / "sampler.json").string() + common + "--val-batch 2",
                  dir);
      if (r.code != 0) error += "train sampler --preset " + k.preset + ": " + r.err;
    }
    sketch = dir / "sk" / "sampler.safetensors";
    sketch32 = dir / "sk32" / "sampler.safetensors";
    sketch_plain = dir / "skp" / "sampler.safetensors";
    guide = dir / "guide.safetensors";
    guide32 = dir / "guide32.safetensors";
    for (auto [p, g] : {std::pair{prior, guide}, std::pair{prior32, guide32}}) {
      r = run_cli("train route-guide --prior " + p.string() + " --data " + (dir / "ds").string() +
                      " --windows 0 --out " + g.string(),
                  dir);
      if (r.code != 0) error += "train route-guide: " + r.err;
    }
  }
};

Models& models() {
  static Models m;
  return m;
}

std::string model_args() {
  return " --prior " + models().prior.string() + " --sampler " + models().sampler.string();
}

}  // namespace

TEST(Generate, ZeroOrNegativeLengthIsAnInputError) {
  TempDir tmp;
  for (const char* len : {"0", "0km", "-5km", "abc", "5 parsecs"}) {
    auto r = run_cli(std::string("generate --length=\"") + len + "\" --route straight --out " +
                         (tmp / "out").string(),
                     tmp);
    EXPECT_EQ(r.code, 3) << len << ": " << r.err;
    EXPECT_TRUE(has(r.err, "--length")) << r.err;
    EXPECT_EQ(count_entries(tmp / "out"), 0);
  }
}

TEST(Generate, RouteWithOnePointIsAnInputError) {
  TempDir tmp;
  std::ofstream(tmp / "one.geojson") << "{\"type\":\"LineString\",\"coordinates\":[[10,20]]}";
  auto r = run_cli("generate --route " + (tmp / "one.geojson").string() + " --out " +
                       (tmp / "out").string(),
                   tmp);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_TRUE(has(r.err, "one.geojson")) << r.err;
  EXPECT_TRUE(has(r.err, "at least 2")) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
}

TEST(Generate, GeoJsonWithoutLineStringIsAnInputError) {
  TempDir tmp;
  std::ofstream(tmp / "point.geojson") << "{\"type\":\"Point\",\"coordinates\":[10,20]}";
  auto r = run_cli("generate --route " + (tmp / "point.geojson").string() + " --out " +
                       (tmp / "out").string(),
                   tmp);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_TRUE(has(r.err, "point.geojson")) << r.err;
  EXPECT_TRUE(has(r.err, "LineString")) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
  // Neither a known route kind nor a file.
  r = run_cli("generate --route wiggly --out " + (tmp / "out").string(), tmp);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_TRUE(has(r.err, "wiggly")) << r.err;
}

TEST(Generate, MissingWeightsNameTheFileAndTheCommand) {
  TempDir tmp;
  const std::string missing = (tmp / "nope" / "prior.safetensors").string();
  auto r = run_cli("generate --length 300m --route straight --prior " + missing + " --out " +
                       (tmp / "out").string(),
                   tmp);
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_TRUE(has(r.err, missing)) << r.err;
  EXPECT_TRUE(has(r.err, "mapprior train prior")) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
  ASSERT_EQ(models().error, "");
  const std::string no_sampler = (tmp / "sampler.safetensors").string();
  r = run_cli("generate --length 300m --route straight --prior " + models().prior.string() +
                  " --sampler " + no_sampler + " --out " + (tmp / "out").string(),
              tmp);
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_TRUE(has(r.err, no_sampler)) << r.err;
  EXPECT_TRUE(has(r.err, "mapprior train sampler")) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
}

TEST(Generate, SamplerCodebookMustMatchThePrior) {
  ASSERT_EQ(models().error, "");
  TempDir tmp;
  auto r = run_cli("generate --length 300m --route straight --prior " + models().prior32.string() +
                       " --sampler " + models().sampler.string() + " --out " +
                       (tmp / "out").string(),
                   tmp);
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_TRUE(has(r.err, "codebook size (16)")) << r.err;
  EXPECT_TRUE(has(r.err, "(32)")) << r.err;
  EXPECT_EQ(count_entries(tmp / "out"), 0);
}

TEST(Generate, ThreeHundredMetresWithTinyModelsIsDeterministic) {
  ASSERT_EQ(models().error, "");
  TempDir tmp;
  const std::string args = " --length 300m --route straight --seed 3 --step 8 --width 12 "
                           "--unconditional --formats geotiff,png" + model_args() + " --out ";
  auto a = run_cli("generate" + args + (tmp / "a").string(), tmp);
  ASSERT_EQ(a.code, 0) << a.err;
  auto b = run_cli("generate" + args + (tmp / "b").string(), tmp);
  ASSERT_EQ(b.code, 0) << b.err;
  for (const char* f : {"map.tif", "route.geojson", "run.json", "overview.png"})
    EXPECT_TRUE(fs::exists(tmp / "a" / f)) << f;
  EXPECT_EQ(slurp(tmp / "a" / "map.tif"), slurp(tmp / "b" / "map.tif"));

  // The raster spans the sampled strip around (0, 0) -> (300, 0) in whole 2 m tokens: the 12 m
  // strip widened by a token's half diagonal on each side (7.41 m), token centres x from -7 to
  // 307 and y from -7 to 7, so x -8..308 m and y -8..8 m at 0.5 m per pixel.
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen((tmp / "a" / "map.tif").c_str(), GA_ReadOnly));
  ASSERT_NE(ds, nullptr);
  EXPECT_EQ(ds->GetRasterCount(), 6);
  EXPECT_EQ(ds->GetRasterXSize(), 632);
  EXPECT_EQ(ds->GetRasterYSize(), 32);
  double gt[6];
  ds->GetGeoTransform(gt);
  EXPECT_DOUBLE_EQ(gt[0], -8.0);
  EXPECT_DOUBLE_EQ(gt[1], 0.5);
  EXPECT_DOUBLE_EQ(gt[3], 8.0);
  EXPECT_DOUBLE_EQ(gt[5], -0.5);
  GDALClose(ds);

  auto run = nlohmann::json::parse(slurp(tmp / "a" / "run.json"));
  EXPECT_EQ(run["seed"], 3);
  EXPECT_NEAR(run["route"]["length_m"].get<double>(), 300.0, 1e-9);
  EXPECT_EQ(run["models"]["prior"]["id"].get<std::string>().size(), 16u);
  EXPECT_EQ(run["models"]["sampler"]["mode"], "uncond");
  for (const char* k : {"route_s", "load_s", "sampling_s", "decoding_s", "export_s", "total_s"})
    EXPECT_TRUE(run["timings"].contains(k)) << k;
  EXPECT_GT(run["sampling"]["sampled_tokens"].get<long>(), 0);
  EXPECT_FLOAT_EQ(run["sampling"]["temperature"].get<float>(), 1.0f);

  // A curvy route with a different seed gives a different map.
  auto c = run_cli("generate --length 300m --route curvy --seed 4 --step 8 --width 12 "
                   "--unconditional --formats geotiff" + model_args() + " --out " + (tmp / "c").string(),
                   tmp);
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(slurp(tmp / "c" / "map.tif"), slurp(tmp / "a" / "map.tif"));
  // Bad sampling options are input errors before anything is written.
  auto bad = run_cli("generate --length 300m --route straight --top-p 0" + model_args() + " --out " +
                         (tmp / "bad").string(),
                     tmp);
  EXPECT_EQ(bad.code, 3) << bad.err;
  EXPECT_EQ(count_entries(tmp / "bad"), 0);
}

TEST(Generate, FollowRouteUsesTheRouteGuide) {
  ASSERT_EQ(models().error, "");
  TempDir tmp;
  const std::string args = " --length 200m --route straight --seed 3 --step 8 --width 12 "
                           "--follow-with codes --formats geotiff" + model_args();
  auto a = run_cli("generate" + args + " --route-guide " + models().guide.string() + " --out " +
                       (tmp / "a").string(),
                   tmp);
  ASSERT_EQ(a.code, 0) << a.err;
  auto run = nlohmann::json::parse(slurp(tmp / "a" / "run.json"));
  EXPECT_EQ(run["mode"], "follow-route");
  EXPECT_GT(run["sampling"]["guided_tokens"].get<long>(), 0);
  EXPECT_EQ(run["models"]["route_guide"]["id"].get<std::string>().size(), 16u);

  // --follow-route says the default explicitly; with --unconditional it is an input error.
  auto both = run_cli("generate" + args + " --follow-route --unconditional --out " +
                          (tmp / "both").string(),
                      tmp);
  EXPECT_EQ(both.code, 3) << both.err;
  EXPECT_EQ(count_entries(tmp / "both"), 0);
  auto expl = run_cli("generate" + args + " --follow-route --route-guide " +
                          models().guide.string() + " --out " + (tmp / "e").string(),
                      tmp);
  ASSERT_EQ(expl.code, 0) << expl.err;
  EXPECT_EQ(slurp(tmp / "e" / "map.tif"), slurp(tmp / "a" / "map.tif"));

  // No guide file: a model error that names the file and the command that makes it.
  auto missing = run_cli("generate" + args + " --route-guide " + (tmp / "none.safetensors").string() +
                             " --out " + (tmp / "m").string(),
                         tmp);
  EXPECT_EQ(missing.code, 5) << missing.err;
  EXPECT_TRUE(has(missing.err, "none.safetensors") && has(missing.err, "train route-guide")) << missing.err;
  EXPECT_EQ(count_entries(tmp / "m"), 0);
  // A guide measured on another prior: its codes mean other things.
  auto other = run_cli("generate" + args + " --route-guide " + models().guide32.string() +
                           " --out " + (tmp / "o").string(),
                       tmp);
  EXPECT_EQ(other.code, 5) << other.err;
  EXPECT_TRUE(has(other.err, "measured on prior")) << other.err;
  EXPECT_EQ(count_entries(tmp / "o"), 0);
}

TEST(Generate, FollowRouteWithTheSketchModel) {
  ASSERT_EQ(models().error, "");
  TempDir tmp;
  const std::string args = " --length 400m --route straight --seed 3 --step 8 --width 12 "
                           "--formats geotiff" + model_args();
  auto a = run_cli("generate" + args + " --sketch-model " + models().sketch.string() +
                       " --side-streets 60 --out " + (tmp / "a").string(),
                   tmp);
  ASSERT_EQ(a.code, 0) << a.err;
  auto run = nlohmann::json::parse(slurp(tmp / "a" / "run.json"));
  EXPECT_EQ(run["mode"], "follow-route");
  EXPECT_EQ(run["sampling"]["follow_with"], "sketch");
  EXPECT_EQ(run["sampling"]["sketched_tokens"].get<long>(), run["sampling"]["sampled_tokens"].get<long>());
  EXPECT_EQ(run["sampling"]["guided_tokens"].get<long>(), 0);
  EXPECT_GT(run["sampling"]["side_streets"].get<long>(), 0);
  EXPECT_EQ(run["models"]["sketch_model"]["id"].get<std::string>().size(), 16u);
  EXPECT_TRUE(run["models"]["route_guide"].is_null());
  // With the sketch the product of two experts is sharper than either: the default temperature
  // is 1.5 (1 unconditionally, above), and --temperature still rules.
  EXPECT_FLOAT_EQ(run["sampling"]["temperature"].get<float>(), 1.5f);
  auto cold = run_cli("generate" + args + " --sketch-model " + models().sketch.string() +
                          " --side-streets 60 --temperature 1 --out " + (tmp / "t1").string(),
                      tmp);
  ASSERT_EQ(cold.code, 0) << cold.err;
  auto rc = nlohmann::json::parse(slurp(tmp / "t1" / "run.json"));
  EXPECT_FLOAT_EQ(rc["sampling"]["temperature"].get<float>(), 1.0f);
  EXPECT_NE(slurp(tmp / "t1" / "map.tif"), slurp(tmp / "a" / "map.tif"));
  // The same seed: the same map; both guides at once also run.
  auto again = run_cli("generate" + args + " --sketch-model " + models().sketch.string() +
                           " --side-streets 60 --out " + (tmp / "b").string(),
                       tmp);
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(slurp(tmp / "b" / "map.tif"), slurp(tmp / "a" / "map.tif"));
  auto both = run_cli("generate" + args + " --follow-with both --sketch-model " +
                          models().sketch.string() + " --route-guide " + models().guide.string() +
                          " --out " + (tmp / "both").string(),
                      tmp);
  ASSERT_EQ(both.code, 0) << both.err;
  auto rb = nlohmann::json::parse(slurp(tmp / "both" / "run.json"));
  EXPECT_GT(rb["sampling"]["guided_tokens"].get<long>(), 0);
  EXPECT_GT(rb["sampling"]["sketched_tokens"].get<long>(), 0);

  // Wrong models are model errors that name the file, and leave nothing behind.
  struct Case {
    std::string what, model, want;
  };
  int k = 0;
  for (const Case& c : {Case{"missing", (tmp / "none.safetensors").string(), "--preset sketch"},
                        Case{"unconditional sampler", models().sampler.string(), "not the sketch model"},
                        Case{"other prior", models().sketch32.string(), "trained on prior"}}) {
    const fs::path out = tmp / ("bad-" + std::to_string(k++));
    auto r = run_cli("generate" + args + " --sketch-model " + c.model + " --out " + out.string(), tmp);
    EXPECT_EQ(r.code, 5) << c.what << ": " << r.err;
    EXPECT_TRUE(has(r.err, c.model) && has(r.err, c.want)) << c.what << ": " << r.err;
    EXPECT_EQ(count_entries(out), 0) << c.what;
  }
  auto bad_weight = run_cli("generate" + args + " --sketch-model " + models().sketch.string() +
                                " --sketch-weight -1 --out " + (tmp / "w").string(),
                            tmp);
  EXPECT_NE(bad_weight.code, 0);
  EXPECT_TRUE(has(bad_weight.err, "--sketch-weight")) << bad_weight.err;
  // A plain sketch model draws every road alike: no --road-width for it.
  auto plain_wide = run_cli("generate" + args + " --sketch-model " + models().sketch_plain.string() +
                                " --road-width wide --out " + (tmp / "pw").string(),
                            tmp);
  EXPECT_EQ(plain_wide.code, 3) << plain_wide.err;  // InputError
  EXPECT_TRUE(has(plain_wide.err, "--road-width") && has(plain_wide.err, "sketch-widths")) << plain_wide.err;
  EXPECT_EQ(count_entries(tmp / "pw"), 0);
}

TEST(Generate, RoadWidthClassesOfTheSketch) {
  ASSERT_EQ(models().error, "");
  TempDir tmp;
  const std::string args = " --length 400m --route straight --seed 3 --step 8 --width 12 "
                           "--formats geotiff" + model_args();
  auto width_m = [](const nlohmann::json& run, const char* k) {
    return run["sampling"]["route_width_m"][k].get<double>();
  };
  auto a = run_cli("generate" + args + " --sketch-model " + models().sketch.string() + " --out " +
                       (tmp / "auto").string(),
                   tmp);
  ASSERT_EQ(a.code, 0) << a.err;
  auto run = nlohmann::json::parse(slurp(tmp / "auto" / "run.json"));
  EXPECT_EQ(run["sampling"]["road_width"], "auto");
  EXPECT_NEAR(width_m(run, "narrow") + width_m(run, "medium") + width_m(run, "wide"), 400.0, 1e-6);
  EXPECT_GE(run["sampling"]["islands_removed"].get<long>(), 0);
  EXPECT_DOUBLE_EQ(run["sampling"]["min_island_m2"].get<double>(), 64.0);
  auto w = run_cli("generate" + args + " --sketch-model " + models().sketch.string() +
                       " --road-width wide --min-island 0 --out " + (tmp / "wide").string(),
                   tmp);
  ASSERT_EQ(w.code, 0) << w.err;
  auto rw = nlohmann::json::parse(slurp(tmp / "wide" / "run.json"));
  EXPECT_EQ(rw["sampling"]["road_width"], "wide");
  EXPECT_DOUBLE_EQ(width_m(rw, "wide"), 400.0);
  EXPECT_EQ(rw["sampling"]["islands_removed"].get<long>(), 0);
  EXPECT_NE(slurp(tmp / "wide" / "map.tif"), slurp(tmp / "auto" / "map.tif"));
  // A plain sketch model: no classes in run.json.
  auto p = run_cli("generate" + args + " --sketch-model " + models().sketch_plain.string() + " --out " +
                       (tmp / "plain").string(),
                   tmp);
  ASSERT_EQ(p.code, 0) << p.err;
  auto rp = nlohmann::json::parse(slurp(tmp / "plain" / "run.json"));
  EXPECT_TRUE(rp["sampling"]["road_width"].is_null());
  EXPECT_TRUE(rp["sampling"]["route_width_m"].is_null());
  for (const char* bad : {"--road-width huge", "--min-island -1", "--road-width wide --unconditional"}) {
    auto r = run_cli("generate" + args + " --sketch-model " + models().sketch.string() + " " + bad +
                         " --out " + (tmp / "bad").string(),
                     tmp);
    EXPECT_NE(r.code, 0) << bad;
    const std::string option(bad, std::string(bad).find(' '));
    EXPECT_TRUE(has(r.err, option)) << bad << ": " << r.err;  // the error names the option
    EXPECT_EQ(count_entries(tmp / "bad"), 0) << bad;
  }
}

TEST(Generate, InfoReadsSamplersAndRouteGuides) {
  ASSERT_EQ(models().error, "");
  TempDir tmp;
  auto s = run_cli("info " + models().sampler.string(), tmp);
  EXPECT_EQ(s.code, 0) << s.err;
  EXPECT_TRUE(has(s.out, "sampler") && has(s.out, "n_embd")) << s.out;
  auto g = run_cli("info " + models().guide.string(), tmp);
  EXPECT_EQ(g.code, 0) << g.err;
  EXPECT_TRUE(has(g.out, "code_stats") && has(g.out, "prior_id")) << g.out;
}
