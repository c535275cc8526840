#pragma once
// The noisy probability map y' that `refine` takes from a BEV perception model: a NumPy .npy
// float32 array [6, H, W] (or [1, 6, H, W]) or a 6-band float GeoTIFF, values in [0, 1].
//
//   BevProbabilities y = read_bev_input("frame_0042.npy");   // InputError naming the fix
//   float p = y.at(LayoutClass::kWalkway, row, col);   // plane-major, row 0 is north
//   write_npy("y.npy", y.data.data(), {6, std::size_t(y.height), std::size_t(y.width)});
//   auto names = class_band_names();
//   write_probability_tif("y.tif", y.data.data(), 6, y.width, y.height, y.geo, names);
#include "mapprior/core/classes.h"
#include "mapprior/core/layout_raster.h"

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace mapprior {

namespace fs = std::filesystem;

// Largest accepted side of a BEV input, pixels (10 km at 0.5 m/px; 9.6 GB of float32 planes).
inline constexpr int kMaxBevSide = 20000;
// Values within this distance outside [0, 1] are float rounding and are clamped.
inline constexpr float kProbabilityTolerance = 1e-6f;

struct BevProbabilities {
  int width = 0, height = 0;  // pixels
  std::vector<float> data;    // plane-major [kNumClasses][height][width], values in [0, 1]
  // From the GeoTIFF; for a .npy (or a GeoTIFF without a geotransform) a local frame at
  // kMetersPerPixel with the raster's south-west corner at (0, 0): local(0, height * 0.5).
  GeoReference geo;
  bool georeferenced = false;  // the input carried a geotransform

  std::size_t plane_size() const { return static_cast<std::size_t>(width) * height; }
  const float* plane(int c) const { return data.data() + c * plane_size(); }
  float at(int c, int row, int col) const {
    return plane(c)[static_cast<std::size_t>(row) * width + col];
  }
  float at(LayoutClass c, int row, int col) const { return at(static_cast<int>(c), row, col); }
};

// Reads a .npy (recognised by its magic bytes) or any raster GDAL opens. Band / plane order is
// the class order of classes.h; GeoTIFF bands whose descriptions name the six classes are
// matched by name. Pixels a GeoTIFF marks as nodata read as 0. Throws InputError naming the
// file, the problem and the fix: wrong dtype, band count or shape, malformed or truncated file,
// NaN / Inf or values outside [0, 1] (with class, row and column). Never modifies the file.
BevProbabilities read_bev_input(const fs::path& path);

// Writes a C-order little-endian float32 array as .npy (format 1.0, as np.save), atomically.
// Throws InputError for a null data pointer with elements to write, OutputError when the file
// cannot be written.
void write_npy(const fs::path& path, const float* data, const std::vector<std::size_t>& shape);

// Writes plane-major float planes [bands][height][width] as a tiled, DEFLATE-compressed
// Float32 GeoTIFF (band descriptions = band_names when given; geotransform, CRS and the local
// frame's offset from geo, as write_geotiff), atomically. Values are written as they are (an
// uncertainty map need not lie in [0, 1]). Throws InputError for bad sizes, OutputError when
// the file cannot be written.
void write_probability_tif(const fs::path& path, const float* planes, int bands, int width,
                           int height, const GeoReference& geo,
                           const std::vector<std::string>& band_names = {});

// The six class names in band order, for write_probability_tif's band_names.
std::vector<std::string> class_band_names();

}  // namespace mapprior
