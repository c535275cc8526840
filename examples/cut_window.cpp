// Reads a map source, cuts one rotated 96 m window around a point and writes it as a PNG.
//
//   example_cut_window /usr/share/sumo/tools/game/DRT/osm.net.xml 1500 800 30 window.png
#include <cstdlib>
#include <iostream>

#include "mapprior/core/error.h"
#include "mapprior/data/dataset_builder.h"
#include "mapprior/data/map_source.h"
#include "mapprior/io/png.h"

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: " << argv[0] << " MAP X_M Y_M ANGLE_DEG OUT.png\n";
    return 2;
  }
  try {
    mapprior::LayoutRaster map = mapprior::read_map(argv[1]);
    const int size = mapprior::kWindowPixels;
    std::vector<std::uint8_t> bits(static_cast<std::size_t>(mapprior::kNumClasses) * size * size);
    mapprior::cut_window(map, std::atof(argv[2]), std::atof(argv[3]), std::atof(argv[4]), 0, size,
                         bits.data());
    mapprior::LayoutRaster window(size, size);
    for (std::size_t i = 0; i < bits.size(); ++i) window.data()[i] = bits[i] ? 255 : 0;
    mapprior::write_png(mapprior::colorize(window), argv[5]);
    for (int c = 0; c < mapprior::kNumClasses; ++c)
      std::cout << mapprior::class_name(c) << " " << window.class_fraction(c) << "\n";
  } catch (const mapprior::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return e.exit_code();
  }
  return 0;
}
