#include "mapprior/io/strips.h"

#include <cmath>
#include <cstdio>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/io/png.h"

namespace mapprior {

namespace {

constexpr int kFooter = 46;       // pixels under each strip for legend and label
constexpr int kMinCanvas = 780;   // pixels: wide enough for the legend on a short strip

// Copies the six class values of the map pixel under world point p, or marks nodata.
inline void sample(const LayoutRaster& map, const Vec2& p, LayoutRaster& out, std::size_t i) {
  Eigen::Vector2d px = map.geo.world_to_pixel(p.x(), p.y());
  const int col = static_cast<int>(std::floor(px.x())), row = static_cast<int>(std::floor(px.y()));
  if (col < 0 || row < 0 || col >= map.width() || row >= map.height() || !map.is_valid(row, col)) {
    out.valid()[i] = 0;
    return;
  }
  const std::size_t j = static_cast<std::size_t>(row) * map.width() + col;
  for (int c = 0; c < kNumClasses; ++c) out.plane(c)[i] = map.plane(c)[j];
}

cv::Scalar bgr(Rgb c) { return cv::Scalar(c.b, c.g, c.r); }

// The strip image on a canvas with a legend and a label below it.
cv::Mat compose(const LayoutRaster& view, const std::string& label,
                const std::vector<std::pair<int, std::string>>& ticks, bool legend) {
  RgbImage img = colorize(view);
  cv::Mat rgb(img.height, img.width, CV_8UC3, img.rgb.data());
  const int w = legend ? std::max(img.width, kMinCanvas) : img.width;
  const int h = img.height + (legend ? kFooter : 0);
  cv::Mat canvas(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::cvtColor(rgb, canvas(cv::Rect(0, 0, img.width, img.height)), cv::COLOR_RGB2BGR);
  if (!legend) return canvas;
  const int y0 = img.height;
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  for (const auto& [x, text] : ticks) {
    cv::line(canvas, {x, y0}, {x, y0 + 5}, cv::Scalar(0, 0, 0), 1);
    if (!text.empty()) cv::putText(canvas, text, {x + 2, y0 + 15}, font, 0.38, {0, 0, 0}, 1);
  }
  int x = 4;
  const int ly = y0 + 22;
  for (int c = 0; c < kNumClasses; ++c) {
    cv::rectangle(canvas, cv::Rect(x, ly, 12, 12), bgr(class_color(c)), cv::FILLED);
    cv::rectangle(canvas, cv::Rect(x, ly, 12, 12), cv::Scalar(0, 0, 0), 1);
    cv::putText(canvas, class_name(c), {x + 16, ly + 11}, font, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
    int base = 0;
    x += 16 + cv::getTextSize(class_name(c), font, 0.4, 1, &base).width + 12;
  }
  int base = 0;
  cv::Size ts = cv::getTextSize(label, font, 0.45, 1, &base);
  cv::putText(canvas, label, {std::max(x, w - ts.width - 6), ly + 11}, font, 0.45, {0, 0, 0}, 1,
              cv::LINE_AA);
  return canvas;
}

void save(const cv::Mat& bgr_img, const fs::path& path) {
  RgbImage out;
  out.width = bgr_img.cols;
  out.height = bgr_img.rows;
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  cv::Mat dst(out.height, out.width, CV_8UC3, out.rgb.data());
  cv::cvtColor(bgr_img, dst, cv::COLOR_BGR2RGB);
  write_png(out, path);
}

std::string fmt(const char* f, double a, double b) {
  char buf[128];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

void StripOptions::check() const {
  if (!(strip_length >= 1.0))
    throw InputError("--strip-length " + std::to_string(strip_length) + " m must be >= 1");
  if (!(half_width > 0.0) || half_width > 1000.0)
    throw InputError("strip half width " + std::to_string(half_width) + " m must be in (0, 1000]");
  if (!(resolution > 0.0)) throw InputError("strip resolution must be > 0 m/px");
  if (strip_length / resolution > 60000)
    throw InputError("--strip-length " + std::to_string(strip_length) +
                     " m is more than 60000 px at this resolution; use shorter strips");
  if (smoothing < 0.0) throw InputError("strip smoothing must be >= 0 m");
}

LayoutRaster straighten(const LayoutRaster& map, const Route& route, double s0, double s1,
                        const StripOptions& o) {
  o.check();
  const int w = std::max(1, static_cast<int>(std::ceil((s1 - s0) / o.resolution - 1e-9)));
  const int h = std::max(1, static_cast<int>(std::lround(2 * o.half_width / o.resolution)));
  LayoutRaster out(w, h, GeoReference::local(s0, o.half_width, o.resolution));
  out.is_probability = map.is_probability;
  out.valid().assign(out.plane_size(), 1);
  for (int col = 0; col < w; ++col) {
    const double s = s0 + (col + 0.5) * o.resolution;
    if (s > route.length()) {  // past the end of the route
      for (int row = 0; row < h; ++row) out.valid()[static_cast<std::size_t>(row) * w + col] = 0;
      continue;
    }
    const Vec2 p = route.point_at(s), t = route.direction_at(s, o.smoothing);
    const Vec2 left(-t.y(), t.x());
    for (int row = 0; row < h; ++row) {
      const double d = o.half_width - (row + 0.5) * o.resolution;
      sample(map, p + d * left, out, static_cast<std::size_t>(row) * w + col);
    }
  }
  return out;
}

std::vector<fs::path> write_route_strips(const LayoutRaster& map, const Route& route,
                                         const fs::path& dir, const StripOptions& o) {
  return write_route_strips(RasterSource(map), route, dir, o);
}

std::vector<fs::path> write_route_strips(const MapSource& map, const Route& route,
                                         const fs::path& dir, const StripOptions& o) {
  o.check();
  if (route.empty()) throw InputError("PNG strips need a route with at least 2 points");
  fs::create_directories(dir);
  std::vector<fs::path> files;
  const double len = route.length();
  const int n = std::max(1, static_cast<int>(std::ceil(len / o.strip_length - 1e-9)));
  for (int k = 0; k < n; ++k) {
    const double s0 = k * o.strip_length, s1 = std::min(len, s0 + o.strip_length);
    // A source on disk is read around this strip only.
    LayoutRaster part;
    LayoutRaster view = straighten(
        view_around(map, route_piece_box(route, s0, s1), o.half_width + 2 * o.resolution, part),
        route, s0, s1, o);
    std::vector<std::pair<int, std::string>> ticks;  // every 100 m, labelled every 500 m
    for (double s = std::ceil(s0 / 100.0) * 100.0; s <= s1 + 1e-9; s += 100.0) {
      const int x = static_cast<int>(std::lround((s - s0) / o.resolution));
      const bool major = std::fmod(s, 500.0) < 1e-6;
      ticks.emplace_back(std::min(x, view.width() - 1), major ? fmt("%.1f km", s / 1000, 0) : "");
    }
    char name[32];
    std::snprintf(name, sizeof name, "strip_%03d.png", k);
    save(compose(view, fmt("%.3f - %.3f km", s0 / 1000, s1 / 1000), ticks, o.legend),
         dir / name);
    files.push_back(dir / name);
  }
  log::debug() << "wrote " << files.size() << " strips of " << o.strip_length << " m";
  return files;
}

std::vector<fs::path> write_tiles(const LayoutRaster& map, const fs::path& dir,
                                  const StripOptions& o) {
  o.check();
  if (map.empty()) throw InputError("the map is empty; no tiles to draw");
  fs::create_directories(dir);
  const int tile = std::max(1, static_cast<int>(std::lround(o.strip_length / map.geo.resolution)));
  std::vector<fs::path> files;
  for (int ty = 0; ty * tile < map.height(); ++ty)
    for (int tx = 0; tx * tile < map.width(); ++tx) {
      const int w = std::min(tile, map.width() - tx * tile);
      const int h = std::min(tile, map.height() - ty * tile);
      LayoutRaster view = map.crop(tx * tile, ty * tile, w, h);
      bool any = view.valid().empty();
      for (std::size_t i = 0; !any && i < view.valid().size(); ++i) any = view.valid()[i];
      if (!any) continue;
      const Vec2 nw = map.geo.pixel_to_world(tx * tile, ty * tile);
      std::vector<std::pair<int, std::string>> ticks;
      char label[160];
      std::snprintf(label, sizeof label, "tile r%d c%d: x %.0f..%.0f m, y %.0f..%.0f m", ty, tx,
                    nw.x(), nw.x() + w * map.geo.resolution, nw.y() - h * map.geo.resolution,
                    nw.y());
      for (double m = 0; m <= w * map.geo.resolution + 1e-9; m += 100.0)
        ticks.emplace_back(std::min(static_cast<int>(std::lround(m / map.geo.resolution)), w - 1),
                           std::fmod(m, 500.0) < 1e-6 ? fmt("%.0f m", nw.x() + m, 0) : "");
      char name[48];
      std::snprintf(name, sizeof name, "tile_r%02d_c%02d.png", ty, tx);
      save(compose(view, label, ticks, o.legend), dir / name);
      files.push_back(dir / name);
    }
  return files;
}

}  // namespace mapprior
