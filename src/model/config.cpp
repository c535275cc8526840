#include "mapprior/model/config.h"

#include <cmath>
#include <limits>
#include <set>
#include <type_traits>

#include "mapprior/core/error.h"
#include "mapprior/model/json_fields.h"

namespace mapprior {

bool json_whole_ints(const nlohmann::json& v) {
  if (v.is_array()) {
    for (const auto& e : v)
      if (!json_whole_ints(e)) return false;
    return true;
  }
  constexpr double lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
  if (v.is_number_unsigned()) return v.get<std::uint64_t>() <= static_cast<std::uint64_t>(hi);
  if (v.is_number()) {
    const double d = v.get<double>();
    return d >= lo && d <= hi && d == std::floor(d);
  }
  return true;
}

namespace {
const char* kWhere = "model config: ";

template <typename T>
void get(const nlohmann::json& j, const char* key, T& field) {
  if (!j.contains(key)) return;
  if constexpr (std::is_same_v<T, int> || std::is_same_v<T, std::vector<int>>)
    if (!json_whole_ints(j.at(key)))
      throw ModelError(std::string(kWhere) + "field '" + key + "' (" + j.at(key).dump() +
                       ") is not a whole number in the range of int; see "
                       "docs/model-card-prior.md for an example config");
  try {
    field = j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw ModelError(std::string(kWhere) + "field '" + key + "' has the wrong type (" +
                     j.at(key).dump() + "); see docs/model-card-prior.md for an example config");
  }
}
}  // namespace

int PriorConfig::latent_size() const {
  return image_size >> stages();
}

void PriorConfig::check() const {
  auto fail = [](const std::string& m) { throw ModelError(kWhere + m); };
  if (in_channels < 1) fail("in_channels must be >= 1");
  if (channels.empty()) fail("channels needs at least one level (one stride-2 stage)");
  if (res_blocks.size() != channels.size())
    fail("res_blocks has " + std::to_string(res_blocks.size()) + " entries but channels has " +
         std::to_string(channels.size()) + "; give one count per level");
  if (groups < 1) fail("groups must be >= 1");
  for (int c : channels)
    if (c < 1 || c % groups != 0)
      fail("channel count " + std::to_string(c) + " is not a positive multiple of groups (" +
           std::to_string(groups) + ")");
  for (int r : res_blocks)
    if (r < 0) fail("res_blocks entries must be >= 0");
  if (decoder_head_blocks < 0 || decoder_head_blocks > 8) fail("decoder_head_blocks must be in 0..8");
  int s = stages();
  if (s > 16) fail("channels has " + std::to_string(s) + " levels; at most 16 (one halving each)");
  if (image_size <= 0 || image_size % (1 << s) != 0)
    fail("image_size " + std::to_string(image_size) + " is not divisible by 2^" +
         std::to_string(s) + " (one halving per stage)");
  if (codebook_size < 2) fail("codebook_size must be >= 2");
  if (code_dim < 1) fail("code_dim must be >= 1");
  if (!(beta >= 0)) fail("beta must be >= 0");
  if (restart_every < 0) fail("restart_every must be >= 0 (0 = never)");
  for (int c = 0; c < kNumClasses; ++c)
    if (!(class_weight[c] >= 0) || !(pos_weight[c] > 0))
      fail("class_weight must be >= 0 and pos_weight > 0 for every class");
  if (!(bce_weight >= 0) || !(dice_weight >= 0) || bce_weight + dice_weight <= 0)
    fail("bce_weight and dice_weight must be >= 0 and not both 0");
  if (disc_channels < 1 || disc_layers < 1) fail("disc_channels and disc_layers must be >= 1");
  if (disc_layers > 30 || (image_size >> disc_layers) < 2)
    fail("disc_layers " + std::to_string(disc_layers) + " is too many for image_size " +
         std::to_string(image_size));
  if (!(disc_weight >= 0)) fail("disc_weight must be >= 0");
  // to_json writes inf as null, so an infinite weight (1e39 in the file) would not load again.
  bool finite = std::isfinite(beta) && std::isfinite(bce_weight) && std::isfinite(dice_weight) &&
                std::isfinite(disc_weight);
  for (int c = 0; c < kNumClasses; ++c)
    finite = finite && std::isfinite(class_weight[c]) && std::isfinite(pos_weight[c]);
  if (!finite) fail("beta and the class, pos, bce, dice and disc weights must be finite");
}

nlohmann::json PriorConfig::to_json() const {
  return {{"in_channels", in_channels},     {"image_size", image_size},
          {"channels", channels},           {"res_blocks", res_blocks},
          {"decoder_head_blocks", decoder_head_blocks},
          {"groups", groups},               {"codebook_size", codebook_size},
          {"code_dim", code_dim},           {"beta", beta},
          {"restart_every", restart_every}, {"class_weight", class_weight},
          {"pos_weight", pos_weight},       {"bce_weight", bce_weight},
          {"dice_weight", dice_weight},     {"disc_start", disc_start},
          {"disc_weight", disc_weight},     {"disc_channels", disc_channels},
          {"disc_layers", disc_layers}};
}

PriorConfig PriorConfig::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw ModelError(std::string(kWhere) + "expected a JSON object");
  PriorConfig c;
  const nlohmann::json known = c.to_json();
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.contains(it.key()))
      throw ModelError(std::string(kWhere) + "unknown field '" + it.key() +
                       "'; known fields: " + [&] {
                         std::string s;
                         for (auto k = known.begin(); k != known.end(); ++k)
                           s += (s.empty() ? "" : ", ") + k.key();
                         return s;
                       }());
  get(j, "in_channels", c.in_channels);
  get(j, "image_size", c.image_size);
  get(j, "channels", c.channels);
  get(j, "res_blocks", c.res_blocks);
  get(j, "decoder_head_blocks", c.decoder_head_blocks);
  get(j, "groups", c.groups);
  get(j, "codebook_size", c.codebook_size);
  get(j, "code_dim", c.code_dim);
  get(j, "beta", c.beta);
  get(j, "restart_every", c.restart_every);
  get(j, "class_weight", c.class_weight);
  get(j, "pos_weight", c.pos_weight);
  get(j, "bce_weight", c.bce_weight);
  get(j, "dice_weight", c.dice_weight);
  get(j, "disc_start", c.disc_start);
  get(j, "disc_weight", c.disc_weight);
  get(j, "disc_channels", c.disc_channels);
  get(j, "disc_layers", c.disc_layers);
  return c;
}

PriorConfig PriorConfig::tiny() {
  PriorConfig c;
  c.image_size = 32;
  c.channels = {8, 16};
  c.res_blocks = {1, 1};
  c.groups = 4;
  c.codebook_size = 16;
  c.code_dim = 8;
  c.restart_every = 5;
  c.disc_channels = 8;
  c.disc_layers = 2;
  return c;
}

}  // namespace mapprior
