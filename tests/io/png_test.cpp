// PNG renderings: palette order, probability blending, nodata, area-averaged overviews.
#include "mapprior/io/png.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapprior/core/error.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;
using mapprior_test::TempDir;

namespace {
void expect_rgb(RgbImage& img, int row, int col, Rgb c) {
  const std::uint8_t* p = img.px(row, col);
  EXPECT_EQ(int(p[0]), int(c.r)) << "row " << row << " col " << col;
  EXPECT_EQ(int(p[1]), int(c.g)) << "row " << row << " col " << col;
  EXPECT_EQ(int(p[2]), int(c.b)) << "row " << row << " col " << col;
}
}  // namespace

TEST(Png, PaintOrderPutsMarkingsOverRoad) {
  LayoutRaster r(4, 2);
  r.at(LayoutClass::kDrivable, 0, 0) = 255;
  r.at(LayoutClass::kDrivable, 0, 1) = 255;
  r.at(LayoutClass::kDivider, 0, 1) = 255;     // divider over road
  r.at(LayoutClass::kWalkway, 0, 2) = 255;
  r.at(LayoutClass::kCarpark, 0, 2) = 255;     // walkway painted after carpark
  r.at(LayoutClass::kStopLine, 1, 0) = 255;
  r.at(LayoutClass::kPedCrossing, 1, 0) = 255; // stop line after crossing
  RgbImage img = colorize(r);
  ASSERT_EQ(img.width, 4);
  ASSERT_EQ(img.height, 2);
  expect_rgb(img, 0, 0, class_color(0));
  expect_rgb(img, 0, 1, class_color(5));
  expect_rgb(img, 0, 2, class_color(2));
  expect_rgb(img, 1, 0, class_color(3));
  expect_rgb(img, 0, 3, background_color());
}

TEST(Png, ProbabilityBlendsAndNodataIsWhite) {
  LayoutRaster r(2, 1);
  r.is_probability = true;
  r.at(LayoutClass::kDrivable, 0, 0) = 51;  // p = 0.2
  r.valid() = {1, 0};
  RgbImage img = colorize(r);
  // 40 + (166 - 40) * 0.2 = 65.2, 40 + (206 - 40) * 0.2 = 73.2, 40 + (227 - 40) * 0.2 = 77.4
  expect_rgb(img, 0, 0, {65, 73, 77});
  expect_rgb(img, 0, 1, nodata_color());
}

TEST(Png, WritePngRoundTripsThroughOpenCv) {
  TempDir tmp;
  LayoutRaster r(5, 3);
  r.at(LayoutClass::kWalkway, 1, 4) = 255;
  write_png(colorize(r), tmp / "a.png");
  cv::Mat m = cv::imread((tmp / "a.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(m.cols, 5);
  ASSERT_EQ(m.rows, 3);
  cv::Vec3b bgr = m.at<cv::Vec3b>(1, 4);
  EXPECT_EQ(bgr[2], class_color(2).r);
  EXPECT_EQ(bgr[1], class_color(2).g);
  EXPECT_EQ(bgr[0], class_color(2).b);
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path), fs::directory_iterator()), 1);
}

TEST(Png, OverviewAveragesAreas) {
  TempDir tmp;
  // 8 x 4: left half drivable, right half background; half of each 2 x 2 block in column 2.
  LayoutRaster r(8, 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) r.at(LayoutClass::kDrivable, y, x) = 255;
  for (int y = 0; y < 4; ++y) r.at(LayoutClass::kDrivable, y, 4) = 255;
  write_overview_png(r, tmp / "o.png", 4);
  cv::Mat m = cv::imread((tmp / "o.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(m.cols, 4);
  ASSERT_EQ(m.rows, 2);
  cv::Vec3b road = m.at<cv::Vec3b>(0, 0), mixed = m.at<cv::Vec3b>(0, 2), bg = m.at<cv::Vec3b>(0, 3);
  EXPECT_EQ(road[2], 166);
  EXPECT_EQ(bg[2], 40);
  EXPECT_NEAR(mixed[2], (166 + 40) / 2.0, 1.0);  // red channel averaged over the block
  EXPECT_NEAR(mixed[0], (227 + 40) / 2.0, 1.0);
}

TEST(Png, EmptyImageIsAnError) {
  TempDir tmp;
  EXPECT_THROW(write_png(RgbImage{}, tmp / "e.png"), InputError);
  EXPECT_THROW(write_overview_png(LayoutRaster(), tmp / "e.png"), InputError);
  EXPECT_FALSE(fs::exists(tmp / "e.png"));
}

TEST(Png, UnwritablePathIsAnOutputError) {
  TempDir tmp;
  std::ofstream(tmp / "file") << "x";
  EXPECT_THROW(write_png(colorize(LayoutRaster(2, 2)), tmp / "file" / "a.png"), OutputError);
}

TEST(Png, PaletteAssetMatchesClassColours) {
  auto j = nlohmann::json::parse(std::ifstream(mapprior_test::kAssets / "palette.json"));
  for (int c = 0; c < kNumClasses; ++c) {
    ASSERT_TRUE(j.contains(class_name(c))) << class_name(c);
    auto v = j[class_name(c)];
    EXPECT_EQ(v[0].get<int>(), class_color(c).r) << class_name(c);
    EXPECT_EQ(v[1].get<int>(), class_color(c).g) << class_name(c);
    EXPECT_EQ(v[2].get<int>(), class_color(c).b) << class_name(c);
  }
  EXPECT_EQ(j["background"][0].get<int>(), background_color().r);
  EXPECT_EQ(j["nodata"][0].get<int>(), nodata_color().r);
}
