#include "mapprior/core/layout_raster.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "mapprior/core/map_source.h"
#include "mapprior/core/route.h"

namespace mapprior {

GeoReference GeoReference::local(double origin_x, double origin_y, double resolution) {
  GeoReference g;
  g.origin_x = origin_x;
  g.origin_y = origin_y;
  g.resolution = resolution;
  return g;
}

LayoutRaster::LayoutRaster(int width, int height, GeoReference g)
    : geo(std::move(g)), width_(width), height_(height) {
  if (width < 0 || height < 0) throw std::invalid_argument("LayoutRaster: negative size");
  data_.assign(static_cast<std::size_t>(kNumClasses) * plane_size(), 0);
}

LayoutRaster LayoutRaster::crop(int x0, int y0, int w, int h) const {
  GeoReference g = geo;
  Eigen::Vector2d o = geo.pixel_to_world(x0, y0);
  g.origin_x = o.x();
  g.origin_y = o.y();
  LayoutRaster out(w, h, g);
  out.is_probability = is_probability;
  out.metadata = metadata;
  bool partial = x0 < 0 || y0 < 0 || x0 + w > width_ || y0 + h > height_;
  if (partial || !valid_.empty()) out.valid_.assign(out.plane_size(), 0);
  int cx0 = std::max(0, x0), cy0 = std::max(0, y0);
  int cx1 = std::min(width_, x0 + w), cy1 = std::min(height_, y0 + h);
  if (cx1 <= cx0 || cy1 <= cy0) return out;
  for (int c = 0; c < kNumClasses; ++c)
    for (int y = cy0; y < cy1; ++y)
      std::copy_n(plane(c) + static_cast<std::size_t>(y) * width_ + cx0, cx1 - cx0,
                  out.plane(c) + static_cast<std::size_t>(y - y0) * w + (cx0 - x0));
  if (!out.valid_.empty())
    for (int y = cy0; y < cy1; ++y)
      for (int x = cx0; x < cx1; ++x)
        out.valid_[static_cast<std::size_t>(y - y0) * w + (x - x0)] = is_valid(y, x) ? 1 : 0;
  return out;
}

double LayoutRaster::class_fraction(int c) const {
  const std::uint8_t* p = plane(c);
  std::size_t n = 0, on = 0;
  for (std::size_t i = 0; i < plane_size(); ++i) {
    if (!valid_.empty() && !valid_[i]) continue;
    ++n;
    on += p[i] >= 128;
  }
  return n ? static_cast<double>(on) / static_cast<double>(n) : 0.0;
}

double route_on_class_fraction(const LayoutRaster& map, const Route& route, int cls,
                               double spacing) {
  return route_on_class_fraction(RasterSource(map), route, cls, spacing);
}

}  // namespace mapprior
