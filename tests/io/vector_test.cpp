#include "mapprior/io/vector.h"

#include <gdal_priv.h>
#include <ogrsf_frmts.h>
#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior/io/gdal_util.h"
#include "mapprior_test/test_paths.h"

namespace mapprior {
namespace {

void fill(LayoutRaster* r, LayoutClass c, int x0, int y0, int x1, int y1, std::uint8_t v = 255) {
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) r->at(c, y, x) = v;
}

// Origin (1000, 2000) m local + (390000, 5800000) CRS offset, 0.5 m pixels, UTM 33N.
LayoutRaster synthetic() {
  LayoutRaster r(300, 260, GeoReference::local(1000.0, 2000.0));
  r.geo.crs = "EPSG:32633";
  r.geo.crs_offset = {390000.0, 5800000.0};
  fill(&r, LayoutClass::kDrivable, 30, 30, 230, 230);
  fill(&r, LayoutClass::kDrivable, 70, 70, 190, 190, 0);
  fill(&r, LayoutClass::kWalkway, 20, 20, 240, 240);
  fill(&r, LayoutClass::kWalkway, 30, 30, 230, 230, 0);
  fill(&r, LayoutClass::kDivider, 35, 49, 225, 51);  // 190 px long, 2 px thick
  fill(&r, LayoutClass::kPedCrossing, 100, 30, 116, 70);
  fill(&r, LayoutClass::kPedCrossing, 140, 30, 156, 70);
  return r;
}

struct Ds {
  GDALDataset* d;
  explicit Ds(const fs::path& p)
      : d(static_cast<GDALDataset*>(GDALOpenEx(p.c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr))) {}
  ~Ds() { if (d) GDALClose(d); }
};

double layer_area(OGRLayer* layer, const char* cls = nullptr) {
  double a = 0;
  layer->ResetReading();
  while (OGRFeature* f = layer->GetNextFeature()) {
    if (!cls || std::string(f->GetFieldAsString("class")) == cls) {
      OGRGeometry* g = f->GetGeometryRef();
      if (auto* s = dynamic_cast<OGRSurface*>(g)) a += s->get_Area();
      if (auto* m = dynamic_cast<OGRMultiSurface*>(g)) a += m->get_Area();
    }
    OGRFeature::DestroyFeature(f);
  }
  return a;
}

TEST(Vector, GeoPackageLayersAreasAndCrs) {
  install_gdal_error_handler();
  mapprior_test::TempDir dir;
  LayoutRaster r = synthetic();
  VectorOptions opt;
  opt.simplify_tolerance = 0;  // exact pixel outlines: areas are pixel counts x 0.25 m2
  VectorStats s = write_vector(r, dir / "map.gpkg", opt);
  EXPECT_EQ(s.polygons[0], 1u);
  EXPECT_EQ(s.polygons[1], 2u);
  EXPECT_EQ(s.centerlines, 1u);
  Ds ds(dir / "map.gpkg");
  ASSERT_TRUE(ds.d);
  EXPECT_EQ(ds.d->GetLayerCount(), kNumClasses + 1);
  OGRLayer* drivable = ds.d->GetLayerByName("drivable_area");
  ASSERT_TRUE(drivable);
  EXPECT_EQ(drivable->GetFeatureCount(), 1);
  EXPECT_DOUBLE_EQ(layer_area(drivable), (200.0 * 200 - 120.0 * 120) * 0.25);
  drivable->ResetReading();
  OGRFeature* f = drivable->GetNextFeature();
  auto* poly = dynamic_cast<OGRPolygon*>(f->GetGeometryRef());
  ASSERT_TRUE(poly);
  EXPECT_EQ(poly->getNumInteriorRings(), 1);
  OGREnvelope env;
  poly->getEnvelope(&env);
  EXPECT_DOUBLE_EQ(env.MinX, 391000.0 + 30 * 0.5);
  EXPECT_DOUBLE_EQ(env.MaxY, 5802000.0 - 30 * 0.5);
  OGRFeature::DestroyFeature(f);
  EXPECT_DOUBLE_EQ(layer_area(ds.d->GetLayerByName("walkway")), (220.0 * 220 - 200.0 * 200) * 0.25);
  EXPECT_EQ(ds.d->GetLayerByName("carpark_area")->GetFeatureCount(), 0);

  const OGRSpatialReference* srs = drivable->GetSpatialRef();
  ASSERT_TRUE(srs);
  EXPECT_STREQ(srs->GetAuthorityCode(nullptr), "32633");

  // The divider centre line runs along the middle of the 2-px stroke, nearly its full length.
  OGRLayer* lines = ds.d->GetLayerByName("divider_centerline");
  ASSERT_TRUE(lines);
  ASSERT_EQ(lines->GetFeatureCount(), 1);
  lines->ResetReading();
  f = lines->GetNextFeature();
  auto* ls = dynamic_cast<OGRLineString*>(f->GetGeometryRef());
  ASSERT_TRUE(ls);
  EXPECT_NEAR(ls->get_Length(), 95.0, 2.0);
  EXPECT_NEAR(f->GetFieldAsDouble("length_m"), ls->get_Length(), 1e-6);
  for (int i = 0; i < ls->getNumPoints(); ++i)
    EXPECT_NEAR(ls->getY(i), 5802000.0 - 25.0, 0.5);
  OGRFeature::DestroyFeature(f);
}

TEST(Vector, GeoJsonSimplifiedAreasClose) {
  install_gdal_error_handler();
  mapprior_test::TempDir dir;
  LayoutRaster r = synthetic();
  // A diagonal band, so simplification has staircases to straighten.
  for (int k = 0; k < 80; ++k) fill(&r, LayoutClass::kCarpark, 240 + k / 2, 100 + k, 260 + k / 2, 101 + k);
  VectorStats s = write_vector(r, dir / "map.geojson");
  EXPECT_EQ(s.polygons[4], 1u);
  Ds ds(dir / "map.geojson");
  ASSERT_TRUE(ds.d);
  ASSERT_EQ(ds.d->GetLayerCount(), 1);
  OGRLayer* layer = ds.d->GetLayer(0);
  EXPECT_EQ(layer->GetFeatureCount(), 1 + 2 + 1 + 1 + 1 + 1);  // 5 polygons classes + 1 line
  EXPECT_NEAR(layer_area(layer, "carpark_area"), 80 * 20 * 0.25, 0.03 * 80 * 20 * 0.25);
  EXPECT_NEAR(layer_area(layer, "drivable_area"), (200.0 * 200 - 120.0 * 120) * 0.25, 1.0);
  const OGRSpatialReference* srs = layer->GetSpatialRef();
  ASSERT_TRUE(srs);
  EXPECT_STREQ(srs->GetAuthorityCode(nullptr), "32633");
}

TEST(Vector, BadInputsLeaveNothing) {
  mapprior_test::TempDir dir;
  EXPECT_THROW(write_vector(synthetic(), dir / "map.shp"), InputError);
  EXPECT_THROW(write_vector(LayoutRaster(), dir / "map.gpkg"), InputError);
  EXPECT_THROW(write_vector(synthetic(), dir / "no" / "such" / "map.gpkg"), OutputError);
  VectorOptions bad;
  bad.simplify_tolerance = -1;
  EXPECT_THROW(write_vector(synthetic(), dir / "map.gpkg", bad), InputError);
  EXPECT_TRUE(fs::is_empty(dir.path));
}

}  // namespace
}  // namespace mapprior
