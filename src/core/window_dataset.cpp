#include "mapprior/core/window_dataset.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"

namespace mapprior {

namespace {
constexpr char kMagic[8] = {'M', 'P', 'W', 'I', 'N', '0', '0', '1'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint64_t kDataOffset = 4096;

#pragma pack(push, 1)
struct Header {
  char magic[8];
  std::uint32_t version, classes, height, width;
  std::uint64_t count, data_offset, records_offset, window_bytes;
  std::uint8_t pad[8];
};
#pragma pack(pop)
static_assert(sizeof(Header) == 64, "header must be 64 bytes");

std::uint64_t bytes_for(int classes, int h, int w) {
  return (static_cast<std::uint64_t>(classes) * h * w + 7) / 8;
}
}  // namespace

struct WindowDatasetWriter::Impl {
  AtomicFile file;
  std::FILE* fp = nullptr;
  int classes, height, width;
  std::uint64_t window_bytes;
  std::vector<WindowRecord> records;
  std::vector<std::uint8_t> packed;
  Impl(fs::path p, int c, int h, int w)
      : file(std::move(p)), classes(c), height(h), width(w), window_bytes(bytes_for(c, h, w)) {}
  void check(bool ok) {
    if (!ok)
      throw OutputError(file.target().string() + ": write failed (" + std::strerror(errno) +
                        "); is the disk full?");
  }
};

WindowDatasetWriter::WindowDatasetWriter(fs::path path, int classes, int height, int width)
    : impl_(std::make_unique<Impl>(std::move(path), classes, height, width)) {
  if (classes <= 0 || height <= 0 || width <= 0)
    throw std::invalid_argument("WindowDatasetWriter: sizes must be positive");
  impl_->fp = std::fopen(impl_->file.temp_path().c_str(), "wb");
  if (!impl_->fp)
    throw OutputError(impl_->file.target().string() + ": cannot create (" +
                      std::strerror(errno) + ")");
  std::vector<std::uint8_t> zeros(kDataOffset, 0);
  impl_->check(std::fwrite(zeros.data(), 1, zeros.size(), impl_->fp) == zeros.size());
  impl_->packed.resize(impl_->window_bytes);
}

WindowDatasetWriter::~WindowDatasetWriter() {
  if (impl_ && impl_->fp) std::fclose(impl_->fp);
}

void WindowDatasetWriter::append(const std::uint8_t* values, const WindowRecord& record) {
  if (!impl_->fp) throw std::logic_error("WindowDatasetWriter: append after close");
  std::fill(impl_->packed.begin(), impl_->packed.end(), 0);
  const std::size_t n = static_cast<std::size_t>(impl_->classes) * impl_->height * impl_->width;
  for (std::size_t i = 0; i < n; ++i)
    if (values[i]) impl_->packed[i >> 3] |= static_cast<std::uint8_t>(1u << (i & 7));
  impl_->check(std::fwrite(impl_->packed.data(), 1, impl_->packed.size(), impl_->fp) ==
               impl_->packed.size());
  impl_->records.push_back(record);
  ++count_;
}

void WindowDatasetWriter::close() {
  if (!impl_->fp) return;
  Impl& m = *impl_;
  std::size_t nrec = m.records.size() * sizeof(WindowRecord);
  if (nrec) m.check(std::fwrite(m.records.data(), 1, nrec, m.fp) == nrec);
  Header h{};
  std::memcpy(h.magic, kMagic, 8);
  h.version = kVersion;
  h.classes = static_cast<std::uint32_t>(m.classes);
  h.height = static_cast<std::uint32_t>(m.height);
  h.width = static_cast<std::uint32_t>(m.width);
  h.count = count_;
  h.data_offset = kDataOffset;
  h.records_offset = kDataOffset + count_ * m.window_bytes;
  h.window_bytes = m.window_bytes;
  m.check(std::fseek(m.fp, 0, SEEK_SET) == 0);
  m.check(std::fwrite(&h, 1, sizeof h, m.fp) == sizeof h);
  m.check(std::fflush(m.fp) == 0);
  int rc = std::fclose(m.fp);
  m.fp = nullptr;
  m.check(rc == 0);
  m.file.commit();
}

WindowDataset::WindowDataset(const fs::path& path) : path_(path) {
  require_input_file(path, "window file");
  fd_ = ::open(path.c_str(), O_RDONLY);
  if (fd_ < 0) throw InputError(path.string() + ": cannot open (" + std::strerror(errno) + ")");
  struct stat st {};
  ::fstat(fd_, &st);
  map_size_ = static_cast<std::size_t>(st.st_size);
  auto fail = [&](const std::string& why) {
    if (map_) ::munmap(const_cast<std::uint8_t*>(map_), map_size_);
    ::close(fd_);
    map_ = nullptr;
    fd_ = -1;
    throw InputError(path.string() + ": " + why +
                     "; rebuild it with `mapprior dataset build`");
  };
  if (map_size_ < sizeof(Header)) fail("too small to be a window file");
  void* m = ::mmap(nullptr, map_size_, PROT_READ, MAP_SHARED, fd_, 0);
  if (m == MAP_FAILED) fail(std::string("cannot map (") + std::strerror(errno) + ")");
  map_ = static_cast<const std::uint8_t*>(m);
  Header h;
  std::memcpy(&h, map_, sizeof h);
  if (std::memcmp(h.magic, kMagic, 8) != 0) fail("not a mapprior window file (bad magic)");
  if (h.version != kVersion) fail("unsupported window file version " + std::to_string(h.version));
  if (h.classes == 0 || h.classes > 64 || h.height == 0 || h.width == 0 || h.height > 8192 ||
      h.width > 8192)
    fail("implausible window size in header");
  if (h.window_bytes != bytes_for(static_cast<int>(h.classes), static_cast<int>(h.height),
                                  static_cast<int>(h.width)))
    fail("window size does not match its dimensions");
  // Bounded before adding: offsets whose sums wrap around 2^64 would otherwise pass and put the
  // windows outside the mapping.
  if (h.data_offset < sizeof(Header) || h.data_offset > map_size_ ||
      h.count > (map_size_ - h.data_offset) / h.window_bytes ||
      h.records_offset != h.data_offset + h.count * h.window_bytes ||
      h.records_offset + h.count * sizeof(WindowRecord) != map_size_)
    fail("truncated or inconsistent (file size does not match its header)");
  classes_ = static_cast<int>(h.classes);
  height_ = static_cast<int>(h.height);
  width_ = static_cast<int>(h.width);
  count_ = h.count;
  data_offset_ = h.data_offset;
  records_offset_ = h.records_offset;
  window_bytes_ = h.window_bytes;
}

WindowDataset::WindowDataset(WindowDataset&& o) noexcept
    : path_(std::move(o.path_)),
      fd_(o.fd_),
      map_(o.map_),
      map_size_(o.map_size_),
      classes_(o.classes_),
      height_(o.height_),
      width_(o.width_),
      count_(o.count_),
      data_offset_(o.data_offset_),
      records_offset_(o.records_offset_),
      window_bytes_(o.window_bytes_) {
  o.fd_ = -1;
  o.map_ = nullptr;
}

WindowDataset::~WindowDataset() {
  if (map_) ::munmap(const_cast<std::uint8_t*>(map_), map_size_);
  if (fd_ >= 0) ::close(fd_);
}

const std::uint8_t* WindowDataset::window_bits(std::uint64_t index) const {
  if (index >= count_)
    throw std::out_of_range(path_.string() + ": window " + std::to_string(index) +
                            " out of range (" + std::to_string(count_) + " windows)");
  return map_ + data_offset_ + index * window_bytes_;
}

void WindowDataset::unpack(std::uint64_t index, std::uint8_t* out) const {
  const std::uint8_t* bits = window_bits(index);
  const std::size_t n = values_per_window();
  for (std::size_t i = 0; i < n; ++i) out[i] = (bits[i >> 3] >> (i & 7)) & 1u;
}

void WindowDataset::unpack(std::uint64_t index, float* out) const {
  const std::uint8_t* bits = window_bits(index);
  const std::size_t n = values_per_window();
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>((bits[i >> 3] >> (i & 7)) & 1u);
}

const WindowRecord& WindowDataset::record(std::uint64_t index) const {
  window_bits(index);  // range check
  return reinterpret_cast<const WindowRecord*>(map_ + records_offset_)[index];
}

void WindowDataset::require(int classes, int size, const std::string& who,
                            const std::string& fix) const {
  if (classes_ != classes || height_ != size || width_ != size)
    throw InputError(path_.string() + ": windows are " + std::to_string(classes_) + " x " +
                     std::to_string(height_) + " x " + std::to_string(width_) + " but " + who +
                     " needs " + std::to_string(classes) + " x " + std::to_string(size) + " x " +
                     std::to_string(size) + "; " + fix);
  if (count_ == 0) throw InputError(path_.string() + ": the window file is empty");
}

}  // namespace mapprior
