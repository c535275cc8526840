#pragma once
// Coloured PNG renderings of layout rasters, in the class palette.
//
//   RgbImage img = colorize(raster);                  // one RGB pixel per raster pixel
//   write_png(img, "out/overview.png");               // atomic
//   write_overview_png(raster, "out/overview.png", 4096);   // downsampled to <= 4096 px a side
#include <cstdint>
#include <filesystem>
#include <vector>

#include "mapprior/core/layout_raster.h"
#include "mapprior/core/map_source.h"

namespace mapprior {

namespace fs = std::filesystem;

struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes a pixel
  std::uint8_t* px(int row, int col) {
    return rgb.data() + (static_cast<std::size_t>(row) * width + col) * 3;
  }
};

// Paints background, then classes in a fixed order (drivable, carpark, walkway, ped_crossing,
// stop_line, divider) so paint shows over the road. Probability maps blend by p.
// Nodata pixels get nodata_color().
RgbImage colorize(const LayoutRaster& raster);
void write_png(const RgbImage& image, const fs::path& path);
// Colourises and downsamples (area-averaged colours) so the longer side is <= max_side pixels.
void write_overview_png(const LayoutRaster& raster, const fs::path& path, int max_side = 4096);
// The same from any MapSource, a block at a time (a whole-pixel reduction factor).
void write_overview_png(const MapSource& map, const fs::path& path, int max_side = 4096);

}  // namespace mapprior
