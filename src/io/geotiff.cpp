#include "mapprior/io/geotiff.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include <cpl_string.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/version.h"
#include "mapprior/io/gdal_util.h"
#include "mapprior/io/map_spool.h"

namespace mapprior {

namespace {

struct DatasetCloser {
  void operator()(GDALDataset* d) const {
    if (d) GDALClose(d);
  }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

constexpr int kChunkRows = 256;  // rows per RasterIO call: bounded memory for any raster height

std::string all_class_names() {
  std::string s;
  for (int c = 0; c < kNumClasses; ++c) s += (c ? ", " : "") + class_name(c);
  return s;
}

// The tags this writer sets itself from the raster (see geotiff.h). Other MAPPRIOR_* keys in
// raster.metadata (MAPPRIOR_SEED, MAPPRIOR_TOKEN_PX ... from generate) are written and read back
// like any other key.
bool reserved_tag(const std::string& k) {
  return k == "MAPPRIOR_VERSION" || k == "MAPPRIOR_PROBABILITY" || k == "MAPPRIOR_CRS_OFFSET" ||
         k == "MAPPRIOR_CLASS";
}

// GDAL metadata keys are NAME=VALUE lines: keep keys free of '=' and whitespace.
std::string metadata_key(const std::string& key) {
  std::string k = key;
  for (char& ch : k)
    if (ch == '=' || std::isspace(static_cast<unsigned char>(ch))) ch = '_';
  return k;
}

void set_georeference(GDALDataset* ds, const GeoReference& geo, const fs::path& target) {
  std::array<double, 6> gt = geo.geotransform();
  if (ds->SetGeoTransform(gt.data()) != CE_None)
    throw_gdal_error<OutputError>(target.string() + ": cannot set the geotransform");
  if (!geo.crs.empty()) {
    OGRSpatialReference srs;
    if (srs.SetFromUserInput(geo.crs.c_str(),
                             OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
        OGRERR_NONE)
      throw InputError(target.string() + ": the raster's CRS '" + geo.crs.substr(0, 120) +
                       "' cannot be parsed; give WKT, a PROJ string or EPSG:<code>");
    if (ds->SetSpatialRef(&srs) != CE_None)
      throw_gdal_error<OutputError>(target.string() + ": cannot set the CRS");
  }
}

void set_metadata(GDALDataset* ds, const MapSource& r, const std::vector<int>& classes) {
  for (const auto& [key, value] : r.metadata()) {
    std::string k = metadata_key(key);
    if (reserved_tag(k)) continue;  // written below
    ds->SetMetadataItem(k.c_str(), value.c_str());
  }
  ds->SetMetadataItem("MAPPRIOR_VERSION", MAPPRIOR_VERSION);
  ds->SetMetadataItem("MAPPRIOR_PROBABILITY", r.is_probability() ? "1" : "0");
  std::ostringstream off;
  off.precision(17);
  off << r.geo().crs_offset.x() << " " << r.geo().crs_offset.y();
  ds->SetMetadataItem("MAPPRIOR_CRS_OFFSET", off.str().c_str());
  if (classes.size() == 1) ds->SetMetadataItem("MAPPRIOR_CLASS", class_name(classes[0]).c_str());
  for (std::size_t b = 0; b < classes.size(); ++b)
    ds->GetRasterBand(static_cast<int>(b) + 1)->SetDescription(class_name(classes[b]).c_str());
}

void create_mask(GDALDataset* ds, int bands, int nodata, const fs::path& target) {
  for (int b = 1; b <= bands; ++b) ds->GetRasterBand(b)->SetNoDataValue(nodata);
  // Inside the TIFF, not a .msk side file (GDAL < 3.9 defaults to the side file).
  CPLConfigOptionSetter internal("GDAL_TIFF_INTERNAL_MASK", "YES", true);
  if (ds->CreateMaskBand(GMF_PER_DATASET) != CE_None)
    throw_gdal_error<OutputError>(target.string() + ": cannot create the nodata mask");
}

// Writes window `r` of chosen class planes (nodata where unmapped) and, when `masked`, the
// mask at (x0, y0).
void write_window(GDALDataset* ds, int x0, int y0, const LayoutRaster& r,
                  const std::vector<int>& classes, bool masked, int nodata,
                  const fs::path& target) {
  const int w = r.width(), h = r.height(), nb = static_cast<int>(classes.size());
  const std::size_t n = r.plane_size();
  const bool has_valid = !r.valid().empty();
  std::vector<int> band_map(nb);
  for (int b = 0; b < nb; ++b) band_map[b] = b + 1;
  std::vector<std::uint8_t> buf(n * nb);
  for (int b = 0; b < nb; ++b) {
    std::uint8_t* dst = buf.data() + n * b;
    std::copy_n(r.plane(classes[b]), n, dst);
    if (masked && has_valid)
      for (std::size_t i = 0; i < n; ++i)
        if (!r.valid()[i]) dst[i] = static_cast<std::uint8_t>(nodata);
  }
  if (ds->RasterIO(GF_Write, x0, y0, w, h, buf.data(), w, h, GDT_Byte, nb, band_map.data(), 1, w,
                   static_cast<GSpacing>(n), nullptr) != CE_None)
    throw_gdal_error<OutputError>(target.string() + ": write failed" +
                                  disk_full_hint(target.parent_path()));
  if (masked) {
    std::vector<std::uint8_t> m(n, 255);
    if (has_valid)
      for (std::size_t i = 0; i < n; ++i) m[i] = r.valid()[i] ? 255 : 0;
    if (ds->GetRasterBand(1)->GetMaskBand()->RasterIO(GF_Write, x0, y0, w, h, m.data(), w, h,
                                                      GDT_Byte, 0, 0, nullptr) != CE_None)
      throw_gdal_error<OutputError>(target.string() + ": writing the nodata mask failed" +
                                    disk_full_hint(target.parent_path()));
  }
}

// Writes the chosen class planes (and the mask) a block at a time (tiles, or 256 whole rows),
// skipping blocks the source certainly has no data in (they stay sparse: nodata).
void write_pixels(GDALDataset* ds, const MapSource& r, const std::vector<int>& classes,
                  const GeoTiffOptions& o, const fs::path& target) {
  const int w = r.width(), h = r.height(), nb = static_cast<int>(classes.size());
  const bool masked = o.write_nodata && r.has_mask();
  if (masked) create_mask(ds, nb, o.nodata, target);
  const bool tiled = o.tiled || o.cog;
  const int bw = tiled ? o.tile_size : w, bh = tiled ? o.tile_size : kChunkRows;
  for (int y0 = 0; y0 < h; y0 += bh)
    for (int x0 = 0; x0 < w; x0 += bw) {
      const int cw = std::min(bw, w - x0), ch = std::min(bh, h - y0);
      if (!r.may_have_data(x0, y0, cw, ch)) continue;
      write_window(ds, x0, y0, r.window(x0, y0, cw, ch), classes, masked, o.nodata, target);
    }
}

// GDALClose flushes; a failure there (disk full) is only visible through the error state.
void close_checked(DatasetPtr& ds, const fs::path& target) {
  gdal_clear_error();
  ds->FlushCache();
  if (CPLGetLastErrorType() == CE_Failure)
    throw_gdal_error<OutputError>(target.string() + ": flushing the GeoTIFF failed" +
                                  disk_full_hint(target.parent_path()));
  ds.reset();
  if (CPLGetLastErrorType() == CE_Failure)
    throw_gdal_error<OutputError>(target.string() + ": closing the GeoTIFF failed" +
                                  disk_full_hint(target.parent_path()));
}

// Writes one GeoTIFF holding `classes` to `temp` (the final name is only used in messages).
void write_file(const MapSource& r, const std::vector<int>& classes, const fs::path& target,
                const fs::path& temp, const GeoTiffOptions& o) {
  GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!gtiff) throw OutputError("GDAL has no GTiff driver; reinstall libgdal");
  CPLStringList co;
  co.SetNameValue("BIGTIFF", "IF_SAFER");
  co.SetNameValue("COMPRESS", o.compression.c_str());
  co.SetNameValue("SPARSE_OK", "TRUE");  // blocks with no mapped pixel are not stored
  if (o.tiled || o.cog) {
    co.SetNameValue("TILED", "YES");
    co.SetNameValue("BLOCKXSIZE", std::to_string(o.tile_size).c_str());
    co.SetNameValue("BLOCKYSIZE", std::to_string(o.tile_size).c_str());
  }
  // A COG is built by copying a finished GTiff: the COG driver needs the whole image to make
  // overviews. The intermediate lives beside the target and is always removed.
  std::unique_ptr<AtomicFile> scratch;
  fs::path first = temp;
  if (o.cog) {
    scratch = std::make_unique<AtomicFile>(target.parent_path() /
                                           (target.stem().string() + ".cog-src.tif"));
    first = scratch->temp_path();
    co.SetNameValue("COMPRESS", "DEFLATE");
    co.SetNameValue("ZLEVEL", "1");
  }
  gdal_clear_error();
  DatasetPtr ds(gtiff->Create(first.c_str(), r.width(), r.height(),
                              static_cast<int>(classes.size()), GDT_Byte, co.List()));
  if (!ds)
    throw_gdal_error<OutputError>(target.string() +
                                  ": cannot create the GeoTIFF; choose a writable --out");
  set_georeference(ds.get(), r.geo(), target);
  set_metadata(ds.get(), r, classes);
  write_pixels(ds.get(), r, classes, o, target);
  close_checked(ds, target);
  if (!o.cog) return;

  GDALDriver* cog = GetGDALDriverManager()->GetDriverByName("COG");
  if (!cog) throw OutputError("GDAL has no COG driver (needs GDAL >= 3.1); drop --cog");
  DatasetPtr src(GDALDataset::Open(first.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!src) throw_gdal_error<OutputError>(target.string() + ": cannot reopen the COG source");
  CPLStringList cco;
  cco.SetNameValue("COMPRESS", o.compression.c_str());
  cco.SetNameValue("BLOCKSIZE", std::to_string(o.tile_size).c_str());
  cco.SetNameValue("BIGTIFF", "IF_SAFER");
  // Binary layers keep 0/255 in overviews; probabilities average.
  cco.SetNameValue("OVERVIEW_RESAMPLING", r.is_probability() ? "AVERAGE" : "NEAREST");
  gdal_clear_error();
  DatasetPtr out(cog->CreateCopy(temp.c_str(), src.get(), FALSE, cco.List(), nullptr, nullptr));
  if (!out)
    throw_gdal_error<OutputError>(target.string() +
                                  ": cannot write the Cloud-Optimized GeoTIFF; is the disk full?");
  close_checked(out, target);
}

// The parts of a layer stack's header both readers need: band -> class, georeference, tags.
struct StackHeader {
  std::vector<int> cls;
  GeoReference geo;
  std::map<std::string, std::string> metadata;
};

StackHeader read_header(GDALDataset* ds, const std::string& name) {
  const int nb = ds->GetRasterCount();
  if (nb != kNumClasses)
    throw InputError(name + ": has " + std::to_string(nb) + " band" + (nb == 1 ? "" : "s") +
                     ", need " + std::to_string(kNumClasses) + " (" + all_class_names() +
                     "); a layer stack has one band per class");
  // Band -> class: by description when the six descriptions name the six classes, else by order.
  std::vector<int> cls(nb);
  bool by_name = true, any_desc = false;
  std::vector<bool> seen(kNumClasses, false);
  for (int b = 0; b < nb; ++b) {
    std::string d = ds->GetRasterBand(b + 1)->GetDescription();
    any_desc |= !d.empty();
    int c = class_index(d);
    if (c < 0 || seen[c]) {
      by_name = false;
      break;
    }
    seen[c] = true;
    cls[b] = c;
  }
  if (!by_name) {
    for (int b = 0; b < nb; ++b) cls[b] = b;
    if (any_desc)
      log::warn() << name << ": band descriptions are not the class names; reading bands in the "
                  << "order " << all_class_names();
  }

  // Georeference.
  GeoReference geo;
  double gt[6];
  if (ds->GetGeoTransform(gt) == CE_None) {
    for (double v : gt)
      if (!std::isfinite(v))
        throw InputError(name +
                         ": the geotransform has a value that is not a finite number; "
                         "fix its georeference (gdal_edit.py -a_ullr or -a_srs)");
    if (gt[2] != 0.0 || gt[4] != 0.0)
      throw InputError(name + ": the geotransform is rotated; warp it north-up first "
                              "(gdalwarp " + name + " out.tif)");
    if (gt[5] >= 0.0 || gt[1] <= 0.0)
      throw InputError(name + ": the raster is not north-up (pixel size " + std::to_string(gt[1]) +
                       ", " + std::to_string(gt[5]) + "); warp it first (gdalwarp)");
    if (std::abs(gt[1] + gt[5]) > 1e-9 * gt[1])
      throw InputError(name + ": pixels are not square (" + std::to_string(gt[1]) + " x " +
                       std::to_string(-gt[5]) + " m); resample it first (gdalwarp -tr 0.5 0.5)");
    geo.resolution = gt[1];
    if (const char* off = ds->GetMetadataItem("MAPPRIOR_CRS_OFFSET")) {
      std::istringstream s(off);
      double x = 0, y = 0;
      if (s >> x >> y) geo.crs_offset = {x, y};
    }
    geo.origin_x = gt[0] - geo.crs_offset.x();
    geo.origin_y = gt[3] - geo.crs_offset.y();
  } else {
    log::warn() << name << ": no geotransform; assuming a local frame at "
                << kMetersPerPixel << " m/px with origin (0, 0)";
    geo = GeoReference::local(0.0, 0.0);
  }
  if (const OGRSpatialReference* srs = ds->GetSpatialRef()) {
    char* wkt = nullptr;
    const char* opts[] = {"FORMAT=WKT2_2018", nullptr};
    if (srs->exportToWkt(&wkt, opts) == OGRERR_NONE && wkt) geo.crs = wkt;
    CPLFree(wkt);
  }

  std::map<std::string, std::string> md_out;
  char** md = ds->GetMetadata();
  for (int i = 0; md && md[i]; ++i) {
    char* key = nullptr;
    const char* value = CPLParseNameValue(md[i], &key);
    if (key && value) {
      std::string k(key);
      if (!reserved_tag(k) && k != "AREA_OR_POINT") md_out[k] = value;
    }
    CPLFree(key);
  }
  return {cls, geo, md_out};
}

}  // namespace

void GeoTiffOptions::check() const {
  if (tile_size < 16 || tile_size % 16 != 0 || tile_size > 4096)
    throw InputError("GeoTIFF tile size " + std::to_string(tile_size) +
                     " is invalid; use a multiple of 16 between 16 and 4096 (default 256)");
  if (nodata < 0 || nodata > 255)
    throw InputError("GeoTIFF nodata " + std::to_string(nodata) +
                     " does not fit uint8; use 0..255");
  if (compression.empty())
    throw InputError("GeoTIFF compression is empty; use DEFLATE, LZW, ZSTD or NONE");
}

std::vector<fs::path> separate_geotiff_paths(const fs::path& path) {
  std::vector<fs::path> out;
  for (int c = 0; c < kNumClasses; ++c)
    out.push_back(path.parent_path() / (path.stem().string() + "_" + class_name(c) + ".tif"));
  return out;
}

void write_geotiff(const LayoutRaster& raster, const fs::path& path,
                   const GeoTiffOptions& options) {
  if (!raster.valid().empty() && raster.valid().size() != raster.plane_size())
    throw InputError(path.string() + ": the raster's valid mask has the wrong size");
  write_geotiff(RasterSource(raster), path, options);
}

void write_geotiff(const MapSource& raster, const fs::path& path, const GeoTiffOptions& options) {
  options.check();
  install_gdal_error_handler();
  if (raster.width() == 0 || raster.height() == 0)
    throw InputError(path.string() + ": the raster is empty (" + std::to_string(raster.width()) +
                     " x " + std::to_string(raster.height()) + " px); nothing to write");
  if (!options.separate) {
    AtomicFile out(path);
    std::vector<int> all(kNumClasses);
    for (int c = 0; c < kNumClasses; ++c) all[c] = c;
    write_file(raster, all, path, out.temp_path(), options);
    out.commit();
    log::debug() << "wrote " << path.string();
    return;
  }
  // All or none: every file is finished as a temporary before the first one is moved in.
  std::vector<fs::path> targets = separate_geotiff_paths(path);
  std::vector<std::unique_ptr<AtomicFile>> files;
  for (int c = 0; c < kNumClasses; ++c) {
    files.push_back(std::make_unique<AtomicFile>(targets[c]));
    write_file(raster, {c}, targets[c], files.back()->temp_path(), options);
  }
  for (int c = 0; c < kNumClasses; ++c) {
    try {
      files[c]->commit();
    } catch (...) {
      std::error_code ec;
      for (int k = 0; k < c; ++k) fs::remove(targets[k], ec);
      throw;
    }
  }
  log::debug() << "wrote " << kNumClasses << " files " << targets[0].string() << " ...";
}

LayoutRaster read_geotiff(const fs::path& path) {
  require_input_file(path, "GeoTIFF");
  install_gdal_error_handler();
  const std::string name = path.string();
  gdal_clear_error();
  DatasetPtr ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds)
    throw_gdal_error<InputError>(name + ": not a raster GDAL can read; give a GeoTIFF layer stack");
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  StackHeader hd = read_header(ds.get(), name);
  const int nb = kNumClasses;
  const std::vector<int>& cls = hd.cls;
  // The same bound as the SUMO rasterizer: ~10 km x 10 km at 0.5 m/px, 2.4 GB of planes.
  constexpr double kMaxPixels = 4e8;
  if (static_cast<double>(w) * h > kMaxPixels)
    throw InputError(name + ": " + std::to_string(w) + " x " + std::to_string(h) +
                     " px is over the limit of 4e8 px (2.4 GB in memory); crop it first "
                     "(gdal_translate -srcwin)");

  LayoutRaster r(w, h, hd.geo);
  r.metadata = hd.metadata;

  // Mask: per-dataset mask, or nodata per band (unmapped where every band says nodata).
  GDALRasterBand* b1 = ds->GetRasterBand(1);
  const int flags = b1->GetMaskFlags();
  if (!(flags & GMF_ALL_VALID)) {
    r.valid().assign(r.plane_size(), 0);
    const int mask_bands = (flags & GMF_PER_DATASET) ? 1 : nb;
    std::vector<std::uint8_t> m(r.plane_size());
    for (int b = 0; b < mask_bands; ++b) {
      if (ds->GetRasterBand(b + 1)->GetMaskBand()->RasterIO(GF_Read, 0, 0, w, h, m.data(), w, h,
                                                            GDT_Byte, 0, 0, nullptr) != CE_None)
        throw_gdal_error<InputError>(name + ": cannot read the nodata mask");
      for (std::size_t i = 0; i < m.size(); ++i) r.valid()[i] |= m[i] ? 1 : 0;
    }
  }
  const bool masked = !r.valid().empty();

  // Pixels.
  bool any_float = false, any_mid = false;
  std::uint8_t max_byte = 0;
  for (int b = 0; b < nb; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b + 1);
    GDALDataType t = band->GetRasterDataType();
    std::uint8_t* plane = r.plane(cls[b]);
    if (t == GDT_Byte) {
      if (band->RasterIO(GF_Read, 0, 0, w, h, plane, w, h, GDT_Byte, 0, 0, nullptr) != CE_None)
        throw_gdal_error<InputError>(name + ": cannot read band " + std::to_string(b + 1));
      for (std::size_t i = 0; i < r.plane_size(); ++i) {
        if (masked && !r.valid()[i]) continue;
        max_byte = std::max(max_byte, plane[i]);
        any_mid |= plane[i] != 0 && plane[i] != 255;
      }
    } else if (t == GDT_Float32 || t == GDT_Float64) {
      any_float = true;
      std::vector<float> row(w);
      for (int y = 0; y < h; ++y) {
        if (band->RasterIO(GF_Read, 0, y, w, 1, row.data(), w, 1, GDT_Float32, 0, 0, nullptr) !=
            CE_None)
          throw_gdal_error<InputError>(name + ": cannot read band " + std::to_string(b + 1));
        for (int x = 0; x < w; ++x) {
          std::size_t i = static_cast<std::size_t>(y) * w + x;
          if (masked && !r.valid()[i]) continue;
          float p = row[x];
          if (!(p >= 0.0f && p <= 1.0f))
            throw InputError(name + ": band " + std::to_string(b + 1) + " (" +
                             class_name(cls[b]) + ") has value " + std::to_string(p) +
                             " at row " + std::to_string(y) + ", column " + std::to_string(x) +
                             "; float bands must hold probabilities in [0, 1] (NaN only as "
                             "nodata)");
          plane[i] = static_cast<std::uint8_t>(std::lround(p * 255.0f));
        }
      }
    } else {
      throw InputError(name + ": band " + std::to_string(b + 1) + " has type " +
                       GDALGetDataTypeName(t) +
                       "; need Byte (0/255 or p * 255) or Float32 probabilities in [0, 1]");
    }
  }
  if (masked)  // nodata values are not class values
    for (int c = 0; c < kNumClasses; ++c)
      for (std::size_t i = 0; i < r.plane_size(); ++i)
        if (!r.valid()[i]) r.plane(c)[i] = 0;

  const char* tag = ds->GetMetadataItem("MAPPRIOR_PROBABILITY");
  if (tag) {
    r.is_probability = std::string(tag) == "1";
  } else if (any_float || any_mid) {
    r.is_probability = any_float || max_byte > 1;
  }
  if (!tag && !any_float && max_byte == 1) {
    log::info() << name << ": bands hold 0/1; reading them as class masks (0/255)";
    for (auto& v : r.data()) v = v ? 255 : 0;
    r.is_probability = false;
  }
  log::debug() << "read " << name << ": " << w << " x " << h << " px"
               << (r.is_probability ? ", probabilities" : "") << (masked ? ", with nodata" : "");
  return r;
}

MapSpool::MapSpool(const fs::path& path, int width, int height, const GeoReference& geo,
                   int block)
    : path_(path) {
  install_gdal_error_handler();
  GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!gtiff) throw OutputError("GDAL has no GTiff driver; reinstall libgdal");
  CPLStringList co;
  co.SetNameValue("BIGTIFF", "YES");
  co.SetNameValue("COMPRESS", "DEFLATE");
  co.SetNameValue("ZLEVEL", "1");
  co.SetNameValue("SPARSE_OK", "TRUE");
  co.SetNameValue("TILED", "YES");
  co.SetNameValue("BLOCKXSIZE", std::to_string(block).c_str());
  co.SetNameValue("BLOCKYSIZE", std::to_string(block).c_str());
  gdal_clear_error();
  ds_ = gtiff->Create(path.c_str(), width, height, kNumClasses, GDT_Byte, co.List());
  if (!ds_)
    throw_gdal_error<OutputError>(path.string() + ": cannot create the map spool" +
                                  disk_full_hint(path.parent_path()));
  set_georeference(ds_, geo, path);
  for (int c = 0; c < kNumClasses; ++c)
    ds_->GetRasterBand(c + 1)->SetDescription(class_name(c).c_str());
  create_mask(ds_, kNumClasses, 0, path);
}

MapSpool::~MapSpool() {
  if (ds_) GDALClose(ds_);
}

void MapSpool::set_metadata(const std::map<std::string, std::string>& tags, bool is_probability) {
  for (const auto& [key, value] : tags) {
    const std::string k = metadata_key(key);
    if (!reserved_tag(k)) ds_->SetMetadataItem(k.c_str(), value.c_str());
  }
  ds_->SetMetadataItem("MAPPRIOR_PROBABILITY", is_probability ? "1" : "0");
}

void MapSpool::write(int x0, int y0, const LayoutRaster& tile) {
  if (!ds_) throw OutputError(path_.string() + ": the map spool is closed");
  if (x0 < 0 || y0 < 0 || x0 + tile.width() > ds_->GetRasterXSize() ||
      y0 + tile.height() > ds_->GetRasterYSize())
    throw InputError(path_.string() + ": a tile at (" + std::to_string(x0) + ", " +
                     std::to_string(y0) + ") lies outside the map");
  static const std::vector<int> all = {0, 1, 2, 3, 4, 5};
  write_window(ds_, x0, y0, tile, all, true, 0, path_);
}

void MapSpool::close() {
  if (!ds_) return;
  DatasetPtr ds(ds_);
  ds_ = nullptr;
  close_checked(ds, path_);
}

GeoTiffSource::GeoTiffSource(const fs::path& path) : path_(path) {
  require_input_file(path, "GeoTIFF");
  install_gdal_error_handler();
  const std::string name = path.string();
  gdal_clear_error();
  ds_ = GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY);
  if (!ds_)
    throw_gdal_error<InputError>(name + ": not a raster GDAL can read; give a GeoTIFF layer stack");
  try {
    StackHeader hd = read_header(ds_, name);
    for (int b = 1; b <= kNumClasses; ++b)
      if (ds_->GetRasterBand(b)->GetRasterDataType() != GDT_Byte)
        throw InputError(name + ": band " + std::to_string(b) + " is not Byte; only uint8 layer "
                         "stacks are read a window at a time (read_geotiff reads the others)");
    cls_ = hd.cls;
    geo_ = hd.geo;
    metadata_ = hd.metadata;
  } catch (...) {
    GDALClose(ds_);
    throw;
  }
  width_ = ds_->GetRasterXSize();
  height_ = ds_->GetRasterYSize();
  const char* tag = ds_->GetMetadataItem("MAPPRIOR_PROBABILITY");
  probability_ = tag && std::string(tag) == "1";
  masked_ = !(ds_->GetRasterBand(1)->GetMaskFlags() & GMF_ALL_VALID);
}

GeoTiffSource::~GeoTiffSource() {
  if (ds_) GDALClose(ds_);
}

LayoutRaster GeoTiffSource::window(int x0, int y0, int w, int h) const {
  GeoReference g = geo_;
  const Eigen::Vector2d o = geo_.pixel_to_world(x0, y0);
  g.origin_x = o.x();
  g.origin_y = o.y();
  LayoutRaster out(w, h, g);
  out.is_probability = probability_;
  out.valid().assign(out.plane_size(), 0);
  const int cx0 = std::max(0, x0), cy0 = std::max(0, y0);
  const int cx1 = std::min(width_, x0 + w), cy1 = std::min(height_, y0 + h);
  if (cx1 <= cx0 || cy1 <= cy0) return out;
  const int cw = cx1 - cx0, ch = cy1 - cy0;
  const std::size_t at = static_cast<std::size_t>(cy0 - y0) * w + (cx0 - x0);
  for (int b = 0; b < kNumClasses; ++b)
    if (ds_->GetRasterBand(b + 1)->RasterIO(GF_Read, cx0, cy0, cw, ch, out.plane(cls_[b]) + at,
                                            cw, ch, GDT_Byte, 1, w, nullptr) != CE_None)
      throw_gdal_error<InputError>(path_.string() + ": cannot read band " + std::to_string(b + 1));
  std::uint8_t* v = out.valid().data() + at;
  if (masked_) {
    if (ds_->GetRasterBand(1)->GetMaskBand()->RasterIO(GF_Read, cx0, cy0, cw, ch, v, cw, ch,
                                                       GDT_Byte, 1, w, nullptr) != CE_None)
      throw_gdal_error<InputError>(path_.string() + ": cannot read the nodata mask");
  }
  for (int r = 0; r < ch; ++r)
    for (int c = 0; c < cw; ++c) {
      const std::size_t i = at + static_cast<std::size_t>(r) * w + c;
      std::uint8_t& m = out.valid()[i];
      m = masked_ ? (m ? 1 : 0) : 1;
      if (!m)
        for (int k = 0; k < kNumClasses; ++k) out.plane(k)[i] = 0;
    }
  return out;
}

bool GeoTiffSource::may_have_data(int x0, int y0, int w, int h) const {
  const int cx0 = std::max(0, x0), cy0 = std::max(0, y0);
  const int cx1 = std::min(width_, x0 + w), cy1 = std::min(height_, y0 + h);
  if (cx1 <= cx0 || cy1 <= cy0) return false;
  // Without a mask every pixel is mapped. With one, the mask's blocks tell: a data block of
  // mapped background is all zero, and SPARSE_OK leaves such blocks unwritten too.
  if (!masked_) return true;
  const int st = ds_->GetRasterBand(1)->GetMaskBand()->GetDataCoverageStatus(
      cx0, cy0, cx1 - cx0, cy1 - cy0, 0, nullptr);
  return st != GDAL_DATA_COVERAGE_STATUS_EMPTY;
}

}  // namespace mapprior
