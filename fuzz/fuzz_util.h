#pragma once
// Shared by the fuzz targets: the parsers take paths, so each input is written to a file first.
//
//   extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
//     static const FuzzFile file(".net.xml");
//     file.write(data, size);
//     return fuzz_expect_errors([&] { parse_sumo_net(file.path()); });
//   }
//
// Expected errors are the project's (mapprior::Error and its kinds): a parser must turn any bad
// input into one of them. Anything else escapes and libFuzzer reports it as a crash.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"

namespace mapprior_fuzz {

namespace fs = std::filesystem;

// One file per process, in /dev/shm when there is one (no disk writes per execution), with the
// suffix the parser dispatches on. Removed at exit.
class FuzzFile {
 public:
  explicit FuzzFile(const std::string& suffix) {
    std::error_code ec;
    fs::path dir = fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
    path_ = dir / ("mapprior-fuzz-" + std::to_string(::getpid()) + suffix);
  }
  ~FuzzFile() {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  void write(const std::uint8_t* data, std::size_t size) const {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f) std::abort();  // the harness itself is broken
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// Quiet: parsers warn about odd input on every execution otherwise.
inline void fuzz_quiet_logs() {
  static const bool once = [] {
    mapprior::log::set_level(mapprior::log::Level::kError);
    return true;
  }();
  (void)once;
}

template <typename F>
int fuzz_expect_errors(F&& f) {
  fuzz_quiet_logs();
  try {
    f();
  } catch (const mapprior::Error&) {
    // an expected, explained rejection
  }
  return 0;
}

}  // namespace mapprior_fuzz
