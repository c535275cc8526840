#pragma once
// Shipping and loading the prior: safetensors weights with the config and a model card in the
// metadata, so a weights file describes itself (DESIGN §9).
//
//   save_prior(prior, "prior.safetensors", card, StorageDtype::kF16);
//   VQAutoencoder p = load_prior("assets/models/prior.safetensors");   // config from metadata
//   nlohmann::json card = read_model_card("prior.safetensors");         // {config, card}
#include <filesystem>

#include <nlohmann/json.hpp>

#include "mapprior/model/safetensors.h"
#include "mapprior/model/vq_autoencoder.h"

namespace mapprior {

// Metadata keys.
inline constexpr const char* kConfigKey = "mapprior_config";
inline constexpr const char* kCardKey = "mapprior_model_card";
inline constexpr const char* kKindKey = "mapprior_kind";  // "prior"

// Every parameter and buffer of a module, by its dotted name.
std::map<std::string, torch::Tensor> module_tensors(const torch::nn::Module& m);
// Copies tensors into a module's parameters and buffers. Throws ModelError naming `what` when a
// tensor is missing, unexpected, or of the wrong shape (with both shapes and the fix).
void load_module_tensors(torch::nn::Module& m, const std::map<std::string, torch::Tensor>& t,
                         const std::string& what);

void save_prior(VQAutoencoder& prior, const fs::path& path, const nlohmann::json& card,
                StorageDtype dtype = StorageDtype::kF16);
// The config comes from the file's metadata; `expect`, when given, must match it.
VQAutoencoder load_prior(const fs::path& path, const PriorConfig* expect = nullptr);
// {"kind", "config", "card"} from the metadata.
nlohmann::json read_model_card(const fs::path& path);

// For --resume: loads a training checkpoint (RUN/checkpoint.pt) into `archive` and returns the
// model config JSON stored in it. Throws ModelError naming the file when it cannot be read.
nlohmann::json open_training_checkpoint(torch::serialize::InputArchive& archive,
                                        const fs::path& path);
// Writes a training checkpoint through a temporary file and a rename, so a crash or a full disk
// keeps the previous one. Throws OutputError naming the file (and "no space" when it is full).
void save_training_checkpoint(torch::serialize::OutputArchive& archive, const fs::path& path);

}  // namespace mapprior
