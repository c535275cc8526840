#pragma once
// Atomic writes: write to a temporary file beside the target, then rename over it.
// A failed or interrupted run leaves no half-written output.
//
//   AtomicFile out(dir / "map.tif");
//   write_geotiff(raster, out.temp_path());   // or std::ofstream(out.temp_path())
//   out.commit();                              // rename; the destructor removes the temp otherwise
#include <cstdint>
#include <filesystem>
#include <string>

namespace mapprior {

namespace fs = std::filesystem;

class AtomicFile {
 public:
  explicit AtomicFile(fs::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const fs::path& temp_path() const { return temp_; }
  const fs::path& target() const { return target_; }
  // fsyncs the temp file and renames it onto the target. Throws OutputError on failure.
  void commit();

 private:
  fs::path target_, temp_;
  bool committed_ = false;
};

// Writes a whole string atomically.
void write_file_atomic(const fs::path& target, const std::string& contents);
// Reads a whole file; throws InputError naming the path when it cannot.
std::string read_file(const fs::path& path);

// Creates the directory (and parents) if needed and checks it can be written.
// Throws OutputError with a message that names the directory.
void ensure_writable_dir(const fs::path& dir);
// Throws InputError when the path does not exist or is not a regular file.
void require_input_file(const fs::path& path, const std::string& what = "input file");
// The same path, made absolute and normalised, for comparisons that protect inputs.
bool same_file(const fs::path& a, const fs::path& b);

// Removes the temporaries (.NAME.tmp-PID-*, .mapprior-export-PID-*, .partial-PID) that a process
// killed with SIGKILL left in dir, when that PID no longer runs; returns how many.
int remove_stale_temporaries(const fs::path& dir);

// Throws InputError naming the path when the file is larger than max_bytes, before a reader
// loads it whole (a 10 GB net would otherwise exhaust memory).
void require_input_size(const fs::path& path, std::uint64_t max_bytes,
                        const std::string& what = "input file");
// Bytes free to this user on the file system of dir (or its nearest existing parent).
// MAPPRIOR_FREE_BYTES, when set, replaces the measured value (for tests of the check).
std::uint64_t free_bytes(const fs::path& dir);
// Throws OutputError naming the directory and "no space" when fewer than `need` bytes are free.
void require_free_space(const fs::path& dir, std::uint64_t need, const std::string& what);
// "; no space left on device" when the file system of dir is (nearly) full, else "": for the
// messages of writers whose libraries report only "write failed".
std::string disk_full_hint(const fs::path& dir);
// "12.3 MB": a byte count for messages.
std::string human_bytes(std::uint64_t bytes);

}  // namespace mapprior
