#include "mapprior/io/gif.h"

#include <array>
#include <cmath>

#include <gif_lib.h>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/progress.h"

namespace mapprior {

namespace {

constexpr int kNodataIndex = 7, kEgoIndex = 8, kColours = 16;
// Areas first, paint last: the last class present wins a pixel (as in colorize()).
constexpr std::array<int, kNumClasses> kPaintOrder = {0, 4, 2, 1, 3, 5};

std::string gif_error(int code) {
  const char* s = GifErrorString(code);
  return s ? s : ("giflib error " + std::to_string(code));
}

// Closes the GIF on every path; a failed close is reported by close().
struct GifWriter {
  GifFileType* gif = nullptr;
  std::string name;
  ~GifWriter() {
    if (gif) {
      int err = 0;
      EGifCloseFile(gif, &err);
    }
  }
  void check(int status, const char* what) {
    if (status == GIF_ERROR)
      throw OutputError(name + ": " + what + " failed (" + gif_error(gif->Error) + ")" +
                        disk_full_hint(fs::path(name).parent_path()));
  }
  void close() {
    int err = 0;
    GifFileType* g = gif;
    gif = nullptr;
    if (EGifCloseFile(g, &err) == GIF_ERROR)
      throw OutputError(name + ": finishing the GIF failed (" + gif_error(err) + ")" +
                        disk_full_hint(fs::path(name).parent_path()));
  }
};

}  // namespace

void GifOptions::check() const {
  if (frame_size < 16 || frame_size > 2048)
    throw InputError("--frame-size " + std::to_string(frame_size) + " px must be in 16..2048");
  if (!(resolution > 0)) throw InputError("GIF resolution must be > 0 m/px");
  if (!(frame_step > 0))
    throw InputError("--frame-step " + std::to_string(frame_step) + " m must be > 0");
  if (frame_delay_cs < 0 || frame_delay_cs > 65535)
    throw InputError("--frame-delay " + std::to_string(frame_delay_cs) +
                     " (hundredths of a second) must be in 0..65535");
  if (max_frames < 1)
    throw InputError("--max-frames " + std::to_string(max_frames) + " must be at least 1");
  if (smoothing < 0) throw InputError("GIF heading smoothing must be >= 0 m");
}

std::vector<double> frame_positions(double route_length, const GifOptions& o) {
  o.check();
  const long n = static_cast<long>(std::floor(route_length / o.frame_step + 1e-9)) + 1;
  std::vector<double> s;
  if (n <= o.max_frames) {
    for (long k = 0; k < n; ++k) s.push_back(static_cast<double>(k) * o.frame_step);
    return s;
  }
  // Evenly spaced picks of the n frame positions, first and last kept.
  const long m = o.max_frames;
  for (long k = 0; k < m; ++k) {
    long idx = m == 1 ? 0 : static_cast<long>(std::llround(static_cast<double>(k) * (n - 1) / (m - 1)));
    s.push_back(static_cast<double>(idx) * o.frame_step);
  }
  return s;
}

LayoutRaster bev_frame(const LayoutRaster& map, const Route& route, double s,
                       const GifOptions& o) {
  const int n = o.frame_size;
  LayoutRaster out(n, n, GeoReference::local(-n * o.resolution / 2, n * o.resolution / 2,
                                             o.resolution));
  out.is_probability = map.is_probability;
  out.valid().assign(out.plane_size(), 1);
  const Vec2 p = route.point_at(s), fwd = route.direction_at(s, o.smoothing);
  const Vec2 right(fwd.y(), -fwd.x());
  for (int row = 0; row < n; ++row) {
    const double ahead = (n / 2.0 - (row + 0.5)) * o.resolution;
    for (int col = 0; col < n; ++col) {
      const double side = ((col + 0.5) - n / 2.0) * o.resolution;
      const Vec2 w = p + ahead * fwd + side * right;
      Eigen::Vector2d px = map.geo.world_to_pixel(w.x(), w.y());
      const int mc = static_cast<int>(std::floor(px.x())), mr = static_cast<int>(std::floor(px.y()));
      const std::size_t i = static_cast<std::size_t>(row) * n + col;
      if (mc < 0 || mr < 0 || mc >= map.width() || mr >= map.height() || !map.is_valid(mr, mc)) {
        out.valid()[i] = 0;
        continue;
      }
      const std::size_t j = static_cast<std::size_t>(mr) * map.width() + mc;
      for (int c = 0; c < kNumClasses; ++c) out.plane(c)[i] = map.plane(c)[j];
    }
  }
  return out;
}

std::vector<Rgb> gif_palette() {
  std::vector<Rgb> p(kColours, Rgb{0, 0, 0});
  p[0] = background_color();
  for (int c = 0; c < kNumClasses; ++c) p[1 + c] = class_color(c);
  p[kNodataIndex] = nodata_color();
  p[kEgoIndex] = {255, 221, 0};
  return p;
}

GifStats write_flythrough_gif(const LayoutRaster& map, const Route& route, const fs::path& path,
                              const GifOptions& o) {
  return write_flythrough_gif(RasterSource(map), route, path, o);
}

GifStats write_flythrough_gif(const MapSource& map, const Route& route, const fs::path& path,
                              const GifOptions& o) {
  o.check();
  if (map.width() == 0 || map.height() == 0) throw InputError(path.string() + ": the map is empty; no frames to draw");
  if (route.empty()) throw InputError(path.string() + ": the fly-through needs a route");
  const std::vector<double> positions = frame_positions(route.length(), o);
  const int n = o.frame_size;

  AtomicFile file(path);
  GifWriter w;
  w.name = path.string();
  int err = 0;
  w.gif = EGifOpenFileName(file.temp_path().c_str(), false, &err);
  if (!w.gif)
    throw OutputError(path.string() + ": cannot create the GIF (" + gif_error(err) +
                      "); choose a writable --out");
  EGifSetGifVersion(w.gif, true);  // GIF89a: delays and looping
  std::vector<GifColorType> colours(kColours);
  const std::vector<Rgb> pal = gif_palette();
  for (int i = 0; i < kColours; ++i) colours[i] = {pal[i].r, pal[i].g, pal[i].b};
  ColorMapObject* cmap = GifMakeMapObject(kColours, colours.data());
  if (!cmap) throw std::bad_alloc();
  const int screen = EGifPutScreenDesc(w.gif, n, n, 8, 0, cmap);
  GifFreeMapObject(cmap);  // giflib copies the map
  w.check(screen, "writing the screen descriptor");
  // NETSCAPE2.0 application extension: loop forever.
  w.check(EGifPutExtensionLeader(w.gif, APPLICATION_EXT_FUNC_CODE), "writing the loop block");
  w.check(EGifPutExtensionBlock(w.gif, 11, "NETSCAPE2.0"), "writing the loop block");
  const unsigned char loop[3] = {1, 0, 0};
  w.check(EGifPutExtensionBlock(w.gif, 3, loop), "writing the loop block");
  w.check(EGifPutExtensionTrailer(w.gif), "writing the loop block");

  std::vector<GifPixelType> line(n);
  Progress bar("gif frames", positions.size(), "frames");
  for (double s : positions) {
    GraphicsControlBlock gcb{};
    gcb.DisposalMode = DISPOSE_DO_NOT;
    gcb.UserInputFlag = false;
    gcb.DelayTime = o.frame_delay_cs;
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    GifByteType ext[4];
    EGifGCBToExtension(&gcb, ext);
    w.check(EGifPutExtension(w.gif, GRAPHICS_EXT_FUNC_CODE, 4, ext), "writing a frame delay");
    w.check(EGifPutImageDesc(w.gif, 0, 0, n, n, false, nullptr), "writing a frame header");
    // A source on disk is read around this frame only (half its diagonal, plus a pixel).
    Box2 b;
    b.extend(route.point_at(s));
    LayoutRaster part;
    LayoutRaster f =
        bev_frame(view_around(map, b, n * o.resolution * 0.7072 + o.resolution, part), route, s, o);
    for (int row = 0; row < n; ++row) {
      for (int col = 0; col < n; ++col) {
        const std::size_t i = static_cast<std::size_t>(row) * n + col;
        GifPixelType v = 0;
        if (!f.valid()[i]) {
          v = kNodataIndex;
        } else {
          // A fixed colour map cannot blend: probabilities are thresholded at 0.5.
          for (int c : kPaintOrder)
            if (f.plane(c)[i] >= 128) v = static_cast<GifPixelType>(1 + c);
        }
        line[col] = v;
      }
      if (o.ego_marker) {  // an arrow at the centre: a triangle pointing up, ~6 m long
        const int len = std::max(4, static_cast<int>(std::lround(6.0 / o.resolution)));
        const int top = n / 2 - len / 2, dy = row - top;
        if (dy >= 0 && dy < len) {
          const int half = dy * len / (2 * len) + 1;  // widens from 1 px to len/2
          for (int col = n / 2 - half; col < n / 2 + half; ++col)
            if (col >= 0 && col < n) line[col] = kEgoIndex;
        }
      }
      w.check(EGifPutLine(w.gif, line.data(), n), "writing frame pixels");
    }
    bar.tick();
  }
  bar.finish();
  w.close();
  file.commit();
  GifStats stats;
  stats.frames = static_cast<int>(positions.size());
  stats.file_bytes = fs::file_size(path);
  log::debug() << "wrote " << path.string() << ": " << stats.frames << " frames";
  return stats;
}

}  // namespace mapprior
