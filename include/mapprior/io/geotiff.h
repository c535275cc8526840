#pragma once
// GeoTIFF layer stacks through GDAL: the one writer every export reuses.
//
//   GeoTiffOptions opt;  opt.cog = true;
//   write_geotiff(raster, "out/map.tif", opt);        // atomic; 6 named uint8 bands
//   LayoutRaster back = read_geotiff("out/map.tif");   // InputError on a wrong band count
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "mapprior/core/layout_raster.h"
#include "mapprior/core/map_source.h"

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
  // Throws InputError when a field is out of range (tile size not a multiple of 16 ...).
  void check() const;
};

// Nodata: when raster.valid() is non-empty, unmapped pixels hold `nodata` in every band, the
// bands carry that nodata value (what gdalinfo and QGIS show) and an internal per-dataset mask
// records exactly which pixels are mapped, because 0 is also the value of an absent class.
// Reserved metadata tags: MAPPRIOR_VERSION, MAPPRIOR_PROBABILITY (1 = values are p * 255),
// MAPPRIOR_CRS_OFFSET ("x y": the local frame's offset, so local coordinates round-trip) and,
// for separate files, MAPPRIOR_CLASS: set from the raster, never from raster.metadata. Any other
// key (MAPPRIOR_TOKEN_PX, MAPPRIOR_SEED ... included) round-trips through raster.metadata.

// Writes raster.metadata as GDAL metadata tags (model, seed, route, version ...), band
// descriptions = class names, CRS and geotransform from raster.geo. Throws OutputError.
void write_geotiff(const LayoutRaster& raster, const fs::path& path,
                   const GeoTiffOptions& options = {});
// The same from any MapSource, a block at a time; blocks the source has no data in stay sparse.
void write_geotiff(const MapSource& raster, const fs::path& path,
                   const GeoTiffOptions& options = {});

// Paths written by write_geotiff with options.separate: <dir>/<stem>_<class>.tif, in class order.
std::vector<fs::path> separate_geotiff_paths(const fs::path& path);

// Reads a 6-band uint8 (or float [0,1]) GeoTIFF layer stack. Bands are matched to classes by
// description when present, else by order. Throws InputError naming the file and the problem.
// uint8: probability when tagged MAPPRIOR_PROBABILITY=1 or when a value other than 0/255 occurs;
// bands holding only 0/1 are class masks scaled to 0/255. float32/64: p in [0, 1], stored p * 255.
// The mask (per-dataset mask, else per-band nodata: unmapped where every band is nodata) fills
// raster.valid(); a file with no mask leaves it empty.
LayoutRaster read_geotiff(const fs::path& path);

// Routes GDAL's own messages into the project logger (idempotent; call before any GDAL use).
void install_gdal_error_handler();

}  // namespace mapprior
