// Maps on disk: a sparse tiled spool written a tile at a time reads back exactly, and every
// export made from it equals the export of the same map in memory.
#include "mapprior/io/map_spool.h"

#include <cmath>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "mapprior/core/error.h"
#include "mapprior/io/export.h"
#include "mapprior/io/geotiff.h"
#include "mapprior/io/png.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {

// A curved road (radius 150 m) with walkways and a divider, mapped within 30 m of the route,
// on a raster whose origin is not at zero.
Route arc_route() {
  Polyline pts;
  for (int k = 0; k <= 90; ++k)
    pts.emplace_back(150 * std::cos(k * M_PI / 180) + 7, 150 * std::sin(k * M_PI / 180) - 3);
  return Route(pts);
}

LayoutRaster arc_map(const Route& route) {
  LayoutRaster m(400, 384, GeoReference::local(-8, 180));
  for (int row = 0; row < m.height(); ++row)
    for (int col = 0; col < m.width(); ++col) {
      const Vec2 p = m.geo.pixel_to_world(col + 0.5, row + 0.5) - Vec2(7, -3);
      const double d = std::abs(p.norm() - 150.0);
      if (p.x() < -2 || p.y() < -2) continue;
      if (d <= 4.0) m.at(LayoutClass::kDrivable, row, col) = 255;
      if (d > 4.0 && d <= 6.5) m.at(LayoutClass::kWalkway, row, col) = 255;
      if (d <= 0.4) m.at(LayoutClass::kDivider, row, col) = 255;
    }
  StripMask(route, 60.0).apply(m);
  for (int c = 0; c < kNumClasses; ++c)
    for (std::size_t i = 0; i < m.plane_size(); ++i)
      if (!m.valid()[i]) m.plane(c)[i] = 0;
  m.metadata["MAPPRIOR_SEED"] = "3";
  return m;
}

// Writes the map into a spool with block x block tiles, skipping tiles with no mapped pixel.
void spool_map(const LayoutRaster& m, const fs::path& path, int block) {
  MapSpool spool(path, m.width(), m.height(), m.geo, block);
  spool.set_metadata(m.metadata);
  for (int y0 = 0; y0 < m.height(); y0 += block)
    for (int x0 = 0; x0 < m.width(); x0 += block) {
      LayoutRaster t = m.crop(x0, y0, std::min(block, m.width() - x0), std::min(block, m.height() - y0));
      bool any = false;
      for (auto v : t.valid()) any |= v != 0;
      if (any) spool.write(x0, y0, t);
    }
  spool.close();
}

std::string bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void expect_same(const LayoutRaster& a, const LayoutRaster& b) {
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  EXPECT_DOUBLE_EQ(a.geo.origin_x, b.geo.origin_x);
  EXPECT_DOUBLE_EQ(a.geo.origin_y, b.geo.origin_y);
  EXPECT_EQ(a.data(), b.data());
  for (std::size_t i = 0; i < a.plane_size(); ++i)
    ASSERT_EQ(a.is_valid(static_cast<int>(i / a.width()), static_cast<int>(i % a.width())),
              b.is_valid(static_cast<int>(i / b.width()), static_cast<int>(i % b.width())))
        << "pixel " << i;
}

}  // namespace

TEST(StripMask, MatchesTheDistanceToTheRoute) {
  const Route r = arc_route();
  LayoutRaster m(200, 150, GeoReference::local(90, 120));
  StripMask(r, 40.0).apply(m);
  int wrong = 0, inside = 0;
  for (int row = 0; row < m.height(); ++row)
    for (int col = 0; col < m.width(); ++col) {
      const Vec2 q = m.geo.pixel_to_world(col + 0.5, row + 0.5);
      double best = 1e300;  // distance to the polyline, by brute force
      const auto& p = r.points();
      for (std::size_t i = 0; i + 1 < p.size(); ++i) {
        const Vec2 ab = p[i + 1] - p[i];
        const double u = std::clamp((q - p[i]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        best = std::min(best, (q - (p[i] + u * ab)).norm());
      }
      if (std::abs(best - 20.0) < 1e-6) continue;  // on the edge: either is right
      const bool want = best <= 20.0;
      inside += want;
      wrong += want != m.is_valid(row, col);
    }
  EXPECT_GT(inside, 1000);
  EXPECT_EQ(wrong, 0);
}

TEST(MapSpool, TilesReadBackExactlyAndEmptyBlocksStaySparse) {
  TempDir tmp;
  const Route r = arc_route();
  const LayoutRaster m = arc_map(r);
  spool_map(m, tmp / "spool.tif", 64);
  GeoTiffSource src(tmp / "spool.tif");
  EXPECT_EQ(src.width(), m.width());
  EXPECT_EQ(src.height(), m.height());
  EXPECT_TRUE(src.has_mask());
  EXPECT_EQ(src.metadata().at("MAPPRIOR_SEED"), "3");
  expect_same(src.window(0, 0, m.width(), m.height()), m);
  // A window across the map's edge: the outside is unmapped, the inside the map's pixels.
  expect_same(src.window(-5, 300, 70, 100), m.crop(-5, 300, 70, 100));
  // The map's south-west corner is far from the arc: never written, so known to be empty.
  EXPECT_FALSE(src.may_have_data(0, 320, 64, 64));
  EXPECT_TRUE(src.may_have_data(0, 0, m.width(), m.height()));
  EXPECT_TRUE(map_has_content(src));
  EXPECT_DOUBLE_EQ(route_on_class_fraction(src, r, 0), route_on_class_fraction(m, r, 0));
  EXPECT_DOUBLE_EQ(route_on_class_fraction(src, r, 0), 1.0);
  // A block of mapped background only (no class) is known to have data: its mask says so.
  expect_same(src.window(0, 256, 256, 128), m.crop(0, 256, 256, 128));
  EXPECT_TRUE(src.may_have_data(240, 256, 16, 16));
  // Through write_geotiff and read_geotiff, a map on disk is the same map.
  write_geotiff(src, tmp / "copy.tif");
  expect_same(read_geotiff(tmp / "copy.tif"), m);
  // Tiles outside the map are refused.
  MapSpool bad(tmp / "bad.tif", 64, 64, m.geo, 64);
  EXPECT_THROW(bad.write(32, 0, m.crop(0, 0, 64, 64)), InputError);
}

TEST(MapSpool, ExportsFromDiskEqualExportsFromMemory) {
  TempDir tmp;
  const Route r = arc_route();
  const LayoutRaster m = arc_map(r);
  spool_map(m, tmp / "spool.tif", 64);
  GeoTiffSource src(tmp / "spool.tif");
  ExportOptions o;
  o.formats = {"geotiff", "png", "gif", "gltf"};
  o.strips.strip_length = 100;
  o.gif.frame_step = 20;
  o.gltf.tile_size = 50;  // several tile nodes, some empty
  ExportReport a = export_map(m, &r, tmp / "mem", o);
  ExportReport b = export_map(src, &r, tmp / "disk", o);
  EXPECT_EQ(a.gltf_triangles, b.gltf_triangles);
  EXPECT_GT(a.gltf_triangles, 0u);
  EXPECT_EQ(a.gif_frames, b.gif_frames);
  for (const char* f : {"strips/strip_000.png", "strips/strip_001.png", "strips/strip_002.png",
                        "flythrough.gif", "map.glb", "route.geojson"})
    EXPECT_EQ(bytes(tmp / "mem" / f), bytes(tmp / "disk" / f)) << f;
  expect_same(read_geotiff(tmp / "disk" / "map.tif"), read_geotiff(tmp / "mem" / "map.tif"));
  // Overviews: the same size and picture when no reduction is needed.
  EXPECT_EQ(bytes(tmp / "mem" / "overview.png"), bytes(tmp / "disk" / "overview.png"));
  write_overview_png(src, tmp / "small.png", 100);  // a reduction by 4, read block by block
  cv::Mat small = cv::imread((tmp / "small.png").string());
  EXPECT_EQ(small.cols, 100);
  EXPECT_EQ(small.rows, 96);
}
