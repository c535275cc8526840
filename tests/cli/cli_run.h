#pragma once
// Runs the built mapprior CLI for end-to-end tests: exit code, stdout and stderr.
//
//   mapprior_test::TempDir tmp;
//   CliRun r = run_cli("render in.net.xml --out " + (tmp / "o").string(), tmp);
//   EXPECT_EQ(r.code, 0) << r.err;
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "mapprior_test/test_paths.h"

namespace mapprior_test {

struct CliRun {
  int code;         // exit status, -1 when killed by a signal
  std::string out;  // stdout
  std::string err;  // stderr
};

// The same, with stdout and stderr captured in dir/stdout and dir/stderr.
inline CliRun run_cli_in(const std::string& args, const std::filesystem::path& dir) {
  std::string cmd = cli() + " " + args + " > " + (dir / "stdout").string() + " 2> " +
                    (dir / "stderr").string() + " < /dev/null";
  int st = std::system(cmd.c_str());
  std::ifstream o(dir / "stdout"), e(dir / "stderr");
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, std::string(std::istreambuf_iterator<char>(o), {}),
          std::string(std::istreambuf_iterator<char>(e), {})};
}

inline CliRun run_cli(const std::string& args, const TempDir& tmp) {
  return run_cli_in(args, tmp.path);
}

// Entries in a directory (0 when it does not exist).
inline int count_entries(const std::filesystem::path& dir) {
  if (!std::filesystem::exists(dir)) return 0;
  int n = 0;
  for (auto it = std::filesystem::directory_iterator(dir); it != std::filesystem::directory_iterator();
       ++it)
    ++n;
  return n;
}

}  // namespace mapprior_test
