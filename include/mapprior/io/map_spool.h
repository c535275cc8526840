#pragma once
// Maps too large for memory: a sparse, tiled GeoTIFF written a tile at a time and read back a
// window at a time. generate decodes into one and exports from it, so its memory grows with
// the route and not with the route's bounding box.
//
//   MapSpool spool(tmp, width, height, geo, 192);     // nothing stored yet: all nodata
//   spool.set_metadata(tags);
//   spool.write(x0, y0, tile);                        // tile.valid() is its nodata mask
//   spool.close();
//   GeoTiffSource map(tmp);                           // a MapSource: window(), may_have_data()
//   export_map(map, &route, "out", options);
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "mapprior/core/map_source.h"

class GDALDataset;

namespace mapprior {

namespace fs = std::filesystem;

class MapSpool {
 public:
  // Creates `path` (DEFLATE level 1, block x block tiles, sparse, BigTIFF). OutputError when it
  // cannot.
  MapSpool(const fs::path& path, int width, int height, const GeoReference& geo, int block);
  ~MapSpool();
  MapSpool(const MapSpool&) = delete;
  MapSpool& operator=(const MapSpool&) = delete;
  void set_metadata(const std::map<std::string, std::string>& tags, bool is_probability = false);
  // Writes the tile's class planes and mask at pixel (x0, y0); it must lie inside the map.
  // Tiles aligned to the block grid are written without reading anything back.
  void write(int x0, int y0, const LayoutRaster& tile);
  // Flushes and closes; OutputError (with a disk-full hint) when that fails.
  void close();

 private:
  fs::path path_;
  GDALDataset* ds_ = nullptr;
};

// A six-band uint8 layer stack on disk as a MapSource (bands matched to classes as
// read_geotiff does). InputError when the file is not one.
class GeoTiffSource : public MapSource {
 public:
  explicit GeoTiffSource(const fs::path& path);
  ~GeoTiffSource() override;
  GeoTiffSource(const GeoTiffSource&) = delete;
  GeoTiffSource& operator=(const GeoTiffSource&) = delete;
  int width() const override { return width_; }
  int height() const override { return height_; }
  const GeoReference& geo() const override { return geo_; }
  bool is_probability() const override { return probability_; }
  const std::map<std::string, std::string>& metadata() const override { return metadata_; }
  bool has_mask() const override { return masked_; }
  LayoutRaster window(int x0, int y0, int w, int h) const override;
  bool may_have_data(int x0, int y0, int w, int h) const override;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
  GDALDataset* ds_ = nullptr;
  int width_ = 0, height_ = 0;
  GeoReference geo_;
  bool probability_ = false, masked_ = false;
  std::map<std::string, std::string> metadata_;
  std::vector<int> cls_;  // band b holds class cls_[b]
};

}  // namespace mapprior
