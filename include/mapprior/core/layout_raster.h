#pragma once
// A georeferenced stack of the six class layers at a fixed resolution.
// Values are uint8: 0 absent, 255 present; probability maps store p * 255.
//
//   LayoutRaster r(400, 300, GeoReference::local(0.0, 150.0));   // 200 m x 150 m at 0.5 m/px
//   r.at(kDrivable, row, col) = 255;
//   Eigen::Vector2d xy = r.geo.pixel_to_world(col + 0.5, row + 0.5);   // pixel centre, metres
//   LayoutRaster w = r.crop(10, 10, 192, 192);
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mapprior/core/classes.h"

namespace mapprior {

// Maps pixel corners to the local metric frame (x east, y north; row 0 is north) and the local
// frame to a CRS: crs_coordinate = local + crs_offset.
struct GeoReference {
  double origin_x = 0.0;  // metres: x of the west edge of column 0
  double origin_y = 0.0;  // metres: y of the north edge of row 0
  double resolution = kMetersPerPixel;  // metres per pixel
  std::string crs;  // WKT or PROJ string; empty = an unreferenced local frame
  Eigen::Vector2d crs_offset = Eigen::Vector2d::Zero();  // metres, added to local coordinates

  static GeoReference local(double origin_x, double origin_y, double resolution = kMetersPerPixel);

  // Continuous pixel coordinates (col, row), corner-based: (0.5, 0.5) is the first pixel's centre.
  Eigen::Vector2d pixel_to_world(double col, double row) const {
    return {origin_x + col * resolution, origin_y - row * resolution};
  }
  Eigen::Vector2d world_to_pixel(double x, double y) const {
    return {(x - origin_x) / resolution, (origin_y - y) / resolution};
  }
  // GDAL geotransform in CRS coordinates.
  std::array<double, 6> geotransform() const {
    return {origin_x + crs_offset.x(), resolution, 0.0, origin_y + crs_offset.y(), 0.0,
            -resolution};
  }
};

class LayoutRaster {
 public:
  LayoutRaster() = default;
  LayoutRaster(int width, int height, GeoReference geo = {});

  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return width_ == 0 || height_ == 0; }
  std::size_t plane_size() const { return static_cast<std::size_t>(width_) * height_; }

  // Row-major plane of one class.
  std::uint8_t* plane(int c) { return data_.data() + static_cast<std::size_t>(c) * plane_size(); }
  const std::uint8_t* plane(int c) const {
    return data_.data() + static_cast<std::size_t>(c) * plane_size();
  }
  std::uint8_t& at(int c, int row, int col) {
    return plane(c)[static_cast<std::size_t>(row) * width_ + col];
  }
  std::uint8_t at(int c, int row, int col) const {
    return plane(c)[static_cast<std::size_t>(row) * width_ + col];
  }
  std::uint8_t& at(LayoutClass c, int row, int col) { return at(static_cast<int>(c), row, col); }
  std::uint8_t at(LayoutClass c, int row, int col) const {
    return at(static_cast<int>(c), row, col);
  }
  std::vector<std::uint8_t>& data() { return data_; }
  const std::vector<std::uint8_t>& data() const { return data_; }

  // Optional mask of mapped pixels (1 mapped, 0 nodata). Empty means every pixel is mapped.
  std::vector<std::uint8_t>& valid() { return valid_; }
  const std::vector<std::uint8_t>& valid() const { return valid_; }
  bool is_valid(int row, int col) const {
    return valid_.empty() || valid_[static_cast<std::size_t>(row) * width_ + col] != 0;
  }

  // A copy of the rectangle [x0, x0+w) x [y0, y0+h); parts outside are zero and nodata.
  LayoutRaster crop(int x0, int y0, int w, int h) const;
  // Fraction of (valid) pixels whose class value is >= 128.
  double class_fraction(int c) const;

  GeoReference geo;
  bool is_probability = false;  // values are p * 255, not 0/255
  std::map<std::string, std::string> metadata;  // model, seed, route, version, source ...

 private:
  int width_ = 0, height_ = 0;
  std::vector<std::uint8_t> data_;   // kNumClasses planes
  std::vector<std::uint8_t> valid_;  // empty or width*height
};

// Fraction of the route's length whose centre line lies on class `cls` (value >= 128), sampled
// every `spacing` metres; points off the raster or on nodata count as off. The route-following
// check of `generate` (>= 95% on drivable area).
class Route;
double route_on_class_fraction(const LayoutRaster& map, const Route& route, int cls,
                               double spacing = 0.5);

}  // namespace mapprior
