#pragma once
// One logger for the whole project. Diagnostics and progress go to stderr; results to stdout.
//
//   log::set_level(log::Level::kDebug);   // -v
//   log::info() << "rasterized " << n << " lanes in " << secs << " s";
//   log::warn() << path << ": no sidewalks found";
#include <sstream>
#include <string>

namespace mapprior::log {

enum class Level { kDebug = 0, kInfo = 1, kWarn = 2, kError = 3, kQuiet = 4 };

void set_level(Level level);
Level level();
bool enabled(Level level);

// Writes one line to stderr when it is destroyed, if its level is enabled.
class Line {
 public:
  explicit Line(Level level) : level_(level), on_(enabled(level)) {}
  Line(Line&& other) noexcept;
  Line(const Line&) = delete;
  ~Line();
  template <typename T>
  Line& operator<<(const T& v) {
    if (on_) stream_ << v;
    return *this;
  }

 private:
  Level level_;
  bool on_;
  std::ostringstream stream_;
};

inline Line debug() { return Line(Level::kDebug); }
inline Line info() { return Line(Level::kInfo); }
inline Line warn() { return Line(Level::kWarn); }
inline Line error() { return Line(Level::kError); }

}  // namespace mapprior::log
