#include "mapprior/io/png.h"

#include <algorithm>
#include <array>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"

namespace mapprior {

namespace {
// Areas first, then paint, so markings show over the road surface.
constexpr std::array<LayoutClass, kNumClasses> kPaintOrder = {
    LayoutClass::kDrivable,    LayoutClass::kCarpark,  LayoutClass::kWalkway,
    LayoutClass::kPedCrossing, LayoutClass::kStopLine, LayoutClass::kDivider};

// a + (b - a) * v / 255, rounded.
inline std::uint8_t blend(std::uint8_t a, std::uint8_t b, int v) {
  return static_cast<std::uint8_t>((a * (255 - v) + b * v + 127) / 255);
}
}  // namespace

RgbImage colorize(const LayoutRaster& raster) {
  RgbImage img;
  img.width = raster.width();
  img.height = raster.height();
  img.rgb.resize(raster.plane_size() * 3);
  const Rgb bg = background_color(), nd = nodata_color();
  for (std::size_t i = 0; i < raster.plane_size(); ++i) {
    std::uint8_t* p = img.rgb.data() + i * 3;
    if (!raster.valid().empty() && !raster.valid()[i]) {
      p[0] = nd.r, p[1] = nd.g, p[2] = nd.b;
      continue;
    }
    p[0] = bg.r, p[1] = bg.g, p[2] = bg.b;
    for (LayoutClass lc : kPaintOrder) {
      const int c = static_cast<int>(lc);
      const int v = raster.plane(c)[i];
      if (!v) continue;
      const Rgb col = class_color(c);
      // Binary maps paint with full opacity at 255; probability maps blend by p.
      p[0] = blend(p[0], col.r, v);
      p[1] = blend(p[1], col.g, v);
      p[2] = blend(p[2], col.b, v);
    }
  }
  return img;
}

void write_png(const RgbImage& image, const fs::path& path) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw InputError(path.string() + ": the image is empty or its size does not match; nothing "
                                     "to write");
  cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> bytes;
  // Encode to memory: imwrite picks the codec from the extension, which a temp name lacks.
  if (!cv::imencode(".png", bgr, bytes, {cv::IMWRITE_PNG_COMPRESSION, 6}))
    throw OutputError(path.string() + ": PNG encoding failed");
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

void write_overview_png(const LayoutRaster& raster, const fs::path& path, int max_side) {
  if (raster.empty())
    throw InputError(path.string() + ": the raster is empty; nothing to draw");
  if (max_side < 1)
    throw InputError("overview size " + std::to_string(max_side) + " px must be at least 1");
  RgbImage full = colorize(raster);
  const int longest = std::max(full.width, full.height);
  if (longest <= max_side) {
    write_png(full, path);
    return;
  }
  const double scale = static_cast<double>(max_side) / longest;
  const int w = std::max(1, static_cast<int>(std::lround(full.width * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(full.height * scale)));
  cv::Mat src(full.height, full.width, CV_8UC3, full.rgb.data());
  RgbImage small;
  small.width = w;
  small.height = h;
  small.rgb.resize(static_cast<std::size_t>(w) * h * 3);
  cv::Mat dst(h, w, CV_8UC3, small.rgb.data());
  cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);  // area-averaged colours
  write_png(small, path);
}

void write_overview_png(const MapSource& map, const fs::path& path, int max_side) {
  if (const LayoutRaster* whole = map.in_memory()) return write_overview_png(*whole, path, max_side);
  if (map.width() == 0 || map.height() == 0)
    throw InputError(path.string() + ": the raster is empty; nothing to draw");
  if (max_side < 1)
    throw InputError("overview size " + std::to_string(max_side) + " px must be at least 1");
  // A whole-pixel reduction factor, so blocks of 256 * f map pixels become 256 overview pixels.
  const int longest = std::max(map.width(), map.height());
  const int f = std::max(1, (longest + max_side - 1) / max_side);
  RgbImage out;
  out.width = (map.width() + f - 1) / f;
  out.height = (map.height() + f - 1) / f;
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  const Rgb nd = nodata_color();
  for (std::size_t i = 0; i < out.rgb.size(); i += 3) {
    out.rgb[i] = nd.r;
    out.rgb[i + 1] = nd.g;
    out.rgb[i + 2] = nd.b;
  }
  const int block = 256 * f;
  for (int y0 = 0; y0 < map.height(); y0 += block)
    for (int x0 = 0; x0 < map.width(); x0 += block) {
      const int bw = std::min(block, map.width() - x0), bh = std::min(block, map.height() - y0);
      if (!map.may_have_data(x0, y0, bw, bh)) continue;
      RgbImage full = colorize(map.window(x0, y0, bw, bh));
      const int ow = std::min((bw + f - 1) / f, out.width - x0 / f);
      const int oh = std::min((bh + f - 1) / f, out.height - y0 / f);
      cv::Mat src(full.height, full.width, CV_8UC3, full.rgb.data());
      cv::Mat dst(out.height, out.width, CV_8UC3, out.rgb.data());
      cv::Mat roi = dst(cv::Rect(x0 / f, y0 / f, ow, oh));
      if (f == 1)
        src.copyTo(roi);
      else
        cv::resize(src, roi, roi.size(), 0, 0, cv::INTER_AREA);
    }
  write_png(out, path);
}

}  // namespace mapprior
