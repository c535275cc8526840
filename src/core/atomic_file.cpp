#include "mapprior/core/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "mapprior/core/error.h"

namespace mapprior {

namespace {
// The process umask, read once (umask() can only be read by setting it).
mode_t process_umask() {
  static const mode_t mask = [] {
    mode_t m = ::umask(022);
    ::umask(m);
    return m;
  }();
  return mask;
}

std::string random_suffix() {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  std::ostringstream s;
  s << std::hex << rng();
  return s.str();
}
}  // namespace

AtomicFile::AtomicFile(fs::path target) : target_(std::move(target)) {
  fs::path dir = target_.parent_path();
  if (dir.empty()) dir = ".";
  // The writer's pid in the name lets a later run remove what a killed one left
  // (remove_stale_temporaries).
  temp_ = dir / ("." + target_.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                 random_suffix());
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

void AtomicFile::commit() {
  if (committed_) return;
  if (!fs::exists(temp_))
    throw OutputError(target_.string() + ": nothing was written to the temporary file " +
                      temp_.string());
  int fd = ::open(temp_.c_str(), O_RDONLY);
  if (fd >= 0) {
    // Some writers (giflib, mkstemp) create 0600 files; finished outputs get the usual mode.
    ::fchmod(fd, 0666 & ~process_umask());
    // Delayed allocation can report a full disk (or an I/O error) only here.
    const int synced = ::fsync(fd);
    const int err = errno;
    ::close(fd);
    if (synced != 0 && err != EINVAL && err != EROFS)
      throw OutputError(target_.string() + ": writing the file failed (" + std::strerror(err) +
                        ")" + (err == ENOSPC ? "; free some space or choose another --out" : ""));
  }
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec)
    throw OutputError(target_.string() + ": cannot move the finished file into place (" +
                      ec.message() + ")");
  committed_ = true;
}

void write_file_atomic(const fs::path& target, const std::string& contents) {
  AtomicFile f(target);
  {
    std::ofstream out(f.temp_path(), std::ios::binary);
    if (!out)
      throw OutputError(target.string() + ": cannot create file (" + std::strerror(errno) + ")");
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (out) out.close();
    if (!out)
      throw OutputError(target.string() + ": write failed (" + std::strerror(errno) + ")" +
                        disk_full_hint(target.parent_path()));
  }
  f.commit();
}

std::string read_file(const fs::path& path) {
  require_input_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void ensure_writable_dir(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw OutputError(dir.string() + ": exists and is not a directory; choose another --out");
  fs::create_directories(dir, ec);
  if (ec)
    throw OutputError(dir.string() + ": cannot create output directory (" + ec.message() +
                      "); choose a writable --out");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw OutputError(dir.string() + ": output directory is not writable (" +
                      std::strerror(errno) + "); choose a writable --out");
}

void require_input_file(const fs::path& path, const std::string& what) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw InputError(path.string() + ": " + what + " does not exist; check the path");
  if (!fs::is_regular_file(path, ec))
    throw InputError(path.string() + ": " + what + " is not a regular file");
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

int remove_stale_temporaries(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return 0;
  int removed = 0;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    std::size_t at = std::string::npos;
    for (const char* marker : {".tmp-", ".mapprior-export-", ".partial-"}) {
      const std::size_t p = name.find(marker);
      if (name.empty() || name[0] != '.' || p == std::string::npos) continue;
      at = p + std::strlen(marker);
      break;
    }
    if (at == std::string::npos) continue;
    char* end = nullptr;
    const long pid = std::strtol(name.c_str() + at, &end, 10);
    if (end == name.c_str() + at || pid <= 0 || (*end != '-' && *end != 0)) continue;
    if (pid == ::getpid() || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    if (fs::remove_all(e.path(), ec) > 0 && !ec) ++removed;
  }
  return removed;
}

void require_input_size(const fs::path& path, std::uint64_t max_bytes, const std::string& what) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) return;  // the reader reports a missing or unreadable file in its own words
  if (size > max_bytes)
    throw InputError(path.string() + ": " + what + " is " + human_bytes(size) +
                     ", more than the limit of " + human_bytes(max_bytes) +
                     "; crop or split it into smaller pieces");
}

namespace {
std::uint64_t measured_free_bytes(const fs::path& dir) {
  fs::path p = dir.empty() ? fs::path(".") : dir;
  std::error_code ec;
  while (!fs::exists(p, ec) && p.has_parent_path() && p.parent_path() != p) p = p.parent_path();
  struct statvfs s {};
  if (::statvfs(p.c_str(), &s) != 0) return UINT64_MAX;  // unknown: do not block the run
  return static_cast<std::uint64_t>(s.f_bavail) * s.f_frsize;
}
}  // namespace

std::uint64_t free_bytes(const fs::path& dir) {
  if (const char* o = std::getenv("MAPPRIOR_FREE_BYTES")) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(o, &end, 10);
    if (end != o && *end == 0) return v;
  }
  return measured_free_bytes(dir);
}

void require_free_space(const fs::path& dir, std::uint64_t need, const std::string& what) {
  const std::uint64_t have = free_bytes(dir);
  if (have < need)
    throw OutputError(dir.string() + ": no space for " + what + ": it needs about " +
                      human_bytes(need) + " but only " + human_bytes(have) +
                      " are free; free some space or choose another --out");
}

std::string disk_full_hint(const fs::path& dir) {
  // Below 64 KiB nothing of ours fits; the write that just failed most likely ran out of space.
  const std::uint64_t have = measured_free_bytes(dir);
  if (have < (64u << 10))
    return "; no space left on device (" + human_bytes(have) +
           " free): free some space or "
           "choose another --out";
  return "";
}

std::string human_bytes(std::uint64_t bytes) {
  const char* unit[] = {"bytes", "KB", "MB", "GB", "TB", "PB", "EB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1000 && u < 6) {
    v /= 1000;
    ++u;
  }
  char buf[32];
  if (u == 0)
    std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(bytes));
  else
    std::snprintf(buf, sizeof buf, "%.1f %s", v, unit[u]);
  return buf;
}

}  // namespace mapprior
