#include "mapprior/core/interrupt.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdlib>

namespace mapprior {

namespace {
std::atomic<int> g_signals{0};
struct sigaction g_old_int, g_old_term;
int g_depth = 0;

extern "C" void on_signal(int) {
  if (g_signals.fetch_add(1) >= 1) {
    const char msg[] = "\ninterrupted twice: exiting now\n";
    (void)!::write(2, msg, sizeof msg - 1);
    std::_Exit(130);
  }
  const char msg[] = "\ninterrupt received: finishing the current step and saving...\n";
  (void)!::write(2, msg, sizeof msg - 1);
}
}  // namespace

bool interrupted() { return g_signals.load() > 0; }
void clear_interrupt() { g_signals = 0; }
void request_interrupt() { g_signals = 1; }

InterruptGuard::InterruptGuard() {
  if (g_depth++ > 0) return;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

InterruptGuard::~InterruptGuard() {
  if (--g_depth > 0) return;
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

}  // namespace mapprior
