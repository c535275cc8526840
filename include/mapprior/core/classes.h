#pragma once
// The six layout classes, in nuScenes order. Classes are binary and may overlap.
//
//   for (int c = 0; c < kNumClasses; ++c)
//     std::cout << class_name(c) << " " << int(class_color(c).r) << "\n";
//   int c = class_index("walkway");  // 2
#include <array>
#include <cstdint>
#include <string>

namespace mapprior {

enum class LayoutClass : int {
  kDrivable = 0,
  kPedCrossing = 1,
  kWalkway = 2,
  kStopLine = 3,
  kCarpark = 4,
  kDivider = 5,
};

inline constexpr int kNumClasses = 6;
inline constexpr double kMetersPerPixel = 0.5;
inline constexpr int kWindowPixels = 192;   // 96 m
inline constexpr int kTokenGrid = 12;       // 12 x 12 tokens per window
inline constexpr int kPixelsPerToken = 16;  // 8 m

struct Rgb {
  std::uint8_t r, g, b;
};

// Class names as used in band descriptions, manifests and JSON output.
const std::string& class_name(int c);
// Index of a class name, or -1.
int class_index(const std::string& name);
// The default palette (assets/palette.json holds the same colours for outside tools).
Rgb class_color(int c);
// Background colour of rendered maps, and colour of nodata.
Rgb background_color();
Rgb nodata_color();

}  // namespace mapprior
