#pragma once
// Builds the training windows: real maps -> rotated, flipped 192 x 192 windows, split by fixed
// spatial hold-out blocks, stored bit-packed (core/window_dataset.h) with a JSON manifest.
//
//   DatasetBuildOptions opt;                    // the DESIGN §2 sources, 24 000 + 2 400 windows
//   opt.out = "data/ds";
//   DatasetManifest m = build_dataset(opt);     // data/ds/{train,val}.mpw + manifest.json
//   std::cout << m.json.dump(2);
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapprior/core/layout_raster.h"

namespace mapprior {

namespace fs = std::filesystem;

struct DatasetSource {
  std::string name;                // short id used in the manifest ("berlin_drt")
  fs::path path;                   // any format read_map() accepts
  bool rebuild_sidewalks = false;  // SUMO nets without sidewalks: netconvert --sidewalks.guess
  double weight = 1.0;             // relative share of windows, times the source's usable area
  // Sources that cover the same ground share a frame, so that one hold-out block (placed on
  // their union) is held out of all of them. Empty: the source has a frame of its own.
  std::string frame;
  Eigen::Vector2d frame_offset = Eigen::Vector2d::Zero();  // metres: frame = local + offset
};

// A rectangle in a source's local frame (metres) whose windows are validation only.
struct HoldoutBlock {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

struct DatasetBuildOptions {
  std::vector<DatasetSource> sources = default_sources();
  fs::path out;                      // output directory
  int train_windows = 24000;         // windows in train.mpw
  int val_windows = 2400;            // windows in val.mpw
  std::uint64_t seed = 1;            // same seed, same sources -> byte-identical files
  double road_centred = 0.7;         // probability a window is centred on a drivable pixel
  double min_drivable = 0.05;        // windows with less drivable area are rejected
  double holdout_x0 = 0.62;          // hold-out block: this x range of each source's extent
  double holdout_x1 = 0.82;          //   (fractions of the width), full height
  int window = kWindowPixels;        // pixels a side
  int max_attempts = 400;            // rejection-sampling attempts per window before giving up

  static std::vector<DatasetSource> default_sources();
  void check() const;  // throws InputError explaining what is wrong
};

struct DatasetManifest {
  nlohmann::json json;  // what manifest.json holds
};

DatasetManifest build_dataset(const DatasetBuildOptions& options);

// The hold-out block of an extent (x0, y0, x1, y1 in metres) for the given options: the
// [holdout_x0, holdout_x1] fraction of its width, full height.
HoldoutBlock holdout_block(const HoldoutBlock& extent, const DatasetBuildOptions& options);

// Cuts one window: rotate by angle_deg about (cx, cy) metres, then apply dihedral transform flip
// (0..7: bit 0 = transpose, bit 1 = flip rows, bit 2 = flip columns). Writes classes*size*size
// bytes (0/1) to out. Pixels outside the raster are 0.
void cut_window(const LayoutRaster& raster, double cx, double cy, double angle_deg, int flip,
                int size, std::uint8_t* out);

struct PreviewOptions {
  fs::path data;           // dataset directory
  std::string split = "train";
  int count = 48;          // windows on the sheet
  int columns = 8;
  std::uint64_t seed = 1;  // which windows
  fs::path out;            // PNG path
};
void write_dataset_preview(const PreviewOptions& options);

}  // namespace mapprior
