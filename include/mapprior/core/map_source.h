#pragma once
// A map read one window at a time, so exports work the same on a raster in memory and on a
// tiled GeoTIFF too large for memory (generate streams its decoded tiles to one; io/map_spool.h).
//
//   RasterSource src(raster);                              // wraps, does not copy
//   LayoutRaster part = src.window(0, 0, 512, 512);        // pixels outside the map: nodata
//   LayoutRaster near = window_around(src, route_box);     // the pixels covering a world box
//   LayoutRaster held;                                      // the raster itself, or that window
//   const LayoutRaster& v = view_around(src, route_box, 10.0, held);
//   StripMask band(route, 96.0);  band.apply(part);        // nodata beyond 48 m of the route
#include <map>
#include <string>
#include <vector>

#include "mapprior/core/geometry.h"
#include "mapprior/core/layout_raster.h"

namespace mapprior {

class Route;

class MapSource {
 public:
  virtual ~MapSource() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual const GeoReference& geo() const = 0;
  virtual bool is_probability() const = 0;
  virtual const std::map<std::string, std::string>& metadata() const = 0;
  // Whether some pixels may be unmapped (the map has a nodata mask).
  virtual bool has_mask() const = 0;
  // Pixels [x0, x0 + w) x [y0, y0 + h) with the window's georeference; parts outside the map
  // are zero and unmapped. The result has a valid mask when has_mask() or the window leaves it.
  virtual LayoutRaster window(int x0, int y0, int w, int h) const = 0;
  // False only when the window certainly holds no mapped pixel (unwritten blocks of a sparse
  // file), so callers can skip it without reading.
  virtual bool may_have_data(int x0, int y0, int w, int h) const = 0;
  // The whole map when it is in memory (callers skip the copies), else nullptr.
  virtual const LayoutRaster* in_memory() const { return nullptr; }
};

// An in-memory raster as a MapSource (holds a reference: the raster must outlive it).
class RasterSource : public MapSource {
 public:
  explicit RasterSource(const LayoutRaster& raster) : r_(raster) {}
  int width() const override { return r_.width(); }
  int height() const override { return r_.height(); }
  const GeoReference& geo() const override { return r_.geo; }
  bool is_probability() const override { return r_.is_probability; }
  const std::map<std::string, std::string>& metadata() const override { return r_.metadata; }
  bool has_mask() const override { return !r_.valid().empty(); }
  LayoutRaster window(int x0, int y0, int w, int h) const override;
  bool may_have_data(int, int, int, int) const override { return true; }
  const LayoutRaster* in_memory() const override { return &r_; }

 private:
  const LayoutRaster& r_;
};

// The window of whole pixels covering the world box, grown by `pad` metres on every side.
LayoutRaster window_around(const MapSource& map, const Box2& world, double pad = 0);

// The pixels to draw the world box from: the whole raster when the map is in memory (no copy),
// else window_around(map, world, pad) held in `storage`, which must outlive the result.
const LayoutRaster& view_around(const MapSource& map, const Box2& world, double pad,
                                LayoutRaster& storage);

// The bounding box of the route between arc lengths s0 and s1 (its vertices there and points
// at most 1 m apart).
Box2 route_piece_box(const Route& route, double s0, double s1);

// Whether any mapped pixel has a class value >= 128, read block by block.
bool map_has_content(const MapSource& map);

// Fraction of the route's length whose centre line lies on class `cls` (value >= 128; cls -1:
// on any mapped pixel), sampled every `spacing` metres, reading the map a route piece at a time.
double route_on_class_fraction(const MapSource& map, const Route& route, int cls,
                               double spacing = 0.5);

// The mapped band of a generated strip: pixels whose centre lies within width / 2 of the route.
// Route segments are cut into pieces of at most 16 m and bucketed, so a tile visits only the
// pieces near it.
class StripMask {
 public:
  StripMask(const Route& route, double width);
  // Sets raster.valid() (allocating it) to 1 inside the band and 0 outside, by the raster's geo.
  void apply(LayoutRaster& raster) const;

 private:
  struct Piece {
    Vec2 a, b;
    Box2 box;  // grown by half the width
  };
  std::vector<Piece> pieces_;
  double half_ = 0;
  double cell_ = 256;  // metres: bucket side
  std::map<std::pair<long, long>, std::vector<int>> buckets_;
};

}  // namespace mapprior
