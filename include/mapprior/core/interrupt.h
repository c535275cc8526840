#pragma once
// Cooperative Ctrl-C: the first SIGINT/SIGTERM sets a flag that long loops poll, so they can save
// and exit cleanly; a second one ends the process at once.
//
//   InterruptGuard guard;                 // installs the handlers for this scope
//   while (!interrupted()) { step(); }
namespace mapprior {

bool interrupted();
void clear_interrupt();
// For tests: behave as if a signal arrived.
void request_interrupt();

class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
};

}  // namespace mapprior
