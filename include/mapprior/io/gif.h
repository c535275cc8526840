#pragma once
// Animated GIF fly-through (giflib): ego-centred, heading-up BEV frames every frame_step metres
// along a route, in the class palette.
//
//   GifOptions opt;  opt.frame_step = 10;  opt.max_frames = 300;
//   GifStats s = write_flythrough_gif(map, route, "out/flythrough.gif", opt);   // atomic
//   LayoutRaster f = bev_frame(map, route, 120.0, opt);   // the view at s = 120 m
#include <cstdint>
#include <filesystem>
#include <vector>

#include "mapprior/core/layout_raster.h"
#include "mapprior/core/map_source.h"
#include "mapprior/core/route.h"

namespace mapprior {

namespace fs = std::filesystem;

struct GifOptions {
  int frame_size = 200;        // pixels, square frames
  double resolution = kMetersPerPixel;  // metres per frame pixel (200 px = 100 m)
  double frame_step = 10;      // metres of route between frames
  int frame_delay_cs = 10;     // hundredths of a second per frame (GIF's unit)
  int max_frames = 300;        // more frames are subsampled evenly to this many
  double smoothing = 20;       // metres: window of the heading, so views do not snap at corners
  bool ego_marker = true;      // a small arrow at the centre pointing up
  void check() const;
};

struct GifStats {
  int frames = 0;
  std::uintmax_t file_bytes = 0;
};

// The arc lengths (metres) of the frames: every frame_step from 0, capped at max_frames by
// picking evenly spaced ones (first and last kept).
std::vector<double> frame_positions(double route_length, const GifOptions& options);

// The ego-centred, heading-up view at arc length s: the ego at the frame centre, the travel
// direction up (row 0 ahead), left of travel on the left. Nearest-neighbour; off-map = nodata.
LayoutRaster bev_frame(const LayoutRaster& map, const Route& route, double s,
                       const GifOptions& options = {});

// The fixed GIF colour map (16 entries): 0 background, 1..6 classes 0..5, 7 nodata, 8 ego.
std::vector<Rgb> gif_palette();

GifStats write_flythrough_gif(const LayoutRaster& map, const Route& route, const fs::path& path,
                              const GifOptions& options = {});
GifStats write_flythrough_gif(const MapSource& map, const Route& route, const fs::path& path,
                              const GifOptions& options = {});

}  // namespace mapprior
