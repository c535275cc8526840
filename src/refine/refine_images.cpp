#include "mapprior/refine/refine_images.h"

#include <algorithm>
#include <cmath>

namespace mapprior {

LayoutRaster probability_raster(const float* planes, int width, int height, const GeoReference& geo) {
  LayoutRaster r(width, height, geo);
  for (std::size_t i = 0; i < r.data().size(); ++i)
    r.data()[i] = static_cast<std::uint8_t>(std::lround(std::clamp(planes[i], 0.f, 1.f) * 255));
  return r;
}

RgbImage uncertainty_image(const float* variance, int width, int height) {
  RgbImage img;
  img.width = width, img.height = height;
  img.rgb.assign(static_cast<std::size_t>(width) * height * 3, 0);
  const std::size_t plane = static_cast<std::size_t>(width) * height;
  for (std::size_t i = 0; i < plane; ++i) {
    float v = 0;
    for (int c = 0; c < kNumClasses; ++c) v = std::max(v, variance[c * plane + i]);
    const float t = std::min(1.f, std::sqrt(v) / 0.5f);
    std::uint8_t* p = img.rgb.data() + i * 3;
    p[0] = static_cast<std::uint8_t>(255 * std::min(1.f, 2 * t));
    p[1] = static_cast<std::uint8_t>(255 * std::max(0.f, 2 * t - 1));
    p[2] = static_cast<std::uint8_t>(80 * (1 - t));
  }
  return img;
}

}  // namespace mapprior
