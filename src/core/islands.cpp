#include "mapprior/core/islands.h"

#include <vector>

namespace mapprior {

BinaryMask remove_islands(BinaryMask& mask, std::size_t max_area, std::vector<int>* firsts) {
  const int W = mask.width, H = mask.height;
  BinaryMask removed(W, H);
  if (firsts) firsts->clear();
  std::vector<std::uint8_t> seen(mask.data.size(), 0);
  std::vector<int> stack, component;
  for (int start = 0; start < W * H; ++start) {
    if (!mask.data[start] || seen[start]) continue;
    // Flood fill the component, up to max_area pixels (a larger one is kept whatever it touches,
    // so the rest of it is only marked seen).
    bool border = false;
    component.clear();
    stack.assign(1, start);
    seen[start] = 1;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      component.push_back(i);
      const int r = i / W, c = i % W;
      if (r == 0 || c == 0 || r == H - 1 || c == W - 1) border = true;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if (rr < 0 || cc < 0 || rr >= H || cc >= W) continue;
          const int j = rr * W + cc;
          if (mask.data[j] && !seen[j]) {
            seen[j] = 1;
            stack.push_back(j);
          }
        }
    }
    if (border || component.size() >= max_area) continue;
    if (firsts) firsts->push_back(start);  // rows above and this row's left were all seen
    for (int i : component) {
      mask.data[i] = 0;
      removed.data[i] = 1;
    }
  }
  return removed;
}

}  // namespace mapprior
