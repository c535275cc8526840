#pragma once
// A command that creates its --out directory and then fails (bad input, Ctrl-C) leaves no empty
// directory behind.
//
//   RemoveIfEmpty cleanup(out);   // before the directory is created
//   ensure_writable_dir(out);  ...  write outputs ...
//   cleanup.armed = false;        // success: keep it
#include <filesystem>
#include <system_error>
#include <utility>

namespace mapprior {

struct RemoveIfEmpty {
  // Armed only when `dir` does not exist yet: a directory the user had is never removed.
  explicit RemoveIfEmpty(std::filesystem::path d)
      : dir(std::move(d)), armed(!std::filesystem::exists(dir)) {}
  RemoveIfEmpty(const RemoveIfEmpty&) = delete;
  RemoveIfEmpty& operator=(const RemoveIfEmpty&) = delete;
  ~RemoveIfEmpty() {
    std::error_code ec;
    if (armed) std::filesystem::remove(dir, ec);  // only succeeds when empty
  }
  std::filesystem::path dir;
  bool armed;
};

}  // namespace mapprior
