#include "mapprior/data/netconvert.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

#include "mapprior/core/error.h"
#include "mapprior/core/log.h"

extern char** environ;

namespace mapprior {

namespace {

constexpr const char* kDefaultSumoHome = "/usr/share/sumo";

fs::path make_temp_dir() {
  std::random_device rd;
  for (int attempt = 0; attempt < 16; ++attempt) {
    fs::path dir = fs::temp_directory_path() /
                   ("mapprior-netconvert-" + std::to_string(rd()) + std::to_string(rd()));
    std::error_code ec;
    if (fs::create_directory(dir, ec)) return dir;
  }
  throw OutputError(fs::temp_directory_path().string() +
                    ": cannot create a temporary directory for netconvert; set TMPDIR to a "
                    "writable directory");
}

bool executable(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

std::string last_lines(const fs::path& log_path, int n) {
  std::ifstream in(log_path);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) lines.push_back(line);
  std::string out;
  for (std::size_t i = lines.size() > static_cast<std::size_t>(n) ? lines.size() - n : 0;
       i < lines.size(); ++i)
    out += "\n  " + lines[i];
  return out;
}

// Runs netconvert with args in the result's directory; output goes to netconvert.log there.
NetconvertResult run_netconvert(const fs::path& input, std::vector<std::string> args) {
  fs::path exe = find_netconvert();
  if (exe.empty())
    throw InputError(input.string() +
                     ": converting it needs SUMO's netconvert, which is not installed; install "
                     "the Debian package `sumo` (apt-get install sumo sumo-tools)");
  std::error_code ec;
  if (!fs::is_regular_file(input, ec))
    throw InputError(input.string() + ": no such file");
  NetconvertResult result(make_temp_dir());
  result.net_path = result.dir / "net.net.xml";
  fs::path log_path = result.dir / "netconvert.log";

  args.insert(args.begin(), exe.string());
  args.push_back("-o");
  args.push_back(result.net_path.string());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  // Environment: inherit, with SUMO_HOME defaulting to the Debian location.
  std::vector<std::string> env_store;
  for (char** e = environ; *e; ++e) env_store.emplace_back(*e);
  if (!std::getenv("SUMO_HOME")) env_store.push_back(std::string("SUMO_HOME=") + kDefaultSumoHome);
  std::vector<char*> envp;
  for (auto& e : env_store) envp.push_back(e.data());
  envp.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid = 0;
  std::string cmdline;
  for (std::size_t i = 0; i + 1 < argv.size(); ++i) cmdline += (i ? " " : "") + args[i];
  log::debug() << "running " << cmdline;
  int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0)
    throw InputError(input.string() + ": cannot start " + exe.string() + " (" +
                     std::strerror(rc) + ")");
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 && fs::is_regular_file(result.net_path);
  if (!ok)
    throw InputError(input.string() + ": netconvert failed (" +
                     (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                        : std::string("killed")) +
                     "); its last messages:" + last_lines(log_path, 5));
  return result;
}

}  // namespace

NetconvertResult::NetconvertResult(fs::path d) : dir(std::move(d)) {}

NetconvertResult::NetconvertResult(NetconvertResult&& other) noexcept
    : dir(std::move(other.dir)), net_path(std::move(other.net_path)) {
  other.dir.clear();
  other.net_path.clear();
}

NetconvertResult& NetconvertResult::operator=(NetconvertResult&& other) noexcept {
  if (this != &other) {
    if (!dir.empty()) {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
    dir = std::move(other.dir);
    net_path = std::move(other.net_path);
    other.dir.clear();
    other.net_path.clear();
  }
  return *this;
}

NetconvertResult::~NetconvertResult() {
  if (dir.empty()) return;
  std::error_code ec;
  fs::remove_all(dir, ec);
}

fs::path find_netconvert() {
  if (const char* home = std::getenv("SUMO_HOME")) {
    fs::path p = fs::path(home) / "bin" / "netconvert";
    if (executable(p)) return p;
  }
  const char* path = std::getenv("PATH");
  if (!path) return {};
  std::stringstream ss(path);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    fs::path p = fs::path(dir) / "netconvert";
    if (executable(p)) return p;
  }
  return {};
}

NetconvertResult netconvert_osm(const fs::path& osm_file) {
  return run_netconvert(osm_file, {"--osm-files", fs::absolute(osm_file).string(),
                                   "--sidewalks.guess", "--crossings.guess"});
}

NetconvertResult netconvert_rebuild_sidewalks(const fs::path& net_file) {
  return run_netconvert(net_file, {"-s", fs::absolute(net_file).string(), "--sidewalks.guess",
                                   "--crossings.guess"});
}

}  // namespace mapprior
