// The prior's config JSON (a model file's "mapprior_config"): PriorConfig::from_json and check().
// A config that passes check() must survive to_json -> from_json unchanged.
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "fuzz_util.h"
#include "mapprior/model/config.h"

using namespace mapprior;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // JSON syntax errors are the JSON library's business (the model loaders map them to ModelError).
  nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  return mapprior_fuzz::fuzz_expect_errors([&] {
    PriorConfig cfg = PriorConfig::from_json(j);
    cfg.check();
    (void)cfg.latent_size();
    const nlohmann::json out = cfg.to_json();
    if (PriorConfig::from_json(out).to_json() != out) std::abort();  // lossy round trip
  });
}
