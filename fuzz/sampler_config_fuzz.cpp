// The sampler's config JSON as load_sampler and `mapprior info` read it from a model file's
// metadata: sampler_config_from_metadata (TransformerConfig::from_json, check()).
// A config it accepts must survive to_json -> from_json unchanged.
#include <cstdlib>
#include <map>
#include <string>

#include "fuzz_util.h"
#include "mapprior/model/checkpoint.h"
#include "mapprior/model/transformer.h"

using namespace mapprior;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::map<std::string, std::string> metadata = {
      {kConfigKey, std::string(reinterpret_cast<const char*>(data), size)}};
  return mapprior_fuzz::fuzz_expect_errors([&] {
    TransformerConfig cfg = sampler_config_from_metadata(metadata, "fuzz.safetensors");
    (void)cfg.sequence_length();
    const nlohmann::json out = cfg.to_json();
    if (TransformerConfig::from_json(out).to_json() != out) std::abort();  // lossy round trip
  });
}
