#pragma once
// The training-window file: bit-packed binary windows, memory-mapped for reading.
// Needs no OpenCV or GDAL, so the trainer builds with LibTorch alone.
//
//   WindowDatasetWriter w(dir / "train.mpw", kNumClasses, 192, 192);
//   w.append(bytes /* C*H*W values, nonzero = on */, {source, flip, angle, cx, cy});
//   w.close();                                      // atomic: the file appears only now
//   WindowDataset ds(dir / "train.mpw");
//   std::vector<float> x(ds.values_per_window()); ds.unpack(7, x.data());   // 0.0 / 1.0
//
// Layout (little-endian): a 64-byte header {magic "MPWIN001", u32 version, u32 classes,
// u32 height, u32 width, u64 count, u64 data_offset, u64 records_offset, u64 window_bytes},
// zero padding to data_offset (4096), count windows of window_bytes each (plane-major bits,
// LSB first, each plane H*W bits row-major), then count 16-byte WindowRecords.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace mapprior {

namespace fs = std::filesystem;

struct WindowRecord {
  std::uint16_t source = 0;  // index into the manifest's sources
  std::uint8_t flip = 0;     // 0..7: dihedral transform applied after rotation
  std::uint8_t reserved = 0;
  float angle_deg = 0;       // rotation of the window about its centre
  float center_x = 0;        // metres, in the source's local frame
  float center_y = 0;
};
static_assert(sizeof(WindowRecord) == 16, "WindowRecord must be 16 bytes");

class WindowDatasetWriter {
 public:
  WindowDatasetWriter(fs::path path, int classes, int height, int width);
  ~WindowDatasetWriter();
  WindowDatasetWriter(const WindowDatasetWriter&) = delete;
  WindowDatasetWriter& operator=(const WindowDatasetWriter&) = delete;

  // values: classes*height*width bytes, plane-major; nonzero means the class is present.
  void append(const std::uint8_t* values, const WindowRecord& record);
  std::uint64_t count() const { return count_; }
  // Writes the records and header and moves the file into place. Without close() nothing appears.
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::uint64_t count_ = 0;
};

class WindowDataset {
 public:
  // Throws InputError naming the file when it is missing, truncated or not a window file.
  explicit WindowDataset(const fs::path& path);
  ~WindowDataset();
  WindowDataset(WindowDataset&&) noexcept;
  WindowDataset(const WindowDataset&) = delete;
  WindowDataset& operator=(const WindowDataset&) = delete;

  std::uint64_t size() const { return count_; }
  int classes() const { return classes_; }
  int height() const { return height_; }
  int width() const { return width_; }
  std::size_t values_per_window() const {
    return static_cast<std::size_t>(classes_) * height_ * width_;
  }
  const fs::path& path() const { return path_; }

  void unpack(std::uint64_t index, std::uint8_t* out) const;  // 0 / 1
  void unpack(std::uint64_t index, float* out) const;         // 0.0 / 1.0
  const WindowRecord& record(std::uint64_t index) const;
  // Throws InputError naming the file unless it holds at least one window of classes x size x
  // size: "<file>: windows are C x H x W but <who> needs ...; <fix>".
  void require(int classes, int size, const std::string& who, const std::string& fix) const;

 private:
  const std::uint8_t* window_bits(std::uint64_t index) const;

  fs::path path_;
  int fd_ = -1;
  const std::uint8_t* map_ = nullptr;
  std::size_t map_size_ = 0;
  int classes_ = 0, height_ = 0, width_ = 0;
  std::uint64_t count_ = 0, data_offset_ = 0, records_offset_ = 0, window_bytes_ = 0;
};

}  // namespace mapprior
