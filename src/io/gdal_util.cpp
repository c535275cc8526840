#include "mapprior/io/gdal_util.h"

#include <mutex>

#include <cpl_error.h>
#include <gdal.h>
#include <ogr_spatialref.h>

#include "mapprior/core/log.h"

namespace mapprior {

namespace {
void CPL_STDCALL route_to_log(CPLErr level, CPLErrorNum code, const char* msg) {
  switch (level) {
    case CE_None:
    case CE_Debug:
      log::debug() << "GDAL: " << msg;
      break;
    case CE_Warning:
      log::warn() << "GDAL: " << msg;
      break;
    default:
      // The caller checks the status and throws with this message; keep it out of the error log.
      log::debug() << "GDAL error " << code << ": " << msg;
      break;
  }
}
}  // namespace

void install_gdal_error_handler() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    CPLSetErrorHandler(route_to_log);
  });
}

std::string gdal_last_error() {
  const char* msg = CPLGetLastErrorMsg();
  if (!msg || !*msg) return "unknown GDAL error";
  return msg;
}

void gdal_clear_error() { CPLErrorReset(); }

std::string crs_to_wkt(const std::string& user_input) {
  install_gdal_error_handler();
  OGRSpatialReference srs;
  if (srs.SetFromUserInput(user_input.c_str(),
                           OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
      OGRERR_NONE)
    throw InputError("CRS '" + user_input.substr(0, 200) +
                     "' cannot be parsed; give WKT, a PROJ string or EPSG:<code>");
  char* wkt = nullptr;
  const char* opts[] = {"FORMAT=WKT2_2018", nullptr};
  if (srs.exportToWkt(&wkt, opts) != OGRERR_NONE || !wkt) {
    CPLFree(wkt);
    throw InputError("CRS '" + user_input.substr(0, 200) + "' cannot be written as WKT");
  }
  std::string out(wkt);
  CPLFree(wkt);
  return out;
}

bool same_crs(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  install_gdal_error_handler();
  OGRSpatialReference sa, sb;
  if (sa.SetFromUserInput(a.c_str(), OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
      OGRERR_NONE)
    return false;
  if (sb.SetFromUserInput(b.c_str(), OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
      OGRERR_NONE)
    return false;
  return sa.IsSame(&sb);
}

bool crs_is_geographic(const std::string& crs) {
  if (crs.empty()) return false;
  install_gdal_error_handler();
  OGRSpatialReference s;
  if (s.SetFromUserInput(crs.c_str(), OGRSpatialReference::SET_FROM_USER_INPUT_LIMITATIONS_get()) !=
      OGRERR_NONE)
    return false;
  return s.IsGeographic();
}

void limit_gdal_cache(std::size_t bytes) {
  install_gdal_error_handler();
  GDALSetCacheMax64(static_cast<GIntBig>(bytes));
}

}  // namespace mapprior
