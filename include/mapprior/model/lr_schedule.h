#pragma once
// The learning rate of a training step, shared by the prior's and the samplers' trainers:
// constant, or cosine from lr down to lr * min_ratio at the run's last step. It is a function of
// the global step alone, so a resumed run continues the schedule when given the same options.
//
//   LrSchedule s{"cosine", 4e-4, 0.05, 6000};  s.check();
//   s.apply(adam, step);   // every param group's lr = s.at(step)
#include <string>

#include <torch/torch.h>

namespace mapprior {

struct LrSchedule {
  std::string kind = "constant";  // constant | cosine
  double lr = 3e-4;               // the rate at step 0 (and always, when constant)
  double min_ratio = 0.05;        // cosine: the rate at `steps` is lr * min_ratio
  long steps = 0;                 // cosine: the run's last global step (--steps; required)

  // InputError naming the option (--lr-schedule, --lr-min-ratio, --steps) and the fix.
  void check() const;
  double at(long step) const;
  void apply(torch::optim::Adam& adam, long step) const;
};

}  // namespace mapprior
