#include "mapprior/core/progress.h"

#include <unistd.h>

#include <cstdio>

#include "mapprior/core/log.h"

namespace mapprior {

Progress::Progress(std::string label, std::uint64_t total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total) {
  start_ = last_draw_ = std::chrono::steady_clock::now();
  tty_ = isatty(fileno(stderr)) != 0;
  enabled_ = log::enabled(log::Level::kInfo);
}

Progress::~Progress() {
  if (!finished_) finish();
}

void Progress::tick(std::uint64_t n) { set(done_ + n); }

void Progress::set(std::uint64_t done) {
  done_ = done;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_draw_).count();
  // Terminals redraw 5 times a second; logs get a line every 10 s.
  if (since >= (tty_ ? 0.2 : 10.0)) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::resume_at(std::uint64_t done) {
  base_ = done;
  set(done);
}

void Progress::set_status(const std::string& status) { status_ = status; }

double Progress::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  draw(true);
}

void Progress::draw(bool final) {
  if (!enabled_) return;
  double t = elapsed_seconds();
  double rate = t > 0 ? static_cast<double>(done_ - std::min(base_, done_)) / t : 0.0;
  char buf[512];
  if (total_ > 0) {
    double frac = static_cast<double>(done_) / static_cast<double>(total_);
    if (frac > 1) frac = 1;
    double eta = rate > 0 ? static_cast<double>(total_ - std::min(done_, total_)) / rate : 0.0;
    if (tty_) {
      const int width = 30;
      int filled = static_cast<int>(frac * width);
      std::string bar(static_cast<size_t>(filled), '#');
      bar.resize(width, '.');
      std::snprintf(buf, sizeof buf, "\r%s [%s] %3.0f%% %llu/%llu %s %.1f %s/s ETA %.0fs %s\033[K",
                    label_.c_str(), bar.c_str(), frac * 100, (unsigned long long)done_,
                    (unsigned long long)total_, "", rate, unit_.c_str(), final ? 0.0 : eta,
                    status_.c_str());
    } else {
      std::snprintf(buf, sizeof buf, "%s: %3.0f%% %llu/%llu %s, %.1f %s/s, ETA %.0fs %s\n",
                    label_.c_str(), frac * 100, (unsigned long long)done_,
                    (unsigned long long)total_, unit_.c_str(), rate, unit_.c_str(),
                    final ? 0.0 : eta, status_.c_str());
    }
  } else {
    std::snprintf(buf, sizeof buf, tty_ ? "\r%s: %llu %s, %.1f %s/s %s\033[K" : "%s: %llu %s, %.1f %s/s %s\n",
                  label_.c_str(), (unsigned long long)done_, unit_.c_str(), rate, unit_.c_str(),
                  status_.c_str());
  }
  std::fputs(buf, stderr);
  if (final && tty_) std::fputs("\n", stderr);
  std::fflush(stderr);
}

}  // namespace mapprior
