// The training-window file (.mpw): WindowDataset's header checks, then reading the first and
// last window and record, which must stay inside the mapped file.
#include <vector>

#include "fuzz_util.h"
#include "mapprior/core/window_dataset.h"

using namespace mapprior;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mapprior_fuzz::FuzzFile file(".mpw");
  file.write(data, size);
  return mapprior_fuzz::fuzz_expect_errors([&] {
    WindowDataset ds(file.path());
    if (ds.size() == 0) return;
    // An accepted header has count windows in the file, so their bits are at most its size.
    std::vector<std::uint8_t> values(ds.values_per_window());
    for (std::uint64_t i : {std::uint64_t{0}, ds.size() - 1}) {
      ds.unpack(i, values.data());
      (void)ds.record(i).angle_deg;
    }
  });
}
