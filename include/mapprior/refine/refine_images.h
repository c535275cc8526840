#pragma once
// Pictures of refine results, shared by `mapprior refine` and the eval refine figure.
//
//   write_png(colorize(probability_raster(mean, w, h)), "mean.png");
//   write_png(uncertainty_image(variance, w, h), "uncertainty.png");
#include "mapprior/core/layout_raster.h"
#include "mapprior/io/png.h"

namespace mapprior {

// A LayoutRaster of probabilities (p * 255, clamped to [0, 1] first) from plane-major float
// planes [6][H][W].
LayoutRaster probability_raster(const float* planes, int width, int height,
                                const GeoReference& geo = {});

// Uncertainty heat map of a per-class variance stack [6][H][W]: the largest per-class standard
// deviation, from dark blue (sure) through red to yellow (sd 0.5, a 50/50 pixel).
RgbImage uncertainty_image(const float* variance, int width, int height);

}  // namespace mapprior
