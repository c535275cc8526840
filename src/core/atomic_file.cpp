#include "mapprior/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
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
  temp_ = dir / ("." + target_.filename().string() + ".tmp-" + random_suffix());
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
    ::fsync(fd);
    ::close(fd);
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
    if (!out)
      throw OutputError(target.string() + ": write failed (" + std::strerror(errno) +
                        "); is the disk full?");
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

}  // namespace mapprior
