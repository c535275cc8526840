#include "mapprior/core/classes.h"

#include <stdexcept>

namespace mapprior {

namespace {
const std::array<std::string, kNumClasses> kNames = {
    "drivable_area", "ped_crossing", "walkway", "stop_line", "carpark_area", "divider"};
const std::array<Rgb, kNumClasses> kColors = {{
    {166, 206, 227},  // drivable_area: light blue
    {251, 154, 153},  // ped_crossing: pink
    {178, 223, 138},  // walkway: light green
    {227, 26, 28},    // stop_line: red
    {255, 127, 0},    // carpark_area: orange
    {31, 120, 180},   // divider: dark blue
}};
}  // namespace

const std::string& class_name(int c) {
  if (c < 0 || c >= kNumClasses) throw std::out_of_range("class index out of range");
  return kNames[static_cast<size_t>(c)];
}

int class_index(const std::string& name) {
  for (int c = 0; c < kNumClasses; ++c)
    if (kNames[static_cast<size_t>(c)] == name) return c;
  return -1;
}

Rgb class_color(int c) {
  if (c < 0 || c >= kNumClasses) throw std::out_of_range("class index out of range");
  return kColors[static_cast<size_t>(c)];
}

Rgb background_color() { return {40, 40, 40}; }
Rgb nodata_color() { return {255, 255, 255}; }

}  // namespace mapprior
