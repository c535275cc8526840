#pragma once
// Simulated BEV perception (DESIGN §5): a degradation model of a ground-truth layout that
// reproduces what a BEV network's output looks like, for training and evaluating refine on maps
// that have no sensors. Deterministic for a given seed. Needs no OpenCV, so the refine trainer
// builds with LibTorch alone.
//
//   PerceptionParams p = PerceptionParams::preset("lidar");
//   Perception y = simulate_perception(gt_planes, 192, 192, p, /*seed=*/7);
//   y.prob[c * H * W + i]     // y': probability of class c at pixel i, in [0, 1]
//   y.visibility[i]           // 1 seen, 0 occluded or out of range (a feature channel x)
//
// What it does, in order, per class (the ego sits at the raster centre unless set):
//  1. boundary jitter: the ground truth is resampled through a smooth random displacement field
//     whose amplitude grows with range;
//  2. paint classes (crossing, stop line, divider) are broken into fragments by a smooth random
//     keep-mask;
//  3. blur whose width grows with range (the camera's range smear);
//  4. the result becomes a logit whose sharpness falls with range, plus a per-class bias
//     (under-confidence), a calibration temperature (over- or under-confidence) and smooth
//     noise; false-positive blobs are added to area classes;
//  5. occlusion: random obstacles around the ego cast shadows, the lidar loses blocks of returns
//     far away, and nothing is seen beyond the maximum range; unseen pixels fall back towards a
//     low, smeared guess.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mapprior/core/classes.h"

namespace mapprior {

struct PerceptionParams {
  std::string name = "custom";
  double max_range_m = 55;          // nothing is seen beyond this distance from the ego
  double jitter_near_px = 0.8;      // displacement-field amplitude at the ego
  double jitter_far_px = 2.0;       // ... at max range
  double blur_near_px = 0.5;        // Gaussian sigma at the ego
  double blur_far_px = 1.5;         // ... at max range
  double sharpness_near = 6.0;      // logit = sharpness * (2 s - 1) at the ego
  double sharpness_far = 2.0;       // ... at max range
  double temperature = 1.0;         // > 1 under-confident, < 1 over-confident
  double logit_noise = 0.6;         // amplitude of smooth logit noise
  std::array<double, kNumClasses> paint_keep{1, 0.6, 1, 0.6, 1, 0.6};  // kept fraction per class
  std::array<double, kNumClasses> class_bias{0, -0.5, 0, -0.5, 0, -0.5};  // added to the logit
  int obstacles = 6;                // occluders around the ego
  double sparse_from_m = 30;        // lidar: blocks of missing returns start at this range
  double sparse_drop_far = 0.5;     // ... and reach this drop probability at max range
  double false_positive_blobs = 2;  // expected blobs per 96 m window on area classes
  double unseen_logit = -2.5;       // logit of an unseen pixel before the smeared guess is added

  // camera: range smear, fair paint. lidar: sharp near, poor paint, sparse far. fused: both.
  // Throws InputError listing the presets for another name.
  static PerceptionParams preset(const std::string& name);
  static const std::vector<std::string>& preset_names();
  void check() const;  // InputError naming the field
};

struct Perception {
  int width = 0, height = 0;
  std::vector<float> prob;        // [6][H][W] probabilities y'
  std::vector<float> visibility;  // [H][W] 1 seen, 0 unseen
  std::vector<float> range;       // [H][W] distance from the ego / max range, clamped to [0, 1.5]
};

// gt: plane-major [6][H][W] bytes, nonzero = on. ego_col/ego_row in pixels (negative = centre).
Perception simulate_perception(const std::uint8_t* gt, int height, int width,
                               const PerceptionParams& params, std::uint64_t seed,
                               double ego_col = -1, double ego_row = -1,
                               double resolution = kMetersPerPixel);

}  // namespace mapprior
