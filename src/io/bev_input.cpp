#include "mapprior/io/bev_input.h"

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/version.h"
#include "mapprior/io/gdal_util.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <sstream>

#include <cpl_string.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

namespace mapprior {

namespace {

// ---------------------------------------------------------------- shared checks

constexpr char kNpyMagic[6] = {'\x93', 'N', 'U', 'M', 'P', 'Y'};
constexpr std::uint64_t kMaxNpyHeader = 1 << 20;  // bytes; np.save writes < 1 KB
constexpr int kChunkRows = 256;                   // rows per RasterIO call when writing

const std::string& fix_hint() {
  static const std::string s =
      "give a NumPy .npy float32 array [6, H, W] (np.save) or a 6-band Float32 GeoTIFF";
  return s;
}

std::string all_class_names() {
  std::string s;
  for (int c = 0; c < kNumClasses; ++c) s += (c ? ", " : "") + class_name(c);
  return s;
}

std::string float_text(float v) {
  std::ostringstream s;
  s.precision(std::numeric_limits<float>::max_digits10);
  s << v;
  return s.str();
}

// Python's repr of a shape tuple: "()", "(6,)", "(6, 200, 200)".
std::string shape_text(const std::vector<std::uint64_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  if (shape.size() == 1) s += ",";
  return s + ")";
}

void check_size(const std::string& name, std::uint64_t width, std::uint64_t height,
                const std::string& shape) {
  if (width == 0 || height == 0)
    throw InputError(name + ": has an empty plane (W = " + std::to_string(width) +
                     ", H = " + std::to_string(height) + "; " + shape +
                     "); a BEV map needs H and W of at least 1");
  if (width > static_cast<std::uint64_t>(kMaxBevSide) ||
      height > static_cast<std::uint64_t>(kMaxBevSide))
    throw InputError(name + ": is " + std::to_string(width) + " x " + std::to_string(height) +
                     " px (W x H, " + shape + "), over the limit of " +
                     std::to_string(kMaxBevSide) + " x " + std::to_string(kMaxBevSide) +
                     " px; crop or tile it");
}

// Values must be finite and in [0, 1]; those within kProbabilityTolerance outside are clamped.
// `where(c)` names the plane or band holding class c; `nan_fix` says how to get rid of NaN / Inf
// in this kind of file.
void check_probabilities(const std::string& name, BevProbabilities& y,
                         const std::function<std::string(int)>& where, const std::string& nan_fix) {
  struct Bad {
    std::size_t count = 0;
    int c = -1;
    std::size_t i = 0;
    float v = 0.0f;
    void add(int cls, std::size_t idx, float val) {
      if (count++ == 0) c = cls, i = idx, v = val;
    }
  } nonfinite, outside;
  const std::size_t n = y.plane_size();
  for (int c = 0; c < kNumClasses; ++c) {
    float* p = y.data.data() + c * n;
    for (std::size_t i = 0; i < n; ++i) {
      const float v = p[i];
      if (v >= 0.0f && v <= 1.0f) continue;
      if (!std::isfinite(v)) {
        nonfinite.add(c, i, v);
      } else if (v >= -kProbabilityTolerance && v < 0.0f) {
        p[i] = 0.0f;
      } else if (v <= 1.0f + kProbabilityTolerance && v > 1.0f) {
        p[i] = 1.0f;
      } else {
        outside.add(c, i, v);
      }
    }
  }
  auto in_all = [](std::size_t count, const std::string& what) {
    return std::to_string(count) + " " + what + (count == 1 ? "" : "s") + " in all";
  };
  auto pixel = [&](const Bad& b) {
    return "row " + std::to_string(b.i / y.width) + ", column " + std::to_string(b.i % y.width);
  };
  if (nonfinite.count) {
    const std::string what = std::isnan(nonfinite.v) ? "NaN" : nonfinite.v > 0 ? "+Inf" : "-Inf";
    throw InputError(name + ": " + where(nonfinite.c) + " has " + what + " at " + pixel(nonfinite) +
                     " (" + in_all(nonfinite.count, "NaN/Inf value") +
                     "); probabilities must be finite numbers in [0, 1]: fix the model output "
                     "or " +
                     nan_fix);
  }
  if (outside.count)
    throw InputError(name + ": " + where(outside.c) + " has value " + float_text(outside.v) +
                     " at " + pixel(outside) + ", outside [0, 1] (" +
                     in_all(outside.count, "value") +
                     "); probabilities must lie in [0, 1]: apply a sigmoid if these are "
                     "logits, divide by 255 if they are 0..255");
}

// ---------------------------------------------------------------- .npy

struct NpyHeader {
  std::string descr;
  bool fortran_order = false;
  std::vector<std::uint64_t> shape;
};

// The header is a Python dict literal: {'descr': '<f4', 'fortran_order': False, 'shape': (6,
// 200, 200), } padded with spaces and a newline. Only the literals np.save writes are parsed.
class NpyHeaderParser {
 public:
  NpyHeaderParser(std::string text, std::string name)
      : text_(std::move(text)), name_(std::move(name)) {}

  NpyHeader parse() {
    NpyHeader h;
    bool has_descr = false, has_order = false, has_shape = false;
    skip_ws();
    expect('{');
    for (;;) {
      skip_ws();
      if (peek() == '}') break;
      const std::string key = string_literal();
      skip_ws();
      expect(':');
      skip_ws();
      if (key == "descr" && !has_descr) {
        if (peek() == '[')
          throw InputError(name_ +
                           ": holds a structured (record) array; save one float32 array "
                           "[6, H, W] with np.save");
        h.descr = string_literal();
        has_descr = true;
      } else if (key == "fortran_order" && !has_order) {
        h.fortran_order = boolean_literal();
        has_order = true;
      } else if (key == "shape" && !has_shape) {
        h.shape = tuple_literal();
        has_shape = true;
      } else {
        fail("unexpected or repeated key '" + key + "'");
      }
      skip_ws();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() != '}') fail("expected ',' or '}' after the value of '" + key + "'");
    }
    ++pos_;
    skip_ws();
    if (pos_ != text_.size()) fail("text after the closing '}'");
    if (!has_descr || !has_order || !has_shape)
      fail(std::string("missing key '") +
           (!has_descr   ? "descr"
            : !has_order ? "fortran_order"
                         : "shape") +
           "'");
    return h;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    std::string excerpt = text_.substr(0, 120);
    while (!excerpt.empty() && std::isspace(static_cast<unsigned char>(excerpt.back())))
      excerpt.pop_back();
    for (char& ch : excerpt)
      if (!std::isprint(static_cast<unsigned char>(ch))) ch = '?';
    throw InputError(name_ + ": malformed .npy header (" + what + " at character " +
                     std::to_string(pos_) + " of \"" + excerpt +
                     "\"); write the array with numpy's np.save");
  }
  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  void skip_ws() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  void expect(char ch) {
    if (peek() != ch) fail(std::string("expected '") + ch + "'");
    ++pos_;
  }
  std::string string_literal() {
    const char q = peek();
    if (q != '\'' && q != '"') fail("expected a quoted string");
    const std::size_t end = text_.find(q, pos_ + 1);
    if (end == std::string::npos) fail("unterminated string");
    std::string s = text_.substr(pos_ + 1, end - pos_ - 1);
    pos_ = end + 1;
    return s;
  }
  bool boolean_literal() {
    for (bool b : {true, false}) {
      const std::string word = b ? "True" : "False";
      if (text_.compare(pos_, word.size(), word) == 0) {
        pos_ += word.size();
        return b;
      }
    }
    fail("expected True or False");
  }
  std::vector<std::uint64_t> tuple_literal() {
    std::vector<std::uint64_t> dims;
    expect('(');
    skip_ws();
    while (peek() != ')') {
      if (!std::isdigit(static_cast<unsigned char>(peek()))) fail("expected a dimension");
      std::uint64_t v = 0;
      while (std::isdigit(static_cast<unsigned char>(peek()))) {
        const std::uint64_t d = static_cast<std::uint64_t>(peek() - '0');
        if (v > (std::numeric_limits<std::uint64_t>::max() - d) / 10)
          throw InputError(name_ +
                           ": a shape dimension overflows 64 bits; the header is corrupt "
                           "(write the array with np.save)");
        v = v * 10 + d;
        ++pos_;
      }
      if (peek() == 'L') ++pos_;  // Python 2 numpy wrote longs as 200L
      dims.push_back(v);
      skip_ws();
      if (peek() == ',') {
        ++pos_;
        skip_ws();
      } else if (peek() != ')') {
        fail("expected ',' or ')' in the shape");
      }
    }
    ++pos_;
    return dims;
  }

  std::string text_, name_;
  std::size_t pos_ = 0;
};

// "float64", "uint8", "big-endian float32" ... for a dtype string like '<f8'.
std::string dtype_words(const std::string& descr) {
  if (descr.size() < 2) return "unknown dtype";
  const char order = descr[0], kind = descr[1];
  const std::string size = descr.substr(2);
  std::string bits;
  try {
    const int bytes = std::stoi(size);  // '<f501283891' would overflow the * 8
    if (bytes > 0 && bytes <= 64) bits = std::to_string(bytes * 8);
  } catch (const std::exception&) {
    bits = "";
  }
  std::string w;
  switch (kind) {
    case 'f':
      w = "float" + bits;
      break;
    case 'i':
      w = "int" + bits;
      break;
    case 'u':
      w = "uint" + bits;
      break;
    case 'c':
      w = "complex" + bits;
      break;
    case 'b':
      w = "bool";
      break;
    case 'O':
      w = "Python objects";
      break;
    case 'U':
      w = "unicode strings";
      break;
    case 'S':
      w = "byte strings";
      break;
    default:
      w = "dtype kind '" + std::string(1, kind) + "'";
      break;
  }
  if (order == '>') w = "big-endian " + w;
  return w;
}

[[noreturn]] void throw_dtype(const std::string& name, const std::string& descr) {
  std::string fix =
      descr.size() > 1 && descr[0] == '>' ? "arr.astype('<f4')" : "arr.astype(np.float32)";
  std::string msg = name + ": dtype '" + descr + "' (" + dtype_words(descr) +
                    "); need little-endian float32 '<f4' probabilities in [0, 1]: convert with " +
                    fix + " before np.save";
  if (descr == "|u1" || descr == "<u1" || descr == "|b1")
    msg += " (a 0/255 class mask: (arr / 255).astype(np.float32))";
  throw InputError(msg);
}

std::uint32_t le32(const unsigned char* p) {
  return p[0] | (p[1] << 8) | (p[2] << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

constexpr bool host_is_little_endian() { return __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__; }

void swap_float_bytes(float* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    auto* b = reinterpret_cast<unsigned char*>(v + i);
    std::swap(b[0], b[3]);
    std::swap(b[1], b[2]);
  }
}

BevProbabilities read_npy(const fs::path& path, std::uint64_t file_size) {
  const std::string name = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(name + ": cannot open (" + std::strerror(errno) + ")");
  auto truncated_header = [&] {
    return InputError(name + ": truncated .npy file: it ends inside the header (" +
                      std::to_string(file_size) + " bytes); re-save it with np.save");
  };
  unsigned char pre[12] = {};
  if (file_size < 10 || !in.read(reinterpret_cast<char*>(pre), 10)) throw truncated_header();
  const int major = pre[6], minor = pre[7];
  if (major < 1 || major > 3 || minor != 0)
    throw InputError(name + ": .npy format version " + std::to_string(major) + "." +
                     std::to_string(minor) +
                     " is not supported (1.0, 2.0 and 3.0 are); re-save it with np.save");
  std::uint64_t header_len = pre[8] | (pre[9] << 8), data_start = 10;
  if (major >= 2) {
    if (file_size < 12 || !in.read(reinterpret_cast<char*>(pre + 10), 2)) throw truncated_header();
    header_len = le32(pre + 8);
    data_start = 12;
  }
  if (header_len > kMaxNpyHeader)
    throw InputError(name + ": malformed .npy header (it claims " + std::to_string(header_len) +
                     " bytes); write the array with numpy's np.save");
  if (data_start + header_len > file_size) throw truncated_header();
  std::string text(header_len, '\0');
  if (!in.read(text.data(), static_cast<std::streamsize>(header_len))) throw truncated_header();
  data_start += header_len;
  const NpyHeader h = NpyHeaderParser(text, name).parse();

  if (h.descr != "<f4") throw_dtype(name, h.descr);
  if (h.fortran_order)
    throw InputError(name +
                     ": the array is stored in Fortran order (fortran_order: True); "
                     "save a C-order array: np.save(path, np.ascontiguousarray(arr))");
  const std::string shape = shape_text(h.shape);
  const std::vector<std::uint64_t>& s = h.shape;
  const bool planes_first =
      (s.size() == 3 && s[0] == kNumClasses) || (s.size() == 4 && s[0] == 1 && s[1] == kNumClasses);
  if (!planes_first) {
    std::string msg = name + ": expected " + std::to_string(kNumClasses) +
                      " class planes [6, H, W] (or a batch of one, [1, 6, H, W]), found shape " +
                      shape + "; planes in the order " + all_class_names();
    if ((s.size() == 3 || s.size() == 4) && s.back() == kNumClasses)
      msg += s.size() == 3 ? "; this looks channels-last: save arr.transpose(2, 0, 1)"
                           : "; this looks channels-last: save arr.transpose(0, 3, 1, 2)";
    throw InputError(msg);
  }
  const std::uint64_t height = s[s.size() - 2], width = s.back();
  check_size(name, width, height, "shape " + shape);

  // Within the size limit the byte count cannot overflow.
  const std::uint64_t values = kNumClasses * width * height;
  const std::uint64_t bytes = values * sizeof(float);
  const std::uint64_t have = file_size - data_start;
  if (have < bytes)
    throw InputError(name + ": truncated .npy data: shape " + shape + " needs " +
                     std::to_string(bytes) + " bytes of float32, the file holds " +
                     std::to_string(have) + "; was the copy interrupted? Re-save it with np.save");
  if (have > bytes)
    throw InputError(name + ": has " + std::to_string(have - bytes) +
                     " bytes after the data of shape " + shape +
                     "; not a single np.save array (np.savez archives are not supported)");

  BevProbabilities y;
  y.width = static_cast<int>(width);
  y.height = static_cast<int>(height);
  y.data.resize(values);
  if (!in.read(reinterpret_cast<char*>(y.data.data()), static_cast<std::streamsize>(bytes)))
    throw InputError(name + ": read failed after the header (" + std::strerror(errno) + ")");
  if (!host_is_little_endian()) swap_float_bytes(y.data.data(), y.data.size());
  y.geo = GeoReference::local(0.0, y.height * kMetersPerPixel);
  y.georeferenced = false;
  check_probabilities(
      name, y,
      [&](int c) {
        const std::string idx =
            s.size() == 4 ? "[0, " + std::to_string(c) + "]" : "[" + std::to_string(c) + "]";
        return "plane " + idx + " (" + class_name(c) + ")";
      },
      "replace them, e.g. np.nan_to_num(arr, nan=0.0)");
  log::debug() << "read " << name << ": .npy " << shape << ", " << y.width << " x " << y.height
               << " px";
  return y;
}

// ---------------------------------------------------------------- GeoTIFF

struct DatasetCloser {
  void operator()(GDALDataset* d) const {
    if (d) GDALClose(d);
  }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

// The same rules as read_geotiff (geotiff.cpp): north-up square pixels, MAPPRIOR_CRS_OFFSET
// restores the local frame of files this project wrote. Kept in step with it by hand: the
// shared helper belongs in gdal_util once geotiff.cpp is free to change.
bool read_georeference(GDALDataset* ds, const std::string& name, GeoReference& geo) {
  double gt[6];
  if (ds->GetGeoTransform(gt) != CE_None) return false;
  if (gt[2] != 0.0 || gt[4] != 0.0)
    throw InputError(name + ": the geotransform is rotated; warp it north-up first (gdalwarp " +
                     name + " out.tif)");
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
  if (const OGRSpatialReference* srs = ds->GetSpatialRef()) {
    char* wkt = nullptr;
    const char* opts[] = {"FORMAT=WKT2_2018", nullptr};
    if (srs->exportToWkt(&wkt, opts) == OGRERR_NONE && wkt) geo.crs = wkt;
    CPLFree(wkt);
  }
  return true;
}

// Band b (0-based) -> class: by description when the six descriptions name the six classes
// (files this project wrote), else by order.
std::vector<int> band_classes(GDALDataset* ds, const std::string& name) {
  std::vector<int> cls(kNumClasses);
  std::vector<bool> seen(kNumClasses, false);
  bool any_desc = false;
  for (int b = 0; b < kNumClasses; ++b) {
    const std::string d = ds->GetRasterBand(b + 1)->GetDescription();
    any_desc |= !d.empty();
    const int c = class_index(d);
    if (c < 0 || seen[c]) {
      if (any_desc)
        log::warn() << name << ": band descriptions are not the class names; reading bands in "
                    << "the order " << all_class_names();
      for (int k = 0; k < kNumClasses; ++k) cls[k] = k;
      return cls;
    }
    seen[c] = true;
    cls[b] = c;
  }
  return cls;
}

BevProbabilities read_raster(const fs::path& path) {
  const std::string name = path.string();
  install_gdal_error_handler();
  gdal_clear_error();
  DatasetPtr ds(GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY));
  if (!ds) {
    const std::string msg =
        name + ": neither a NumPy .npy array nor a raster GDAL can read; " + fix_hint();
    // GDAL sets no error for a file no driver recognises.
    if (CPLGetLastErrorType() == CE_None) throw InputError(msg);
    throw_gdal_error<InputError>(msg);
  }
  const int nb = ds->GetRasterCount();
  if (nb != kNumClasses)
    throw InputError(name + ": has " + std::to_string(nb) + " band" + (nb == 1 ? "" : "s") +
                     ", need " + std::to_string(kNumClasses) + " class bands (" +
                     all_class_names() + ") of float probabilities in [0, 1]");
  const int w = ds->GetRasterXSize(), h = ds->GetRasterYSize();
  check_size(name, static_cast<std::uint64_t>(w), static_cast<std::uint64_t>(h),
             std::to_string(nb) + " bands");
  for (int b = 1; b <= nb; ++b) {
    const GDALDataType t = ds->GetRasterBand(b)->GetRasterDataType();
    if (t != GDT_Float32 && t != GDT_Float64)
      throw InputError(name + ": band " + std::to_string(b) + " is " + GDALGetDataTypeName(t) +
                       "; wrong dtype: probabilities must be float in [0, 1] (Float32 or "
                       "Float64); " +
                       (t == GDT_Byte ? "a 0/255 class mask can be converted with gdal_translate "
                                        "-ot Float32 -scale 0 255 0 1 in.tif out.tif"
                                      : "convert with gdal_translate -ot Float32 -scale <min> "
                                        "<max> 0 1 in.tif out.tif"));
  }
  const std::vector<int> cls = band_classes(ds.get(), name);

  BevProbabilities y;
  y.width = w;
  y.height = h;
  y.georeferenced = read_georeference(ds.get(), name, y.geo);
  if (!y.georeferenced) {
    log::warn() << name << ": no geotransform; assuming a local frame at " << kMetersPerPixel
                << " m/px";
    y.geo = GeoReference::local(0.0, h * kMetersPerPixel);
  }
  y.data.assign(kNumClasses * y.plane_size(), 0.0f);
  std::vector<std::uint8_t> mask;
  for (int b = 0; b < nb; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b + 1);
    float* plane = y.data.data() + cls[b] * y.plane_size();
    if (band->RasterIO(GF_Read, 0, 0, w, h, plane, w, h, GDT_Float32, 0, 0, nullptr) != CE_None)
      throw_gdal_error<InputError>(name + ": cannot read band " + std::to_string(b + 1));
    // Nodata (a band's nodata value, an internal mask, alpha) marks pixels the model did not
    // see: they read as probability 0, not as an error, so a NaN nodata value is fine too.
    if (band->GetMaskFlags() & GMF_ALL_VALID) continue;
    mask.resize(y.plane_size());
    if (band->GetMaskBand()->RasterIO(GF_Read, 0, 0, w, h, mask.data(), w, h, GDT_Byte, 0, 0,
                                      nullptr) != CE_None)
      throw_gdal_error<InputError>(name + ": cannot read the nodata mask of band " +
                                   std::to_string(b + 1));
    for (std::size_t i = 0; i < mask.size(); ++i)
      if (!mask[i]) plane[i] = 0.0f;
  }
  check_probabilities(
      name, y,
      [&](int c) {
        const int b = static_cast<int>(std::find(cls.begin(), cls.end(), c) - cls.begin());
        return "band " + std::to_string(b + 1) + " (" + class_name(c) + ")";
      },
      "mark them as nodata (gdal_edit.py -a_nodata nan " + name + "), which reads as 0");
  log::debug() << "read " << name << ": " << w << " x " << h << " px float probabilities"
               << (y.georeferenced ? "" : ", no geotransform");
  return y;
}

std::string lower_extension(const fs::path& p) {
  std::string e = p.extension().string();
  for (char& ch : e) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return e;
}

// GDALClose flushes; a failure there (disk full) is only visible through the error state.
void close_checked(DatasetPtr& ds, const fs::path& target) {
  gdal_clear_error();
  ds->FlushCache();
  if (CPLGetLastErrorType() == CE_Failure)
    throw_gdal_error<OutputError>(target.string() + ": flushing the GeoTIFF failed");
  ds.reset();
  if (CPLGetLastErrorType() == CE_Failure)
    throw_gdal_error<OutputError>(target.string() + ": closing the GeoTIFF failed");
}

}  // namespace

std::vector<std::string> class_band_names() {
  std::vector<std::string> names;
  for (int c = 0; c < kNumClasses; ++c) names.push_back(class_name(c));
  return names;
}

BevProbabilities read_bev_input(const fs::path& path) {
  require_input_file(path, "BEV input");
  const std::string name = path.string();
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec) throw InputError(name + ": cannot read its size (" + ec.message() + ")");
  if (size == 0) throw InputError(name + ": is empty (0 bytes); " + fix_hint());

  char magic[sizeof(kNpyMagic)] = {};
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(name + ": cannot open (" + std::strerror(errno) + ")");
    in.read(magic, sizeof(magic));
  }
  if (std::memcmp(magic, kNpyMagic, sizeof(kNpyMagic)) == 0) return read_npy(path, size);
  const std::string ext = lower_extension(path);
  if (ext == ".npz" || std::memcmp(magic, "PK\x03\x04", 4) == 0)
    throw InputError(name +
                     ": is a zip archive (np.savez?); save the one [6, H, W] float32 "
                     "array with np.save(path, arr)");
  if (ext == ".npy")
    throw InputError(name +
                     ": not a NumPy .npy file (bad magic: it does not start with "
                     "\\x93NUMPY); write it with np.save");
  return read_raster(path);
}

void write_npy(const fs::path& path, const float* data, const std::vector<std::size_t>& shape) {
  std::uint64_t count = 1;
  std::vector<std::uint64_t> dims(shape.begin(), shape.end());
  for (std::uint64_t d : dims) {
    if (d != 0 && count > std::numeric_limits<std::uint64_t>::max() / sizeof(float) / d)
      throw InputError(path.string() + ": array shape " + shape_text(dims) + " overflows");
    count *= d;
  }
  if (count > 0 && !data)
    throw InputError(path.string() + ": no data for an array of shape " + shape_text(dims));

  std::string header =
      "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape_text(dims) + ", }";
  // np.save pads magic + length + header + '\n' to a multiple of 64 bytes (aligned data).
  const bool v2 = header.size() + 1 + 10 > 65535;
  const std::size_t prefix = v2 ? 12 : 10;
  header.append((64 - (prefix + header.size() + 1) % 64) % 64, ' ');
  header += '\n';
  std::string head(kNpyMagic, sizeof(kNpyMagic));
  head += static_cast<char>(v2 ? 2 : 1);
  head += '\0';
  const std::uint64_t len = header.size();
  for (std::size_t k = 0; k < (v2 ? 4u : 2u); ++k)
    head += static_cast<char>((len >> (8 * k)) & 0xff);
  head += header;

  AtomicFile out(path);
  {
    std::ofstream f(out.temp_path(), std::ios::binary);
    if (!f)
      throw OutputError(path.string() + ": cannot create file (" + std::strerror(errno) + ")");
    f.write(head.data(), static_cast<std::streamsize>(head.size()));
    if (host_is_little_endian()) {
      f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(count * 4));
    } else {
      std::vector<float> chunk;
      for (std::uint64_t i = 0; i < count; i += chunk.size()) {
        chunk.assign(data + i, data + std::min<std::uint64_t>(count, i + (1 << 16)));
        swap_float_bytes(chunk.data(), chunk.size());
        f.write(reinterpret_cast<const char*>(chunk.data()),
                static_cast<std::streamsize>(chunk.size() * 4));
      }
    }
    f.flush();
    if (!f)
      throw OutputError(path.string() + ": write failed (" + std::strerror(errno) +
                        "); is the disk full?");
  }
  out.commit();
  log::debug() << "wrote " << path.string() << ": .npy " << shape_text(dims);
}

void write_probability_tif(const fs::path& path, const float* planes, int bands, int width,
                           int height, const GeoReference& geo,
                           const std::vector<std::string>& band_names) {
  const std::string name = path.string();
  if (bands < 1 || width < 1 || height < 1)
    throw InputError(name + ": nothing to write (" + std::to_string(bands) + " bands of " +
                     std::to_string(width) + " x " + std::to_string(height) + " px)");
  if (!planes) throw InputError(name + ": no pixel data to write");
  if (!band_names.empty() && static_cast<int>(band_names.size()) != bands)
    throw InputError(name + ": " + std::to_string(band_names.size()) + " band names for " +
                     std::to_string(bands) + " bands");
  if (!(geo.resolution > 0.0))
    throw InputError(name + ": resolution " + std::to_string(geo.resolution) +
                     " m/px is not positive");
  install_gdal_error_handler();
  GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!gtiff) throw OutputError("GDAL has no GTiff driver; reinstall libgdal");
  CPLStringList co;
  co.SetNameValue("BIGTIFF", "IF_SAFER");
  co.SetNameValue("COMPRESS", "DEFLATE");
  co.SetNameValue("PREDICTOR", "3");  // floating-point predictor: smooth maps compress well
  co.SetNameValue("TILED", "YES");
  co.SetNameValue("BLOCKXSIZE", "256");
  co.SetNameValue("BLOCKYSIZE", "256");

  AtomicFile out(path);
  gdal_clear_error();
  DatasetPtr ds(
      gtiff->Create(out.temp_path().c_str(), width, height, bands, GDT_Float32, co.List()));
  if (!ds)
    throw_gdal_error<OutputError>(name + ": cannot create the GeoTIFF; choose a writable --out");
  std::array<double, 6> gt = geo.geotransform();
  if (ds->SetGeoTransform(gt.data()) != CE_None)
    throw_gdal_error<OutputError>(name + ": cannot set the geotransform");
  if (!geo.crs.empty()) {
    OGRSpatialReference srs;
    if (srs.SetFromUserInput(geo.crs.c_str(),
                             OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
        OGRERR_NONE)
      throw InputError(name + ": the CRS '" + geo.crs.substr(0, 120) +
                       "' cannot be parsed; give WKT, a PROJ string or EPSG:<code>");
    if (ds->SetSpatialRef(&srs) != CE_None)
      throw_gdal_error<OutputError>(name + ": cannot set the CRS");
  }
  ds->SetMetadataItem("MAPPRIOR_VERSION", MAPPRIOR_VERSION);
  std::ostringstream off;
  off.precision(17);
  off << geo.crs_offset.x() << " " << geo.crs_offset.y();
  ds->SetMetadataItem("MAPPRIOR_CRS_OFFSET", off.str().c_str());
  for (std::size_t b = 0; b < band_names.size(); ++b)
    ds->GetRasterBand(static_cast<int>(b) + 1)->SetDescription(band_names[b].c_str());

  const std::size_t plane = static_cast<std::size_t>(width) * height;
  for (int y0 = 0; y0 < height; y0 += kChunkRows) {
    const int rows = std::min(kChunkRows, height - y0);
    // GDAL's write API takes a non-const buffer but only reads it.
    auto* src = const_cast<float*>(planes) + static_cast<std::size_t>(y0) * width;
    if (ds->RasterIO(GF_Write, 0, y0, width, rows, src, width, rows, GDT_Float32, bands, nullptr,
                     sizeof(float), static_cast<GSpacing>(width) * sizeof(float),
                     static_cast<GSpacing>(plane * sizeof(float)), nullptr) != CE_None)
      throw_gdal_error<OutputError>(name + ": write failed; is the disk full?");
  }
  close_checked(ds, path);
  out.commit();
  log::debug() << "wrote " << name << ": " << bands << " Float32 bands, " << width << " x "
               << height << " px";
}

}  // namespace mapprior
