#include <algorithm>
#include <numeric>
#include <random>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/window_dataset.h"
#include "mapprior/data/dataset_builder.h"
#include "mapprior/io/png.h"

namespace mapprior {

void write_dataset_preview(const PreviewOptions& o) {
  if (o.split != "train" && o.split != "val")
    throw InputError("dataset preview: --split must be train or val, not '" + o.split + "'");
  if (o.count < 1 || o.columns < 1)
    throw InputError("dataset preview: --count and --columns must be at least 1");
  if (o.out.empty()) throw InputError("dataset preview: --out is required");
  WindowDataset ds(o.data / (o.split + ".mpw"));
  if (ds.classes() != kNumClasses)
    throw InputError(ds.path().string() + ": has " + std::to_string(ds.classes()) +
                     " classes, need " + std::to_string(kNumClasses));
  const int n = static_cast<int>(std::min<std::uint64_t>(ds.size(), static_cast<std::uint64_t>(o.count)));
  if (n == 0) throw InputError(ds.path().string() + ": holds no windows");

  std::vector<std::uint64_t> idx(ds.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(o.seed);
  std::shuffle(idx.begin(), idx.end(), rng);
  idx.resize(static_cast<std::size_t>(n));
  std::sort(idx.begin(), idx.end());

  const int w = ds.width(), h = ds.height(), gap = 4;
  const int cols = std::min(o.columns, n), rows = (n + cols - 1) / cols;
  RgbImage sheet;
  sheet.width = cols * w + (cols + 1) * gap;
  sheet.height = rows * h + (rows + 1) * gap;
  sheet.rgb.assign(static_cast<std::size_t>(sheet.width) * sheet.height * 3, 255);
  std::vector<std::uint8_t> bits(ds.values_per_window());
  for (int k = 0; k < n; ++k) {
    ds.unpack(idx[static_cast<std::size_t>(k)], bits.data());
    LayoutRaster r(w, h);
    for (std::size_t i = 0; i < bits.size(); ++i) r.data()[i] = bits[i] ? 255 : 0;
    RgbImage img = colorize(r);
    int ox = gap + (k % cols) * (w + gap), oy = gap + (k / cols) * (h + gap);
    for (int y = 0; y < h; ++y)
      std::copy_n(img.px(y, 0), static_cast<std::size_t>(w) * 3, sheet.px(oy + y, ox));
  }
  write_png(sheet, o.out);
  log::info() << "wrote a contact sheet of " << n << " " << o.split << " windows to "
              << o.out.string();
}

}  // namespace mapprior
