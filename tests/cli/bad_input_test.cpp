// The bad-input catalogue of issue 7: for each command, malformed, truncated, huge, NaN,
// wrong-type and wrong-size inputs. Every case checks the exit code, that stderr names the
// problem and the file, that no output is left (the --out path absent, no .partial-* / .tmp-*
// / .mapprior-export-* leftovers anywhere) and that every input is byte-unchanged.
// Cases run two at a time; with MAPPRIOR_BAD_INPUT_TABLE=FILE the results are also written as
// the markdown table of docs/reliability.md.
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cctype>
#include <cmath>
#include <functional>
#include <fstream>
#include <future>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "cli_run.h"
#include "mapprior/core/classes.h"
#include "mapprior/core/window_dataset.h"

namespace fs = std::filesystem;
using mapprior_test::CliRun;
using mapprior_test::kFixtures;
using mapprior_test::TempDir;

namespace {

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << s;
}

// The first half of a file: a download or copy cut short.
void write_truncated(const fs::path& from, const fs::path& to) {
  std::string s = bytes_of(from);
  write(to, s.substr(0, s.size() / 2));
}

// A sparse file of `size` bytes that starts with `head` (no disk blocks for the rest).
void write_sparse(const fs::path& p, const std::string& head, std::uintmax_t size) {
  write(p, head);
  fs::resize_file(p, size);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

const char* kNames[6] = {"drivable_area", "ped_crossing", "walkway",
                         "stop_line",     "carpark_area", "divider"};

// A 6-band (or `bands`-band) uint8 GeoTIFF with a road; `gt` its geotransform. `sparse`
// creates the file without writing pixels (a huge raster in a few KB).
void write_tif(const fs::path& p, int w, int h, int bands = 6, std::vector<double> gt = {},
               bool sparse = false, int epsg = 0) {
  GDALAllRegister();
  char** opts = nullptr;
  if (sparse) {
    opts = CSLSetNameValue(opts, "SPARSE_OK", "TRUE");
    opts = CSLSetNameValue(opts, "TILED", "YES");
    opts = CSLSetNameValue(opts, "BIGTIFF", "YES");
  }
  GDALDataset* ds = GetGDALDriverManager()->GetDriverByName("GTiff")->Create(
      p.c_str(), w, h, bands, GDT_Byte, opts);
  CSLDestroy(opts);
  ASSERT_NE(ds, nullptr);
  if (gt.empty()) gt = {0, 0.5, 0, h * 0.5, 0, -0.5};
  ds->SetGeoTransform(gt.data());
  if (epsg) {
    OGRSpatialReference srs;
    srs.importFromEPSG(epsg);
    ds->SetSpatialRef(&srs);
  }
  for (int b = 0; b < bands; ++b) {
    if (b < 6) ds->GetRasterBand(b + 1)->SetDescription(kNames[b]);
    if (sparse) continue;
    std::vector<std::uint8_t> v(static_cast<std::size_t>(w) * h, 0);
    if (b == 0)
      for (int y = h / 2 - 10; y < h / 2 + 10; ++y)
        for (int x = 0; x < w; ++x) v[static_cast<std::size_t>(y) * w + x] = 255;
    ASSERT_EQ(ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, w, h, v.data(), w, h, GDT_Byte,
                                                 0, 0, nullptr),
              CE_None);
  }
  GDALClose(ds);
}

// Train/val windows of `size` px with a horizontal road.
void write_dataset(const fs::path& dir, int size = 32, int n = 8) {
  fs::create_directories(dir);
  for (const char* name : {"train.mpw", "val.mpw"}) {
    mapprior::WindowDatasetWriter w(dir / name, mapprior::kNumClasses, size, size);
    std::vector<std::uint8_t> v(static_cast<std::size_t>(mapprior::kNumClasses) * size * size, 0);
    for (int i = 0; i < n; ++i) {
      std::fill(v.begin(), v.end(), 0);
      for (int r = size / 4 + i % 4; r < size / 2 + i % 4; ++r)
        for (int c = 0; c < size; ++c) v[static_cast<std::size_t>(r) * size + c] = 1;
      w.append(v.data(), {});
    }
    w.close();
  }
}

const char* kPriorConfig =
    "{\"image_size\":32,\"channels\":[8,16],\"res_blocks\":[1,1],\"groups\":4,"
    "\"codebook_size\":16,\"code_dim\":8,\"restart_every\":5,\"disc_channels\":8,"
    "\"disc_layers\":2}";

void write_npy(const fs::path& p, const std::string& dict, const std::string& data) {
  std::string header = dict;
  while ((10 + header.size() + 1) % 64) header += ' ';
  header += '\n';
  std::string s("\x93NUMPY\x01\x00", 8);
  const unsigned short len = static_cast<unsigned short>(header.size());
  s.append(reinterpret_cast<const char*>(&len), 2);
  s += header + data;
  write(p, s);
}

// Shared, read-only inputs made once: a tiny dataset, a tiny prior trained for one step, a
// valid map and route. Every case may name them as {S}/...; they are checked unchanged too.
struct Shared {
  TempDir dir;
  std::string error;
  Shared() {
    write_dataset(dir / "ds");
    write_dataset(dir / "ds64", 64, 4);
    write(dir / "prior.json", kPriorConfig);
    CliRun r = mapprior_test::run_cli("train prior --data " + (dir / "ds").string() + " --out " +
                                          (dir / "p").string() + " --config " +
                                          (dir / "prior.json").string() +
                                          " --steps 1 --batch-size 2 --val-batch 2",
                                      dir);
    if (r.code != 0) error = "train prior: " + r.err;
    fs::remove(dir / "stdout");
    fs::remove(dir / "stderr");
    write_tif(dir / "map.tif", 300, 200);
    write(dir / "route.geojson",
          "{\"type\":\"LineString\",\"coordinates\":[[10,50],[140,50]]}");
  }
};

Shared& shared() {
  static Shared s;
  return s;
}

struct Case {
  std::string command;  // for the table: "render", "train prior" ...
  std::string input;    // what is wrong, for the table
  std::function<void(const fs::path&)> make;  // writes the case's inputs into its directory
  std::string args;     // {T}: the case directory, {S}: the shared directory
  int code;             // expected exit status
  std::vector<std::string> says;  // lower-case parts of stderr; "{T}" parts name the file
  std::string out = "out";        // relative to {T}: must not exist afterwards
};

std::string expand(std::string s, const fs::path& t) {
  auto rep = [&](const std::string& key, const std::string& val) {
    for (std::size_t p; (p = s.find(key)) != std::string::npos;) s.replace(p, key.size(), val);
  };
  rep("{T}", t.string());
  rep("{S}", shared().dir.path.string());
  return s;
}

// Size, mtime and (below 64 MB) content of every file under dir.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
       ++it) {
    if (!it->is_regular_file()) continue;
    const auto name = it->path().filename().string();
    if (name == "stdout" || name == "stderr") continue;
    const auto size = it->file_size();
    std::string v = std::to_string(size) + "@" +
                    std::to_string(it->last_write_time().time_since_epoch().count());
    if (size < (64u << 20)) v += bytes_of(it->path());
    m[it->path().string()] = v;
  }
  return m;
}

std::vector<std::string> leftovers(const fs::path& dir) {
  std::vector<std::string> found;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
       ++it) {
    const auto name = it->path().filename().string();
    if (name.rfind(".partial-", 0) == 0 || name.find(".tmp-") != std::string::npos ||
        name.rfind(".mapprior-export-", 0) == 0)
      found.push_back(it->path().string());
  }
  return found;
}

struct Result {
  CliRun run;
  bool out_absent = true;
  std::vector<std::string> leftovers;
  bool inputs_unchanged = true;
  double seconds = 0;
};

Result run_case(const Case& c, const fs::path& t) {
  c.make(t);
  const auto before = snapshot(t);
  const auto t0 = std::chrono::steady_clock::now();
  Result r;
  r.run = mapprior_test::run_cli_in(expand(c.args, t), t);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.out_absent = !fs::exists(t / c.out);
  r.leftovers = leftovers(t);
  const auto after = snapshot(t);
  for (const auto& [path, v] : before) {
    auto it = after.find(path);
    if (it == after.end() || it->second != v) r.inputs_unchanged = false;
  }
  return r;
}

// The error line (progress lines may come first).
std::string first_line(const std::string& s) {
  const std::size_t at = s.find("error: ");
  std::string l = at == std::string::npos ? s : s.substr(at + 7);
  return l.substr(0, l.find('\n'));
}

std::vector<Case> catalogue() {
  const fs::path tiny = kFixtures / "tiny_crossing.net.xml";
  const std::string lane_nan =
      "<net version=\"1.9\"><location netOffset=\"0,0\" convBoundary=\"0,0,100,100\"/>"
      "<edge id=\"e\"><lane id=\"e_0\" index=\"0\" speed=\"13\" length=\"100\" "
      "shape=\"nan,nan 100,0\"/></edge></net>";
  auto none = [](const fs::path&) {};
  const std::string gpx_nan =
      "<?xml version=\"1.0\"?><gpx version=\"1.1\" creator=\"t\" "
      "xmlns=\"http://www.topografix.com/GPX/1/1\"><trk><trkseg>"
      "<trkpt lat=\"nan\" lon=\"nan\"/><trkpt lat=\"52.5\" lon=\"13.4\"/>"
      "</trkseg></trk></gpx>";
  const std::string f4 = "{'descr': '<f4', 'fortran_order': False, 'shape': ";
  std::vector<Case> cs = {
      // render
      {"render", "truncated SUMO net",
       [=](const fs::path& t) { write_truncated(tiny, t / "cut.net.xml"); },
       "render {T}/cut.net.xml --out {T}/out", 3, {"{T}/cut.net.xml", "malformed xml"}},
      {"render", "empty SUMO net", [](const fs::path& t) { write(t / "empty.net.xml", ""); },
       "render {T}/empty.net.xml --out {T}/out", 3, {"{T}/empty.net.xml"}},
      {"render", "10 GB SUMO net (sparse)",
       [](const fs::path& t) { write_sparse(t / "big.net.xml", "<net>", 10ull << 30); },
       "render {T}/big.net.xml --out {T}/out", 3, {"{T}/big.net.xml", "limit"}},
      {"render", "lane shape with NaN",
       [=](const fs::path& t) { write(t / "nan.net.xml", lane_nan); },
       "render {T}/nan.net.xml --out {T}/out", 3, {"{T}/nan.net.xml"}},
      {"render", "PNG bytes named .net.xml (wrong type)",
       [](const fs::path& t) { write(t / "img.net.xml", std::string("\x89PNG\r\n\x1a\n", 8) + "xx"); },
       "render {T}/img.net.xml --out {T}/out", 3, {"{T}/img.net.xml", "malformed xml"}},
      {"render", "nuScenes JSON with NaN",
       [](const fs::path& t) { write(t / "nan.json", "{\"polygon\": [{\"x\": NaN}]}"); },
       "render {T}/nan.json --out {T}/out", 3, {"{T}/nan.json", "not valid json"}},
      {"render", "10 GB nuScenes JSON (sparse)",
       [](const fs::path& t) { write_sparse(t / "big.json", "{", 10ull << 30); },
       "render {T}/big.json --out {T}/out", 3, {"{T}/big.json", "limit"}},
      {"render", "GeoTIFF 100000 x 100000 px (sparse)",
       [](const fs::path& t) { write_tif(t / "huge.tif", 100000, 100000, 6, {}, true); },
       "render {T}/huge.tif --out {T}/out", 3, {"{T}/huge.tif", "limit"}},
      {"render", "GeoTIFF with a NaN geotransform",
       [](const fs::path& t) {
         write_tif(t / "nangt.tif", 64, 64, 6, {NAN, 0.5, 0, 32, 0, -0.5});
       },
       "render {T}/nangt.tif --out {T}/out", 3, {"{T}/nangt.tif"}},
      {"render", "--resolution nan", none,
       "render " + tiny.string() + " --resolution nan --out {T}/out", 3, {"resolution"}},
      // dataset build / preview
      {"dataset build", "truncated source net",
       [=](const fs::path& t) { write_truncated(tiny, t / "cut.net.xml"); },
       "dataset build --source cut={T}/cut.net.xml --train 4 --val 2 --out {T}/out", 3,
       {"{T}/cut.net.xml", "malformed xml"}},
      {"dataset build", "--source without NAME=", none,
       "dataset build --source " + tiny.string() + " --train 4 --val 2 --out {T}/out", 3,
       {"--source"}},
      {"dataset build", "--min-drivable nan", none,
       "dataset build --source t=" + tiny.string() + " --min-drivable nan --train 4 --val 2 --out {T}/out",
       3, {"min-drivable"}},
      {"dataset preview", "truncated train.mpw",
       [](const fs::path& t) {
         write_dataset(t / "ds");
         fs::resize_file(t / "ds" / "train.mpw", fs::file_size(t / "ds" / "train.mpw") / 2);
       },
       "dataset preview --data {T}/ds --out {T}/out.png", 3, {"{T}/ds/train.mpw"}, "out.png"},
      {"dataset preview", "train.mpw that is a text file (wrong type)",
       [](const fs::path& t) { write(t / "ds" / "train.mpw", "hello, I am not a dataset\n"); },
       "dataset preview --data {T}/ds --out {T}/out.png", 3, {"{T}/ds/train.mpw"}, "out.png"},
      // train prior
      {"train prior", "truncated train.mpw",
       [](const fs::path& t) {
         write_dataset(t / "ds");
         fs::resize_file(t / "ds" / "train.mpw", fs::file_size(t / "ds" / "train.mpw") - 100);
       },
       "train prior --data {T}/ds --config {S}/prior.json --steps 1 --out {T}/out", 3,
       {"{T}/ds/train.mpw"}},
      {"train prior", "--config not JSON", [](const fs::path& t) { write(t / "c.json", "{image_size: 32"); },
       "train prior --data {S}/ds --config {T}/c.json --steps 1 --out {T}/out", 3,
       {"{T}/c.json", "not valid json"}},
      {"train prior", "--config with a number past double (1e400)",
       [](const fs::path& t) { write(t / "c.json", "{\"beta\": 1e400}"); },
       "train prior --data {S}/ds --config {T}/c.json --steps 1 --out {T}/out", 3, {"{T}/c.json"}},
      {"train prior", "--config with a wrong type (channels: \"abc\")",
       [](const fs::path& t) { write(t / "c.json", "{\"channels\": \"abc\"}"); },
       "train prior --data {S}/ds --config {T}/c.json --steps 1 --out {T}/out", 3,
       {"{T}/c.json", "channels"}},
      {"train prior", "64 px windows for a 32 px config (wrong size)", none,
       "train prior --data {S}/ds64 --config {S}/prior.json --steps 1 --out {T}/out", 3,
       {"train.mpw", "64"}},
      {"train prior", "--lr nan", none,
       "train prior --data {S}/ds --config {S}/prior.json --lr nan --steps 1 --out {T}/out", 3,
       {"--lr"}},
      {"train prior", "--resume from a truncated checkpoint",
       [](const fs::path& t) {
         fs::create_directories(t / "out");
         write_truncated(shared().dir / "p" / "checkpoint.pt", t / "out" / "checkpoint.pt");
       },
       "train prior --data {S}/ds --resume --steps 2 --out {T}/out", 5,
       {"{T}/out/checkpoint.pt", "corrupt"}, "out/prior.safetensors"},
      // train sampler
      {"train sampler", "truncated --prior",
       [](const fs::path& t) {
         write_truncated(shared().dir / "p" / "prior.safetensors", t / "prior.safetensors");
       },
       "train sampler --prior {T}/prior.safetensors --data {S}/ds --steps 1 --out {T}/out", 5,
       {"{T}/prior.safetensors"}},
      {"train sampler", "--prior that is a GeoTIFF (wrong type)", none,
       "train sampler --prior {S}/map.tif --data {S}/ds --steps 1 --out {T}/out", 5,
       {"{S}/map.tif"}},
      {"train sampler", "64 px windows for a 32 px prior (wrong size)", none,
       "train sampler --prior {S}/p/prior.safetensors --data {S}/ds64 --steps 1 --out {T}/out", 3,
       {"64"}},
      {"train sampler", "--config with NaN", [](const fs::path& t) { write(t / "s.json", "{\"n_embd\": NaN}"); },
       "train sampler --prior {S}/p/prior.safetensors --config {T}/s.json --data {S}/ds --steps 1 "
       "--out {T}/out",
       3, {"{T}/s.json"}},
      // eval recon
      {"eval recon", "--model truncated",
       [](const fs::path& t) {
         write_truncated(shared().dir / "p" / "prior.safetensors", t / "prior.safetensors");
       },
       "eval recon --model {T}/prior.safetensors --data {S}/ds", 5, {"{T}/prior.safetensors"}},
      {"eval recon", "64 px windows for a 32 px prior (wrong size)", none,
       "eval recon --model {S}/p/prior.safetensors --data {S}/ds64", 3, {"64"}},
      {"eval recon", "--examples-png under a regular file (unwritable)",
       [](const fs::path& t) { write(t / "file", "x"); },
       "eval recon --model {S}/p/prior.safetensors --data {S}/ds --examples 2 --examples-png "
       "{T}/file/out.png",
       4, {"{T}/file"}, "file/out.png"},
      // eval stats / compare
      {"eval stats", "truncated map GeoTIFF",
       [](const fs::path& t) { write_truncated(shared().dir / "map.tif", t / "map.tif"); },
       "eval stats {T}/map.tif", 3, {"{T}/map.tif"}},
      {"eval compare", "64 px against 32 px windows (wrong size)", none,
       "eval compare --real {S}/ds/val.mpw --generated {S}/ds64/val.mpw", 3, {"64"}},
      {"eval compare", "--generated .mpw cut short",
       [](const fs::path& t) {
         write_truncated(shared().dir / "ds" / "val.mpw", t / "val.mpw");
       },
       "eval compare --real {S}/ds/val.mpw --generated {T}/val.mpw", 3, {"{T}/val.mpw"}},
      // train route-guide
      {"train route-guide", "--prior that is a sampler config (wrong type)",
       [](const fs::path& t) { write(t / "p.safetensors", "{\"n_layer\": 1}"); },
       "train route-guide --prior {T}/p.safetensors --data {S}/ds --out {T}/out.safetensors", 5,
       {"{T}/p.safetensors"}, "out.safetensors"},
      // eval realism
      {"eval realism", "truncated map GeoTIFF",
       [](const fs::path& t) { write_truncated(shared().dir / "map.tif", t / "map.tif"); },
       "eval realism --generated {T}/map.tif --route {S}/route.geojson --data {S}/ds", 3,
       {"{T}/map.tif"}},
      {"eval realism", "route GeoJSON with a coordinate of 1e999 (past double)",
       [](const fs::path& t) {
         write(t / "r.geojson", "{\"type\":\"LineString\",\"coordinates\":[[10,50],[1e999,50]]}");
       },
       "eval realism --generated {S}/map.tif --route {T}/r.geojson --data {S}/ds", 3,
       {"{T}/r.geojson", "not valid json"}},
      {"eval realism", "--stride nan", none,
       "eval realism --generated {S}/map.tif --route {S}/route.geojson --data {S}/ds --stride nan",
       3, {"stride"}},
      // eval refine
      {"eval refine", "--prior truncated",
       [](const fs::path& t) {
         write_truncated(shared().dir / "p" / "prior.safetensors", t / "prior.safetensors");
       },
       "eval refine --prior {T}/prior.safetensors --data {S}/ds --model m={S}/p/prior.safetensors "
       "--windows 2",
       5, {"{T}/prior.safetensors"}},
      {"eval refine", "--model that is a prior (wrong type)", none,
       "eval refine --prior {S}/p/prior.safetensors --data {S}/ds --model m={S}/p/prior.safetensors "
       "--windows 2",
       5, {"{S}/p/prior.safetensors"}},
      // info
      {"info", "empty file", [](const fs::path& t) { write(t / "e.safetensors", ""); },
       "info {T}/e.safetensors", 5, {"{T}/e.safetensors"}},
      {"info", "truncated weights",
       [](const fs::path& t) {
         write_truncated(shared().dir / "p" / "prior.safetensors", t / "p.safetensors");
       },
       "info {T}/p.safetensors", 5, {"{T}/p.safetensors"}},
      {"info", "10 GB file whose header claims 2^40 bytes (sparse)",
       [](const fs::path& t) {
         write_sparse(t / "big.safetensors", std::string("\0\0\0\0\0\1\0\0", 8), 10ull << 30);
       },
       "info {T}/big.safetensors", 5, {"{T}/big.safetensors", "implausible"}},
      {"info", "a PNG (wrong type)",
       [](const fs::path& t) { write(t / "x.safetensors", std::string("\x89PNG\r\n\x1a\n", 8) + "rest"); },
       "info {T}/x.safetensors", 5, {"{T}/x.safetensors"}},
      // export
      {"export", "truncated GeoTIFF",
       [](const fs::path& t) { write_truncated(shared().dir / "map.tif", t / "map.tif"); },
       "export --in {T}/map.tif --out {T}/out", 3, {"{T}/map.tif"}},
      {"export", "GeoTIFF 100000 x 100000 px (sparse)",
       [](const fs::path& t) { write_tif(t / "huge.tif", 100000, 100000, 6, {}, true); },
       "export --in {T}/huge.tif --out {T}/out", 3, {"{T}/huge.tif", "limit"}},
      {"export", "GeoTIFF with NaN pixel size",
       [](const fs::path& t) { write_tif(t / "nan.tif", 64, 64, 6, {0, NAN, 0, 32, 0, NAN}); },
       "export --in {T}/nan.tif --out {T}/out", 3, {"{T}/nan.tif"}},
      {"export", "1 GB route GeoJSON (sparse)",
       [](const fs::path& t) { write_sparse(t / "big.geojson", "{", 1ull << 30); },
       "export --in {S}/map.tif --route {T}/big.geojson --out {T}/out", 3,
       {"{T}/big.geojson", "limit"}},
      {"export", "route CRS naming a local file (no file access)",
       [](const fs::path& t) {
         OGRSpatialReference srs;  // a definition GDAL would accept, if it read the file
         srs.importFromEPSG(25833);
         char* wkt = nullptr;
         srs.exportToWkt(&wkt);
         write(t / "crs.wkt", wkt);
         CPLFree(wkt);
         write_tif(t / "utm.tif", 300, 200, 6, {390000, 0.5, 0, 5820100, 0, -0.5}, false, 25833);
         write(t / "r.geojson", "{\"type\":\"LineString\",\"crs\":{\"type\":\"name\",\"properties\":{"
                                "\"name\":\"" + (t / "crs.wkt").string() +
                                    "\"}},\"coordinates\":[[390010,5820050],[390140,5820050]]}");
       },
       "export --in {T}/utm.tif --route {T}/r.geojson --out {T}/out", 3,
       {"{T}/r.geojson", "cannot be parsed"}},
      {"export", "route CRS that is a URL (no network access)",
       [](const fs::path& t) {
         write_tif(t / "utm.tif", 300, 200, 6, {390000, 0.5, 0, 5820100, 0, -0.5}, false, 25833);
         write(t / "r.geojson", "{\"type\":\"LineString\",\"crs\":{\"type\":\"name\",\"properties\":{"
                                "\"name\":\"http://127.0.0.1:9/crs\"}},\"coordinates\":"
                                "[[390010,5820050],[390140,5820050]]}");
       },
       "export --in {T}/utm.tif --route {T}/r.geojson --out {T}/out", 3,
       {"{T}/r.geojson", "cannot be parsed"}},
      {"export", "--frame-step nan", none,
       "export --in {S}/map.tif --route {S}/route.geojson --formats gif --frame-step nan --out {T}/out",
       3, {"frame-step"}},
      // generate
      {"generate", "--length 1000000km (10^6 km)", none,
       "generate --length 1000000km --route straight --out {T}/out", 3, {"--length", "limit"}},
      {"generate", "truncated route GeoJSON",
       [](const fs::path& t) { write(t / "r.geojson", "{\"type\":\"LineString\",\"coordinates\":[[0,0],[1"); },
       "generate --route {T}/r.geojson --out {T}/out", 3, {"{T}/r.geojson", "not valid json"}},
      {"generate", "route GPX with a NaN point",
       [=](const fs::path& t) { write(t / "nan.gpx", gpx_nan); },
       "generate --route {T}/nan.gpx --origin 52.5,13.4 --out {T}/out", 3, {"{T}/nan.gpx"}},
      {"generate", "--origin nan,nan", none,
       "generate --length 300m --route straight --origin nan,nan --out {T}/out", 3, {"--origin"}},
      {"generate", "--width nan", none, "generate --length 300m --route straight --width nan --out {T}/out",
       3, {"width"}},
      {"generate", "truncated --prior",
       [](const fs::path& t) {
         write_truncated(shared().dir / "p" / "prior.safetensors", t / "prior.safetensors");
       },
       "generate --length 300m --route straight --prior {T}/prior.safetensors --sampler "
       "{S}/p/prior.safetensors --unconditional --out {T}/out",
       5, {"{T}/prior.safetensors"}},
      {"generate", "--sampler that is a prior (wrong type)", none,
       "generate --length 300m --route straight --prior {S}/p/prior.safetensors --sampler "
       "{S}/p/prior.safetensors --unconditional --out {T}/out",
       5, {"{S}/p/prior.safetensors"}},
      // perceive
      {"perceive", "truncated GeoTIFF",
       [](const fs::path& t) { write_truncated(shared().dir / "map.tif", t / "map.tif"); },
       "perceive --in {T}/map.tif --out {T}/out.tif", 3, {"{T}/map.tif"}, "out.tif"},
      {"perceive", "3-band GeoTIFF (wrong size)",
       [](const fs::path& t) { write_tif(t / "rgb.tif", 64, 64, 3); },
       "perceive --in {T}/rgb.tif --out {T}/out.tif", 3, {"{T}/rgb.tif", "3 bands"}, "out.tif"},
      {"perceive", "GeoTIFF 100000 x 100000 px (sparse)",
       [](const fs::path& t) { write_tif(t / "huge.tif", 100000, 100000, 6, {}, true); },
       "perceive --in {T}/huge.tif --out {T}/out.tif", 3, {"{T}/huge.tif", "limit"}, "out.tif"},
      // refine
      {"refine", "truncated .npy",
       [=](const fs::path& t) {
         write_npy(t / "cut.npy", f4 + "(6, 16, 16), }", std::string(6 * 16 * 16 * 4 / 2, '\0'));
       },
       "refine --input {T}/cut.npy --out {T}/out", 3, {"{T}/cut.npy"}},
      {"refine", ".npy of 6 x 100000 x 100000 (huge)",
       [=](const fs::path& t) {
         write_npy(t / "huge.npy", f4 + "(6, 100000, 100000), }", std::string(64, '\0'));
       },
       "refine --input {T}/huge.npy --out {T}/out", 3, {"{T}/huge.npy", "limit"}},
      {"refine", ".npy of int32 (wrong type)",
       [=](const fs::path& t) {
         write_npy(t / "int.npy", "{'descr': '<i4', 'fortran_order': False, 'shape': (6, 16, 16), }",
                   std::string(6 * 16 * 16 * 4, '\0'));
       },
       "refine --input {T}/int.npy --out {T}/out", 3, {"{T}/int.npy", "float32"}},
      {"refine", "a 6-band uint8 GeoTIFF (wrong type)", none,
       "refine --input {S}/map.tif --out {T}/out", 3, {"{S}/map.tif"}},
  };
  return cs;
}

}  // namespace

TEST(BadInput, EveryCaseIsAClearErrorThatLeavesNothing) {
  ASSERT_EQ(shared().error, "");
  setenv("OMP_WAIT_POLICY", "PASSIVE", 1);  // no re-exec (omp_env.h): half the start-up time
  const auto shared_before = snapshot(shared().dir.path);
  const std::vector<Case> cases = catalogue();
  std::vector<std::unique_ptr<TempDir>> dirs;
  for (std::size_t i = 0; i < cases.size(); ++i) dirs.push_back(std::make_unique<TempDir>());
  std::vector<Result> results(cases.size());
  // Two at a time: process start-up (LibTorch) dominates.
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i; (i = next++) < cases.size();) results[i] = run_case(cases[i], dirs[i]->path);
  };
  auto a = std::async(std::launch::async, worker);
  worker();
  a.get();

  std::ofstream table;
  if (const char* p = std::getenv("MAPPRIOR_BAD_INPUT_TABLE")) {
    table.open(p);
    table << "| command | input | exit | message (first line, abridged) | output left | input "
             "unchanged |\n|---|---|---:|---|---|---|\n";
  }
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const Result& r = results[i];
    const std::string where = c.command + " / " + c.input + ": ";
    EXPECT_EQ(r.run.code, c.code) << where << r.run.err;
    const std::string err = lower(r.run.err);
    for (const auto& s : c.says)
      EXPECT_NE(err.find(lower(expand(s, dirs[i]->path))), std::string::npos)
          << where << "stderr lacks '" << expand(s, dirs[i]->path) << "':\n" << r.run.err;
    EXPECT_TRUE(r.out_absent) << where << c.out << " was left behind";
    EXPECT_TRUE(r.leftovers.empty()) << where << "leftover " << r.leftovers.front();
    EXPECT_TRUE(r.inputs_unchanged) << where << "an input changed";
    EXPECT_EQ(r.run.err.find("internal error"), std::string::npos) << where << r.run.err;
    if (table.is_open()) {
      std::string msg = first_line(r.run.err);
      for (const std::string& d : {dirs[i]->path.string() + "/", shared().dir.path.string() + "/"})
        for (std::size_t p; (p = msg.find(d)) != std::string::npos;) msg.erase(p, d.size());
      if (msg.size() > 150) msg = msg.substr(0, 147) + "...";
      for (std::size_t p = 0; (p = msg.find('|', p)) != std::string::npos; p += 2) msg.replace(p, 1, "\\|");
      std::fprintf(stderr, "%5.1f s  %s / %s\n", r.seconds, c.command.c_str(), c.input.c_str());
      table << "| " << c.command << " | " << c.input << " | " << r.run.code << " | " << msg << " | "
            << (r.out_absent && r.leftovers.empty() ? "none" : "LEFT") << " | "
            << (r.inputs_unchanged ? "yes" : "NO") << " |\n";
    }
  }
  EXPECT_TRUE(snapshot(shared().dir.path) == shared_before) << "a shared input changed";
}
