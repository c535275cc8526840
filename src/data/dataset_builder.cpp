#include "mapprior/data/dataset_builder.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <random>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/dir_cleanup.h"
#include "mapprior/core/error.h"
#include "mapprior/core/interrupt.h"
#include "mapprior/core/log.h"
#include "mapprior/core/progress.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/version.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/data/map_source.h"

namespace mapprior {

std::vector<DatasetSource> DatasetBuildOptions::default_sources() {
  const fs::path tools = "/usr/share/sumo/tools";
  const fs::path real = tools / "sumolib/scenario/scenarios/RealWorld";
  // acosta and pasubio overlap by about 1.2 km² of Bologna. Their offsets into one frame (that of
  // RealWorld/joined, their union) were measured by matching identical lane shapes: 185 lanes of
  // acosta and 105 of pasubio agree to 0.01 m.
  return {
      {"berlin_drt", tools / "game/DRT/osm.net.xml", false, 1.0, "", {0, 0}},
      {"bologna_acosta", real / "acosta/acosta_buslanes.net.xml", true, 1.0, "bologna",
       {346.83, 207.06}},
      {"bologna_pasubio", real / "pasubio/pasubio_buslanes.net.xml", true, 1.0, "bologna",
       {0.0, 783.69}},
  };
}

void DatasetBuildOptions::check() const {
  if (out.empty()) throw InputError("dataset build: --out is required");
  if (sources.empty()) throw InputError("dataset build: no sources given");
  if (train_windows < 1 || val_windows < 1)
    throw InputError("dataset build: --train and --val must be at least 1");
  if (window < 16 || window % 16 != 0)
    throw InputError("dataset build: --window must be a positive multiple of 16 pixels");
  if (!(road_centred >= 0 && road_centred <= 1))
    throw InputError("dataset build: --road-centred must be in [0, 1]");
  if (!(min_drivable >= 0 && min_drivable < 1))
    throw InputError("dataset build: --min-drivable must be in [0, 1)");
  if (!(holdout_x0 >= 0 && holdout_x0 < holdout_x1 && holdout_x1 <= 1))
    throw InputError("dataset build: the hold-out block needs 0 <= x0 < x1 <= 1");
  for (const auto& s : sources) {
    if (s.name.empty()) throw InputError("dataset build: a source has no name");
    require_input_file(s.path, "map source '" + s.name + "'");
    if (!(s.weight > 0)) throw InputError("dataset build: source " + s.name + " has weight <= 0");
  }
}

namespace {

// splitmix64: independent, reproducible streams per (seed, split, window index).
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Radius (metres) of the circle that holds a window at any rotation.
double footprint_radius(const DatasetBuildOptions& o, double resolution) {
  return 0.5 * o.window * resolution * std::sqrt(2.0) + resolution;
}

// Distance from a point to a box (0 inside).
double box_distance(const HoldoutBlock& b, double x, double y) {
  double dx = std::max({b.x0 - x, 0.0, x - b.x1});
  double dy = std::max({b.y0 - y, 0.0, y - b.y1});
  return std::hypot(dx, dy);
}

struct SplitRegion {
  std::vector<std::array<float, 2>> road_centres;  // metres
  double area = 0;                                  // m² of allowed centres
  double x0, y0, x1, y1;                            // bounding box of allowed centres (metres)
};

struct PreparedSource {
  DatasetSource source;
  LayoutRaster raster;
  HoldoutBlock block;
  SplitRegion region[2];  // 0 train, 1 val
};

bool allowed(const PreparedSource& s, int split, double x, double y, double radius) {
  const auto& g = s.raster.geo;
  double ex0 = g.origin_x, ey1 = g.origin_y;
  double ex1 = ex0 + s.raster.width() * g.resolution, ey0 = ey1 - s.raster.height() * g.resolution;
  // Keep the window's centre inside the mapped extent.
  if (x < ex0 || x > ex1 || y < ey0 || y > ey1) return false;
  if (split == 0) return box_distance(s.block, x, y) >= radius;
  return x >= s.block.x0 + radius && x <= s.block.x1 - radius && y >= s.block.y0 + radius &&
         y <= s.block.y1 - radius;
}

void prepare_regions(PreparedSource* s, const DatasetBuildOptions& o) {
  const auto& r = s->raster;
  const auto& g = r.geo;
  double radius = footprint_radius(o, g.resolution);
  const int stride = 2;  // pixels between candidate road centres
  for (int split = 0; split < 2; ++split) {
    SplitRegion& reg = s->region[split];
    std::size_t cells = 0;
    reg.x0 = reg.y0 = 1e300;
    reg.x1 = reg.y1 = -1e300;
    for (int row = 0; row < r.height(); row += stride) {
      for (int col = 0; col < r.width(); col += stride) {
        Eigen::Vector2d p = g.pixel_to_world(col + 0.5, row + 0.5);
        if (!allowed(*s, split, p.x(), p.y(), radius)) continue;
        ++cells;
        reg.x0 = std::min(reg.x0, p.x());
        reg.x1 = std::max(reg.x1, p.x());
        reg.y0 = std::min(reg.y0, p.y());
        reg.y1 = std::max(reg.y1, p.y());
        if (r.at(LayoutClass::kDrivable, row, col) >= 128)
          reg.road_centres.push_back({static_cast<float>(p.x()), static_cast<float>(p.y())});
      }
    }
    reg.area = static_cast<double>(cells) * stride * stride * g.resolution * g.resolution;
  }
}

void apply_dihedral(int flip, int size, int classes, std::uint8_t* data) {
  if (flip == 0) return;
  std::vector<std::uint8_t> tmp(static_cast<std::size_t>(size) * size);
  for (int c = 0; c < classes; ++c) {
    std::uint8_t* p = data + static_cast<std::size_t>(c) * size * size;
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        int sy = y, sx = x;
        if (flip & 2) sy = size - 1 - sy;
        if (flip & 4) sx = size - 1 - sx;
        if (flip & 1) std::swap(sx, sy);
        tmp[static_cast<std::size_t>(y) * size + x] = p[static_cast<std::size_t>(sy) * size + sx];
      }
    std::copy(tmp.begin(), tmp.end(), p);
  }
}

}  // namespace

void cut_window(const LayoutRaster& raster, double cx, double cy, double angle_deg, int flip,
                int size, std::uint8_t* out) {
  const auto& g = raster.geo;
  Eigen::Vector2d pc = g.world_to_pixel(cx, cy);  // continuous, corner-based
  const int patch = static_cast<int>(std::ceil(size * std::sqrt(2.0))) + 4;
  const int ox = static_cast<int>(std::floor(pc.x())) - patch / 2;
  const int oy = static_cast<int>(std::floor(pc.y())) - patch / 2;
  // OpenCV puts pixel centres at integer coordinates.
  cv::Point2f src_centre(static_cast<float>(pc.x() - ox - 0.5), static_cast<float>(pc.y() - oy - 0.5));
  cv::Mat m = cv::getRotationMatrix2D(src_centre, angle_deg, 1.0);
  m.at<double>(0, 2) += (size - 1) * 0.5 - src_centre.x;
  m.at<double>(1, 2) += (size - 1) * 0.5 - src_centre.y;
  cv::Mat src(patch, patch, CV_8U), dst;
  for (int c = 0; c < kNumClasses; ++c) {
    src.setTo(0);
    int x0 = std::max(0, ox), y0 = std::max(0, oy);
    int x1 = std::min(raster.width(), ox + patch), y1 = std::min(raster.height(), oy + patch);
    for (int y = y0; y < y1; ++y)
      std::copy_n(raster.plane(c) + static_cast<std::size_t>(y) * raster.width() + x0, x1 - x0,
                  src.ptr<std::uint8_t>(y - oy) + (x0 - ox));
    cv::warpAffine(src, dst, m, cv::Size(size, size), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    std::uint8_t* o = out + static_cast<std::size_t>(c) * size * size;
    for (int y = 0; y < size; ++y) {
      const std::uint8_t* d = dst.ptr<std::uint8_t>(y);
      for (int x = 0; x < size; ++x) o[static_cast<std::size_t>(y) * size + x] = d[x] >= 128;
    }
  }
  apply_dihedral(flip, size, kNumClasses, out);
}

HoldoutBlock holdout_block(const HoldoutBlock& e, const DatasetBuildOptions& o) {
  HoldoutBlock b = e;
  b.x0 = e.x0 + o.holdout_x0 * (e.x1 - e.x0);
  b.x1 = e.x0 + o.holdout_x1 * (e.x1 - e.x0);
  return b;
}

namespace {

struct SplitStats {
  std::array<double, kNumClasses> on{};
  double pixels = 0;
  std::vector<std::uint64_t> per_source;
};

SplitStats write_split(const std::vector<PreparedSource>& sources, const DatasetBuildOptions& o,
                       int split, const fs::path& path) {
  const char* name = split == 0 ? "train" : "val";
  const int n = split == 0 ? o.train_windows : o.val_windows;
  // Source probabilities: weight x usable area.
  std::vector<double> w;
  for (const auto& s : sources)
    w.push_back(s.region[split].road_centres.empty() ? 0.0 : s.source.weight * s.region[split].area);
  double total = 0;
  for (double v : w) total += v;
  if (total <= 0)
    throw InputError(std::string("dataset build: no ") + name +
                     " area with roads in any source; widen the hold-out block");

  const int size = o.window;
  const std::size_t vpw = static_cast<std::size_t>(kNumClasses) * size * size;
  const double resolution = sources.front().raster.geo.resolution;
  const double radius = footprint_radius(o, resolution);
  WindowDatasetWriter writer(path, kNumClasses, size, size);
  SplitStats stats;
  stats.per_source.assign(sources.size(), 0);
  Progress bar(std::string("cutting ") + name + " windows", static_cast<std::uint64_t>(n), "windows");

  const int batch = 256;
  std::vector<std::uint8_t> buf(vpw * batch);
  std::vector<WindowRecord> recs(batch);
  const int nthreads = std::max(1, std::min(thread_count(), 16));
  for (int b0 = 0; b0 < n; b0 += batch) {
    if (interrupted()) throw Interrupted("dataset build interrupted; nothing was written");
    const int bn = std::min(batch, n - b0);
    std::vector<std::string> errors(static_cast<std::size_t>(nthreads));
    auto work = [&](int t) {
      for (int j = t; j < bn; j += nthreads) {
        const int i = b0 + j;
        std::mt19937_64 rng(mix(o.seed * 0x100000001b3ULL + static_cast<std::uint64_t>(split) * 0x51ed27ULL +
                                static_cast<std::uint64_t>(i)));
        std::uniform_real_distribution<double> u(0.0, 1.0);
        std::discrete_distribution<int> pick(w.begin(), w.end());
        std::uint8_t* out = buf.data() + vpw * static_cast<std::size_t>(j);
        bool ok = false;
        for (int attempt = 0; attempt < o.max_attempts && !ok; ++attempt) {
          int si = pick(rng);
          const PreparedSource& s = sources[static_cast<std::size_t>(si)];
          const SplitRegion& reg = s.region[split];
          double cx, cy;
          if (u(rng) < o.road_centred) {
            const auto& c = reg.road_centres[static_cast<std::size_t>(
                u(rng) * static_cast<double>(reg.road_centres.size())) % reg.road_centres.size()];
            cx = c[0] + (u(rng) - 0.5) * 2 * resolution;
            cy = c[1] + (u(rng) - 0.5) * 2 * resolution;
          } else {
            cx = reg.x0 + u(rng) * (reg.x1 - reg.x0);
            cy = reg.y0 + u(rng) * (reg.y1 - reg.y0);
          }
          if (!allowed(s, split, cx, cy, radius)) continue;
          double angle = u(rng) * 360.0;
          int flip = static_cast<int>(u(rng) * 8) & 7;
          cut_window(s.raster, cx, cy, angle, flip, size, out);
          std::size_t on = 0;
          for (std::size_t k = 0; k < static_cast<std::size_t>(size) * size; ++k) on += out[k];
          if (static_cast<double>(on) < o.min_drivable * size * size) continue;
          recs[static_cast<std::size_t>(j)] = {static_cast<std::uint16_t>(si), static_cast<std::uint8_t>(flip), 0,
                                               static_cast<float>(angle), static_cast<float>(cx),
                                               static_cast<float>(cy)};
          ok = true;
        }
        if (!ok && errors[static_cast<std::size_t>(t)].empty())
          errors[static_cast<std::size_t>(t)] =
              std::string("dataset build: could not find a ") + name + " window with >= " +
              std::to_string(o.min_drivable * 100) + "% drivable area in " +
              std::to_string(o.max_attempts) + " attempts; lower --min-drivable";
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < nthreads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& th : pool) th.join();
    for (const auto& e : errors)
      if (!e.empty()) throw InputError(e);
    for (int j = 0; j < bn; ++j) {
      const std::uint8_t* win = buf.data() + vpw * static_cast<std::size_t>(j);
      writer.append(win, recs[static_cast<std::size_t>(j)]);
      for (int c = 0; c < kNumClasses; ++c) {
        std::size_t on = 0;
        const std::uint8_t* p = win + static_cast<std::size_t>(c) * size * size;
        for (int k = 0; k < size * size; ++k) on += p[k];
        stats.on[static_cast<std::size_t>(c)] += static_cast<double>(on);
      }
      stats.pixels += static_cast<double>(size) * size;
      stats.per_source[recs[static_cast<std::size_t>(j)].source]++;
    }
    bar.set(static_cast<std::uint64_t>(b0 + bn));
  }
  bar.finish();
  writer.close();
  return stats;
}

nlohmann::json stats_json(const SplitStats& s, const std::vector<PreparedSource>& sources,
                          std::uint64_t windows) {
  nlohmann::json j;
  j["windows"] = windows;
  for (int c = 0; c < kNumClasses; ++c)
    j["class_fractions"][class_name(c)] = s.pixels > 0 ? s.on[static_cast<std::size_t>(c)] / s.pixels : 0.0;
  for (std::size_t i = 0; i < sources.size(); ++i)
    j["windows_per_source"][sources[i].source.name] = s.per_source[i];
  return j;
}

}  // namespace

DatasetManifest build_dataset(const DatasetBuildOptions& o) {
  o.check();
  // A failed build (a bad source, Ctrl-C) leaves no --out directory it made.
  RemoveIfEmpty cleanup(o.out);
  ensure_writable_dir(o.out);
  InterruptGuard guard;
  auto t0 = std::chrono::steady_clock::now();

  std::vector<PreparedSource> sources;
  for (const auto& src : o.sources) {
    auto ts = std::chrono::steady_clock::now();
    MapReadOptions ro;
    ro.rebuild_sidewalks = src.rebuild_sidewalks;
    PreparedSource p;
    p.source = src;
    p.raster = read_map(src.path, ro);
    if (p.raster.empty()) throw InputError(src.path.string() + ": map source rasterized to nothing");
    if (std::abs(p.raster.geo.resolution - kMetersPerPixel) > 1e-9)
      throw InputError(src.path.string() + ": resolution must be 0.5 m/px for training windows");
    log::debug() << "read " << src.name << " in "
                 << std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count()
                 << " s";
    sources.push_back(std::move(p));
  }

  // One block per frame, on the union of its sources' extents, then back into each local frame.
  auto frame_of = [](const PreparedSource& s) {
    return s.source.frame.empty() ? "source:" + s.source.name : s.source.frame;
  };
  std::map<std::string, HoldoutBlock> frame_extent;
  for (const auto& s : sources) {
    const auto& g = s.raster.geo;
    const Eigen::Vector2d& off = s.source.frame_offset;
    HoldoutBlock e{g.origin_x + off.x(), g.origin_y - s.raster.height() * g.resolution + off.y(),
                   g.origin_x + s.raster.width() * g.resolution + off.x(), g.origin_y + off.y()};
    auto it = frame_extent.find(frame_of(s));
    if (it == frame_extent.end()) {
      frame_extent[frame_of(s)] = e;
    } else {
      HoldoutBlock& u = it->second;
      u = {std::min(u.x0, e.x0), std::min(u.y0, e.y0), std::max(u.x1, e.x1), std::max(u.y1, e.y1)};
    }
  }
  for (auto& s : sources) {
    HoldoutBlock fb = holdout_block(frame_extent[frame_of(s)], o);
    const Eigen::Vector2d& off = s.source.frame_offset;
    s.block = {fb.x0 - off.x(), fb.y0 - off.y(), fb.x1 - off.x(), fb.y1 - off.y()};
    prepare_regions(&s, o);
    log::info() << "source " << s.source.name << ": " << s.raster.width() << " x "
                << s.raster.height() << " px, drivable " << s.raster.class_fraction(0) * 100
                << "%, train area " << s.region[0].area / 1e6 << " km², val area "
                << s.region[1].area / 1e6 << " km²";
  }

  nlohmann::json m;
  m["format"] = {{"file", "mapprior window file (core/window_dataset.h)"},
                 {"magic", "MPWIN001"},
                 {"classes", kNumClasses},
                 {"height", o.window},
                 {"width", o.window},
                 {"resolution_m", kMetersPerPixel},
                 {"bit_order", "plane-major, row-major, LSB first"}};
  for (int c = 0; c < kNumClasses; ++c) m["class_names"].push_back(class_name(c));
  m["seed"] = o.seed;
  m["mapprior_version"] = MAPPRIOR_VERSION;
  m["options"] = {{"road_centred", o.road_centred},
                  {"min_drivable", o.min_drivable},
                  {"holdout_x", {o.holdout_x0, o.holdout_x1}},
                  {"rotations", "uniform [0, 360) degrees, then one of the 8 dihedral transforms"},
                  {"split_rule",
                   "val window centres lie at least the window's circumscribed radius inside the "
                   "block; train window centres at least that radius outside it, so no train "
                   "window touches a val block"}};
  for (const auto& s : sources) {
    const auto& g = s.raster.geo;
    m["sources"].push_back({{"name", s.source.name},
                            {"path", s.source.path.string()},
                            {"rebuild_sidewalks", s.source.rebuild_sidewalks},
                            {"size_px", {s.raster.width(), s.raster.height()}},
                            {"extent_m",
                             {g.origin_x, g.origin_y - s.raster.height() * g.resolution,
                              g.origin_x + s.raster.width() * g.resolution, g.origin_y}},
                            {"crs", g.crs},
                            {"train_area_km2", s.region[0].area / 1e6},
                            {"val_area_km2", s.region[1].area / 1e6}});
    m["blocks"].push_back({{"source", s.source.name},
                           {"frame", frame_of(s)},
                           {"frame_offset", {s.source.frame_offset.x(), s.source.frame_offset.y()}},
                           {"split", "val"},
                           {"x0", s.block.x0},
                           {"y0", s.block.y0},
                           {"x1", s.block.x1},
                           {"y1", s.block.y1}});
  }

  // Both files appear only when both are complete.
  fs::path tmp_dir = o.out / (".build-tmp-" + std::to_string(o.seed));
  fs::remove_all(tmp_dir);
  fs::create_directories(tmp_dir);
  try {
    SplitStats tr = write_split(sources, o, 0, tmp_dir / "train.mpw");
    SplitStats va = write_split(sources, o, 1, tmp_dir / "val.mpw");
    m["splits"]["train"] = stats_json(tr, sources, static_cast<std::uint64_t>(o.train_windows));
    m["splits"]["val"] = stats_json(va, sources, static_cast<std::uint64_t>(o.val_windows));
    m["build_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    write_file_atomic(tmp_dir / "manifest.json", m.dump(2) + "\n");
    // manifest last: a reader that sees manifest.json sees complete window files.
    fs::remove(o.out / "manifest.json");
    fs::rename(tmp_dir / "train.mpw", o.out / "train.mpw");
    fs::rename(tmp_dir / "val.mpw", o.out / "val.mpw");
    fs::rename(tmp_dir / "manifest.json", o.out / "manifest.json");
    fs::remove_all(tmp_dir);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp_dir, ec);
    throw;
  }
  cleanup.armed = false;
  log::info() << "wrote " << o.train_windows << " train and " << o.val_windows
              << " val windows to " << o.out.string();
  return {m};
}

}  // namespace mapprior
