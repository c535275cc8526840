#include "mapprior/core/atomic_file.h"
#include "mapprior/io/vector.h"

#include <algorithm>
#include <memory>
#include <random>
#include <sstream>

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include "mapprior/core/error.h"
#include "mapprior/core/geometry.h"
#include "mapprior/core/log.h"
#include "mapprior/io/contours.h"
#include "mapprior/io/gdal_util.h"

namespace mapprior {

void VectorOptions::check() const {
  if (!(simplify_tolerance >= 0 && simplify_tolerance < 100))
    throw InputError("vector: simplify_tolerance must be in [0, 100) metres, got " +
                     std::to_string(simplify_tolerance));
  if (!(min_centerline_length >= 0))
    throw InputError("vector: min_centerline_length must be >= 0 metres");
  if (threshold == 0) throw InputError("vector: threshold must be at least 1");
}

namespace {

std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

// A temporary name beside the target that keeps its extension (GDAL drivers check it).
fs::path temp_beside(const fs::path& target) {
  std::mt19937_64 rng{std::random_device{}()};
  std::ostringstream s;
  s << "." << target.stem().string() << ".tmp-" << std::hex << rng() << target.extension().string();
  fs::path dir = target.parent_path();
  return (dir.empty() ? fs::path(".") : dir) / s.str();
}

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};

class Writer {
 public:
  Writer(const LayoutRaster& raster, const VectorOptions& opt) : r_(raster), opt_(opt) {
    const auto gt = raster.geo.geotransform();
    x0_ = gt[0];
    y0_ = gt[3];
    res_ = raster.geo.resolution;
  }

  // Pixel corner in the y-up frame of contours.h (x = col, y = -row) to CRS coordinates.
  double cx(double x) const { return x0_ + x * res_; }
  double cy(double y) const { return y0_ + y * res_; }

  OGRLinearRing ring(const Ring& r) const {
    OGRLinearRing out;
    out.setNumPoints(static_cast<int>(r.size()) + 1);
    for (std::size_t i = 0; i <= r.size(); ++i) {
      const Vec2& p = r[i % r.size()];
      out.setPoint(static_cast<int>(i), cx(p.x()), cy(p.y()));
    }
    return out;
  }

  std::unique_ptr<OGRGeometry> polygon(const Polygon& poly) const {
    auto g = std::make_unique<OGRPolygon>();
    OGRLinearRing outer = ring(poly.outer);
    g->addRing(&outer);
    for (const Ring& h : poly.holes) {
      OGRLinearRing hr = ring(h);
      g->addRing(&hr);
    }
    if (opt_.simplify_tolerance <= 0) return g;
    // Douglas-Peucker per ring (GEOS SimplifyPreserveTopology took 40 s on Berlin's walkway
    // network). A ring that would collapse keeps its exact outline; rings may touch but the
    // tolerance (< 1 px) keeps them from crossing in practice.
    const double tol = opt_.simplify_tolerance / res_;
    Polygon simple{simplify_ring(chamfer_corners(poly.outer), tol), {}};
    for (const Ring& h : poly.holes) simple.holes.push_back(simplify_ring(chamfer_corners(h), tol));
    auto out = std::make_unique<OGRPolygon>();
    OGRLinearRing o2 = ring(simple.outer);
    out->addRing(&o2);
    for (const Ring& h : simple.holes) {
      OGRLinearRing hr = ring(h);
      out->addRing(&hr);
    }
    return out;
  }

  const LayoutRaster& r_;
  const VectorOptions& opt_;
  double x0_, y0_, res_;
};

OGRLayer* make_layer(GDALDataset* ds, const std::string& name, OGRSpatialReference* srs,
                     OGRwkbGeometryType type, bool lines, bool polygons, char** options,
                     const fs::path& path) {
  OGRLayer* layer = ds->CreateLayer(name.c_str(), srs, type, options);
  if (!layer) throw_gdal_error<OutputError>(path.string() + ": cannot create layer " + name);
  OGRFieldDefn cls("class", OFTString);
  layer->CreateField(&cls);
  if (polygons) {
    OGRFieldDefn area("area_m2", OFTReal);
    layer->CreateField(&area);
  }
  if (lines) {
    OGRFieldDefn len("length_m", OFTReal);
    layer->CreateField(&len);
  }
  return layer;
}

void add_feature(OGRLayer* layer, const std::string& cls, std::unique_ptr<OGRGeometry> geom,
                 const char* measure_field, double measure, const fs::path& path) {
  OGRFeature f(layer->GetLayerDefn());
  f.SetField("class", cls.c_str());
  f.SetField(measure_field, measure);
  f.SetGeometryDirectly(geom.release());
  if (layer->CreateFeature(&f) != OGRERR_NONE)
    throw_gdal_error<OutputError>(path.string() + ": cannot write a " + cls + " feature");
}

}  // namespace

VectorStats write_vector(const LayoutRaster& raster, const fs::path& path,
                         const VectorOptions& options) {
  options.check();
  const std::string ext = lower_ext(path);
  const bool gpkg = ext == ".gpkg";
  const bool geojson = ext == ".geojson" || ext == ".json";
  if (!gpkg && !geojson)
    throw InputError(path.string() + ": unknown vector format '" + ext +
                     "'; use a .gpkg (GeoPackage) or .geojson file name");
  if (raster.empty())
    throw InputError(path.string() + ": the layout raster is empty (0 x 0 pixels); nothing to export");
  install_gdal_error_handler();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(gpkg ? "GPKG" : "GeoJSON");
  if (!driver) throw OutputError(path.string() + ": this GDAL has no " + (gpkg ? "GPKG" : "GeoJSON") + " driver");

  std::unique_ptr<OGRSpatialReference> srs;
  if (!raster.geo.crs.empty()) {
    srs = std::make_unique<OGRSpatialReference>();
    srs->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    if (srs->SetFromUserInput(raster.geo.crs.c_str(),
                              OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
        OGRERR_NONE)
      throw InputError(path.string() + ": the raster's CRS cannot be parsed: " + raster.geo.crs);
  } else if (options.rfc7946) {
    throw InputError(path.string() + ": RFC 7946 GeoJSON needs a georeferenced raster (it has no CRS)");
  }

  const fs::path temp = temp_beside(path);
  struct TempGuard {
    fs::path p;
    bool keep = false;
    ~TempGuard() {
      if (!keep) {
        std::error_code ec;
        fs::remove(p, ec);
      }
    }
  } guard{temp};

  VectorStats stats;
  gdal_clear_error();
  {
    std::unique_ptr<GDALDataset, DatasetCloser> ds(
        driver->Create(temp.string().c_str(), 0, 0, 0, GDT_Unknown, nullptr));
    if (!ds)
      throw_gdal_error<OutputError>(path.string() +
                                    ": cannot create the file; check that the directory exists "
                                    "and is writable");
    char** lopts = nullptr;
    if (geojson && options.rfc7946) lopts = CSLSetNameValue(lopts, "RFC7946", "YES");
    OGRLayer* shared = nullptr;
    if (geojson)
      shared = make_layer(ds.get(), path.stem().string(), srs.get(), wkbUnknown, true, true, lopts, path);
    CSLDestroy(lopts);
    const bool tx = gpkg && ds->StartTransaction() == OGRERR_NONE;

    Writer w(raster, options);
    const std::uint8_t* valid = raster.valid().empty() ? nullptr : raster.valid().data();
    for (int c = 0; c < kNumClasses; ++c) {
      OGRLayer* layer = shared ? shared
                               : make_layer(ds.get(), class_name(c), srs.get(), wkbPolygon, false,
                                            true, nullptr, path);
      MaskRegions regions = trace_regions(raster.plane(c), raster.width(), raster.height(),
                                          raster.width(), options.threshold, valid, raster.width());
      for (const Polygon& p : regions.polygons) {
        if (p.outer.empty()) continue;
        std::unique_ptr<OGRGeometry> g = w.polygon(p);
        double area = 0;
        if (auto* surf = dynamic_cast<OGRSurface*>(g.get())) area = surf->get_Area();
        else if (auto* multi = dynamic_cast<OGRMultiSurface*>(g.get())) area = multi->get_Area();
        add_feature(layer, class_name(c), std::move(g), "area_m2", area, path);
        ++stats.polygons[static_cast<std::size_t>(c)];
      }
    }

    // Divider centre lines: thin the divider mask to a 1-px skeleton and trace its chains.
    OGRLayer* lines = shared ? shared
                             : make_layer(ds.get(), "divider_centerline", srs.get(), wkbLineString,
                                          true, false, nullptr, path);
    std::vector<std::uint8_t> divider(raster.plane(static_cast<int>(LayoutClass::kDivider)),
                                      raster.plane(static_cast<int>(LayoutClass::kDivider)) +
                                          raster.plane_size());
    if (valid)
      for (std::size_t i = 0; i < divider.size(); ++i)
        if (!valid[i]) divider[i] = 0;
    auto skeleton = thin_mask(divider.data(), raster.width(), raster.height(), raster.width(),
                              options.threshold);
    for (Polyline& line : trace_skeleton(skeleton, raster.width(), raster.height(), 2)) {
      Polyline world;
      world.reserve(line.size());
      for (const Vec2& p : line) world.emplace_back(w.cx(p.x()), w.cy(-p.y()));
      if (options.simplify_tolerance > 0) world = simplify(world, options.simplify_tolerance);
      const double len = polyline_length(world);
      if (len < options.min_centerline_length || world.size() < 2) continue;
      auto g = std::make_unique<OGRLineString>();
      for (const Vec2& p : world) g->addPoint(p.x(), p.y());
      add_feature(lines, "divider_centerline", std::move(g), "length_m", len, path);
      ++stats.centerlines;
      stats.centerline_length_m += len;
    }
    if (tx && ds->CommitTransaction() != OGRERR_NONE)
      throw_gdal_error<OutputError>(path.string() + ": cannot finish writing" +
                                    disk_full_hint(path.parent_path()));
    ds->FlushCache();
    gdal_clear_error();
    ds.reset();  // closes the dataset: a full disk may show only here
    if (CPLGetLastErrorType() == CE_Failure)
      throw_gdal_error<OutputError>(path.string() + ": closing the file failed" +
                                    disk_full_hint(path.parent_path()));
  }
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec)
    throw OutputError(path.string() + ": cannot move the finished file into place (" +
                      ec.message() + ")");
  guard.keep = true;
  log::debug() << path.string() << ": " << stats.centerlines << " divider centre lines";
  return stats;
}

}  // namespace mapprior
