// GIF fly-through: frame count and delays read back with giflib, heading-up views.
#include "mapprior/io/gif.h"

#include <cstdlib>

#include <gif_lib.h>
#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior/io/png.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {
// 200 m x 200 m; an 8 m road east along y = 100 from x = 20 to 100, then north to y = 180.
LayoutRaster l_road() {
  LayoutRaster m(400, 400, GeoReference::local(0, 200));
  for (int row = 0; row < 400; ++row)
    for (int col = 0; col < 400; ++col) {
      Vec2 p = m.geo.pixel_to_world(col + 0.5, row + 0.5);
      bool east = p.x() >= 16 && p.x() <= 104 && std::abs(p.y() - 100) <= 4;
      bool north = p.y() >= 96 && p.y() <= 184 && std::abs(p.x() - 100) <= 4;
      if (east || north) m.at(LayoutClass::kDrivable, row, col) = 255;
      if (north && p.y() > 180.5) m.at(LayoutClass::kStopLine, row, col) = 255;  // at the end
    }
  return m;
}
Route l_route() { return Route({{20, 100}, {100, 100}, {100, 180}}); }
}  // namespace

TEST(Gif, FramePositionsAreCappedEvenly) {
  GifOptions o;
  o.frame_step = 10;
  auto all = frame_positions(160, o);
  ASSERT_EQ(all.size(), 17u);
  EXPECT_DOUBLE_EQ(all.back(), 160);
  o.max_frames = 5;
  auto few = frame_positions(160, o);
  ASSERT_EQ(few.size(), 5u);
  // picks 0, 4, 8, 12, 16 of the 17 positions
  EXPECT_DOUBLE_EQ(few[1], 40);
  EXPECT_DOUBLE_EQ(few[4], 160);
}

TEST(Gif, FramesAreHeadingUp) {
  LayoutRaster m = l_road();
  Route r = l_route();
  GifOptions o;
  o.frame_size = 64;  // 32 m
  TempDir tmp;
  for (double s : {20.0, 40.0, 60.0, 100.0, 130.0}) {  // away from the corner at s = 80 and the ends
    LayoutRaster f = bev_frame(m, r, s, o);
    // The road runs vertically through the centre: centre column on road at top and bottom,
    // 14 m to either side off road.
    for (int row : {2, 32, 61}) {
      EXPECT_EQ(f.at(LayoutClass::kDrivable, row, 32), 255) << "s " << s << " row " << row;
      EXPECT_EQ(f.at(LayoutClass::kDrivable, row, 4), 0) << "s " << s << " row " << row;
      EXPECT_EQ(f.at(LayoutClass::kDrivable, row, 59), 0) << "s " << s << " row " << row;
    }
    write_png(colorize(f), tmp / ("frame_" + std::to_string(int(s)) + ".png"));
  }
  // Near the end the stop line is ahead (top half), never behind.
  LayoutRaster end = bev_frame(m, r, 160, o);
  int top = 0, bottom = 0;
  for (int row = 0; row < 64; ++row)
    for (int col = 0; col < 64; ++col)
      (row < 32 ? top : bottom) += end.at(LayoutClass::kStopLine, row, col) > 0;
  EXPECT_GT(top, 0);
  EXPECT_EQ(bottom, 0);
  // Left of travel is on the left: at s = 70 (at (90, 100), heading east) the arm going north
  // is 10 m ahead and continues to the left (row 12, col 12), not to the right (col 52).
  LayoutRaster pre = bev_frame(m, r, 70, o);
  EXPECT_EQ(pre.at(LayoutClass::kDrivable, 12, 12), 255);
  EXPECT_EQ(pre.at(LayoutClass::kDrivable, 12, 52), 0);
  if (const char* keep = std::getenv("MAPPRIOR_KEEP_FRAMES"))
    for (const auto& e : fs::directory_iterator(tmp.path))
      fs::copy_file(e.path(), fs::path(keep) / e.path().filename(),
                    fs::copy_options::overwrite_existing);
}

TEST(Gif, WrittenGifHasFramesDelaysAndPalette) {
  TempDir tmp;
  GifOptions o;
  o.frame_size = 64;
  o.frame_step = 10;
  o.frame_delay_cs = 7;
  o.max_frames = 6;
  GifStats s = write_flythrough_gif(l_road(), l_route(), tmp / "fly.gif", o);
  EXPECT_EQ(s.frames, 6);
  int err = 0;
  GifFileType* g = DGifOpenFileName((tmp / "fly.gif").c_str(), &err);
  ASSERT_NE(g, nullptr);
  ASSERT_EQ(DGifSlurp(g), GIF_OK);
  EXPECT_EQ(g->ImageCount, 6);
  EXPECT_EQ(g->SWidth, 64);
  EXPECT_EQ(g->SHeight, 64);
  ASSERT_NE(g->SColorMap, nullptr);
  EXPECT_EQ(g->SColorMap->Colors[1].Red, class_color(0).r);
  for (int i = 0; i < g->ImageCount; ++i) {
    GraphicsControlBlock gcb;
    ASSERT_EQ(DGifSavedExtensionToGCB(g, i, &gcb), GIF_OK);
    EXPECT_EQ(gcb.DelayTime, 7);
  }
  // First frame (heading east at s = 0): the centre pixel is the ego marker or road.
  const GifByteType* px = g->SavedImages[0].RasterBits;
  EXPECT_EQ(px[2 * 64 + 32], 1);  // ahead on the road: palette index of drivable_area
  EXPECT_EQ(px[2 * 64 + 2], 0);   // ahead, 15 m left: background
  DGifCloseFile(g, &err);
}

TEST(Gif, BadOptionsAndUnwritablePath) {
  TempDir tmp;
  GifOptions o;
  o.max_frames = 0;
  EXPECT_THROW(write_flythrough_gif(l_road(), l_route(), tmp / "a.gif", o), InputError);
  o = GifOptions{};
  o.frame_step = -1;
  EXPECT_THROW(write_flythrough_gif(l_road(), l_route(), tmp / "a.gif", o), InputError);
  EXPECT_THROW(write_flythrough_gif(l_road(), l_route(), tmp / "nodir" / "a.gif", {}),
               OutputError);
  EXPECT_TRUE(fs::is_empty(tmp.path));
}
