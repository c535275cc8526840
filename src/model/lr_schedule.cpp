#include "mapprior/model/lr_schedule.h"

#include <algorithm>
#include <cmath>

#include "mapprior/core/error.h"

namespace mapprior {

void LrSchedule::check() const {
  if (kind != "constant" && kind != "cosine")
    throw InputError("--lr-schedule must be constant or cosine, not '" + kind + "'");
  if (kind == "cosine" && steps <= 0)
    throw InputError("--lr-schedule cosine decays to --steps; give --steps");
  if (!(min_ratio >= 0 && min_ratio <= 1)) throw InputError("--lr-min-ratio must be in [0, 1]");
}

double LrSchedule::at(long step) const {
  if (kind != "cosine") return lr;
  const double f = std::clamp(static_cast<double>(step) / static_cast<double>(steps), 0.0, 1.0);
  const double lo = lr * min_ratio;
  return lo + 0.5 * (lr - lo) * (1 + std::cos(3.14159265358979323846 * f));
}

void LrSchedule::apply(torch::optim::Adam& adam, long step) const {
  const double r = at(step);
  for (auto& g : adam.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(r);
}

}  // namespace mapprior
