#pragma once
// safetensors files (own reader and writer): 8-byte little-endian header length, a JSON header
// {name: {dtype, shape, data_offsets}, "__metadata__": {string: string}}, then raw little-endian
// tensor bytes. Opens in Python's safetensors too.
//
//   SafeTensors st;
//   st.tensors["encoder.w"] = torch::randn({4, 3});
//   st.metadata["mapprior_config"] = cfg.to_json().dump();
//   write_safetensors(st, "prior.safetensors", StorageDtype::kF16);   // atomic
//   SafeTensors back = read_safetensors("prior.safetensors");        // float32 tensors
#include <filesystem>
#include <map>
#include <string>

#include <torch/torch.h>

namespace mapprior {

namespace fs = std::filesystem;

enum class StorageDtype { kF32, kF16 };

struct SafeTensors {
  std::map<std::string, torch::Tensor> tensors;       // sorted by name, as the format writes them
  std::map<std::string, std::string> metadata;        // "__metadata__": string values only
};

// Floating tensors are stored as `dtype`; integer tensors keep their type (I64, I32, U8).
// Throws OutputError when the file cannot be written; nothing half-written is left.
void write_safetensors(const SafeTensors& st, const fs::path& path,
                       StorageDtype dtype = StorageDtype::kF32);

// Reads every tensor; F16/BF16 become float32, F32 stays bit-exact. Throws ModelError naming the
// file for: a missing file, truncation, a bad header (JSON, dtype, shape, offsets out of range or
// overlapping), or trailing garbage.
SafeTensors read_safetensors(const fs::path& path);
// Only the metadata (reads just the header).
std::map<std::string, std::string> read_safetensors_metadata(const fs::path& path);

}  // namespace mapprior
