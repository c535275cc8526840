#pragma once
// Atomic writes: write to a temporary file beside the target, then rename over it.
// A failed or interrupted run leaves no half-written output.
//
//   AtomicFile out(dir / "map.tif");
//   write_geotiff(raster, out.temp_path());   // or std::ofstream(out.temp_path())
//   out.commit();                              // rename; the destructor removes the temp otherwise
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

}  // namespace mapprior
