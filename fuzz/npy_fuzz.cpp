// BEV probability inputs for `refine`: read_bev_input on a .npy (magic, header dict, shape,
// dtype, data size, value range).
#include "fuzz_util.h"
#include "mapprior/io/bev_input.h"

using namespace mapprior;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mapprior_fuzz::FuzzFile file(".npy");
  file.write(data, size);
  return mapprior_fuzz::fuzz_expect_errors([&] {
    BevProbabilities y = read_bev_input(file.path());
    if (!y.data.empty()) (void)y.at(kNumClasses - 1, y.height - 1, y.width - 1);
  });
}
