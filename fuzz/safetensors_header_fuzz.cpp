// safetensors files: the 8-byte length, the JSON header (dtype, shape, data_offsets,
// __metadata__) and its checks against the data: read_safetensors_metadata and read_safetensors.
#include "fuzz_util.h"
#include "mapprior/model/safetensors.h"

using namespace mapprior;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const mapprior_fuzz::FuzzFile file(".safetensors");
  file.write(data, size);
  mapprior_fuzz::fuzz_expect_errors([&] { read_safetensors_metadata(file.path()); });
  return mapprior_fuzz::fuzz_expect_errors([&] {
    SafeTensors st = read_safetensors(file.path());
    for (const auto& [name, t] : st.tensors) (void)t.numel();
  });
}
