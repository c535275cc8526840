#pragma once
// Progress for long work: a bar with rate and ETA on a terminal, plain lines otherwise.
//
//   Progress bar("rasterizing", lanes.size(), "lanes");
//   for (...) { ...; bar.tick(); }
//   bar.finish();
#include <chrono>
#include <cstdint>
#include <string>

namespace mapprior {

class Progress {
 public:
  // total = 0 means unknown: shows a count and rate only.
  Progress(std::string label, std::uint64_t total, std::string unit = "it");
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void tick(std::uint64_t n = 1);
  void set(std::uint64_t done);
  // Starts the count at `done` (a resumed run's step): the rate and ETA count only what is done
  // from here on.
  void resume_at(std::uint64_t done);
  // Extra text shown after the bar, for example "loss 0.123".
  void set_status(const std::string& status);
  void finish();

  double elapsed_seconds() const;

 private:
  void draw(bool final);

  std::string label_, unit_, status_;
  std::uint64_t total_ = 0, done_ = 0, base_ = 0;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool tty_ = false, finished_ = false, enabled_ = true;
};

}  // namespace mapprior
