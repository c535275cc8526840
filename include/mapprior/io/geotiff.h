#pragma once
// GeoTIFF layer stacks through GDAL: the one writer every export reuses.
//
//   GeoTiffOptions opt;  opt.cog = true;
//   write_geotiff(raster, "out/map.tif", opt);        // atomic; 6 named uint8 bands
//   LayoutRaster back = read_geotiff("out/map.tif");   // InputError on a wrong band count
#include <filesystem>
#include <map>
#include <string>

#include "mapprior/core/layout_raster.h"

namespace mapprior {

namespace fs = std::filesystem;

struct GeoTiffOptions {
  bool tiled = true;                    // 256 x 256 internal tiles
  int tile_size = 256;                  // pixels
  std::string compression = "DEFLATE";  // GDAL COMPRESS= value
  bool cog = false;                     // Cloud-Optimized GeoTIFF (overviews, COG layout)
  bool separate = false;                // one single-band file per class: <stem>_<class>.tif
  int nodata = 0;                       // nodata value written where the raster is not mapped
  bool write_nodata = true;             // set nodata when the raster has a valid mask
};

// Writes raster.metadata as GDAL metadata tags (model, seed, route, version ...), band
// descriptions = class names, CRS and geotransform from raster.geo. Throws OutputError.
void write_geotiff(const LayoutRaster& raster, const fs::path& path,
                   const GeoTiffOptions& options = {});

// Reads a 6-band uint8 (or float [0,1]) GeoTIFF layer stack. Bands are matched to classes by
// description when present, else by order. Throws InputError naming the file and the problem.
LayoutRaster read_geotiff(const fs::path& path);

// Routes GDAL's own messages into the project logger (idempotent; call before any GDAL use).
void install_gdal_error_handler();

}  // namespace mapprior
