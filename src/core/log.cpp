#include "mapprior/core/log.h"

#include <atomic>
#include <iostream>
#include <mutex>

namespace mapprior::log {

namespace {
std::atomic<int> g_level{static_cast<int>(Level::kInfo)};
std::mutex g_mutex;
const char* prefix(Level l) {
  switch (l) {
    case Level::kDebug: return "debug: ";
    case Level::kWarn: return "warning: ";
    case Level::kError: return "error: ";
    default: return "";
  }
}
}  // namespace

void set_level(Level l) { g_level = static_cast<int>(l); }
Level level() { return static_cast<Level>(g_level.load()); }
bool enabled(Level l) {
  // Errors are shown even with --quiet.
  if (l == Level::kError) return true;
  return static_cast<int>(l) >= g_level.load();
}

Line::Line(Line&& other) noexcept
    : level_(other.level_), on_(other.on_), stream_(std::move(other.stream_)) {
  other.on_ = false;
}

Line::~Line() {
  if (!on_) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  std::cerr << prefix(level_) << stream_.str() << std::endl;
}

}  // namespace mapprior::log
