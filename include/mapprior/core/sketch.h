#pragma once
// Sketches (issue 5's sketch guidance): road centre lines drawn as coarse corridors. The sketch
// model (`train sampler --mode refine --preset sketch --one-step`) learns p(layout | sketch) from
// sketches of real windows; `generate` then draws the route the same way, so a road follows it.
//
//   std::vector<float> y = simulate_sketch(gt_planes, 192, 192, SketchParams{}, /*seed=*/7);
//   y[kDrivable * H * W + i]   // 1 inside a corridor, 0 elsewhere; every other plane is 0
//
// Plain C++ (no OpenCV): the model module uses it to make training pairs.
#include <cstdint>
#include <string>
#include <vector>

#include "mapprior/core/geometry.h"
#include "mapprior/core/skeleton.h"

namespace mapprior {

// The name of the sketch model's "perception preset" (train sampler --mode refine --preset).
inline constexpr const char* kSketchPreset = "sketch";
// Width-coded sketches (`--preset sketch-widths`): each centre line's corridor is as wide as its
// road's width class, so a sketch says where a narrow street or a wide arterial goes.
inline constexpr const char* kSketchWidthsPreset = "sketch-widths";
inline bool is_sketch_preset(const std::string& name) {
  return name == kSketchPreset || name == kSketchWidthsPreset;
}

// Road width classes of width-coded sketches, by the road's half width at its centre line (the
// distance to the nearest pixel off the road): narrow below 4 m (up to two lanes), medium below
// 6 m (three), wide from 6 m (four and more, or a junction's middle). The corridor drawn for a
// class is its half width plus a margin; narrow is the plain sketch's 4 m.
inline constexpr int kRoadWidthClasses = 3;
inline constexpr const char* kRoadWidthNames[kRoadWidthClasses] = {"narrow", "medium", "wide"};
inline constexpr double kRoadWidthFrom_m[kRoadWidthClasses] = {0.0, 4.0, 6.0};
inline constexpr double kRoadWidthCorridor_m[kRoadWidthClasses] = {4.0, 6.0, 8.0};
int road_width_class(double half_width_m);
// Length shares of the classes at the centre lines of 3 000 train windows of the default
// dataset (val: 0.77, 0.15, 0.08): what `generate` draws a route's and side streets' classes with.
inline constexpr double kRoadWidthShare[kRoadWidthClasses] = {0.69, 0.23, 0.08};

struct SketchParams {
  double corridor_m = 4.0;   // corridor half width around a centre line
  double spur_m = 8.0;       // centre-line spurs shorter than this are pruned (blob junctions)
  // Training sketches leave out part of the roads, so that the model learns that a road may
  // exist where the sketch has none (a route is drawn alone, without its side streets): a smooth
  // random field over cells of drop_scale_m, and the centre lines where it is below a threshold
  // drawn uniformly from [0, drop_max] are dropped.
  double drop_max = 0.6;
  double drop_scale_m = 32.0;
  // Width-coded: corridors of kRoadWidthCorridor_m by class instead of corridor_m everywhere.
  bool widths = false;
  void check() const;  // InputError naming the field
};

// Centre lines of a road mask: thinning on a border-padded copy (so roads that leave the
// window run up to its edge), spurs shorter than spur_px pruned.
BinaryMask road_centre_lines(const BinaryMask& road, double spur_px);
// Pixels within radius_px of an on pixel of `lines`.
BinaryMask corridors(const BinaryMask& lines, double radius_px);
// Euclidean distance (pixels) from every pixel to the nearest off pixel of `mask`; pixels
// outside the mask count as on, so a road that leaves the window is not narrowed there.
std::vector<float> distance_to_off(const BinaryMask& mask);
// Sets the pixels within radius_px of the segment a-b (pixel coordinates: x = column + 0.5 at a
// pixel's centre, y = row + 0.5).
void draw_corridor(BinaryMask& mask, const Vec2& a, const Vec2& b, double radius_px);

// The training sketch of a ground truth gt (plane-major [6][H][W] bytes, nonzero = on): its
// drivable centre lines, part dropped (seeded), as corridors. Returns [6][H][W] probabilities,
// the corridors in the drivable plane and 0 elsewhere. resolution: metres per pixel.
std::vector<float> simulate_sketch(const std::uint8_t* gt, int height, int width,
                                   const SketchParams& params, std::uint64_t seed,
                                   double resolution = 0.5);

}  // namespace mapprior
