#include "mapprior/core/atomic_file.h"
#include "mapprior/model/checkpoint.h"

#include "mapprior/model/transformer.h"

#include <set>
#include <sstream>

#include "mapprior/core/error.h"

namespace mapprior {

namespace {
std::string shape_str(torch::IntArrayRef s) {
  std::ostringstream o;
  o << s;
  return o.str();
}
}  // namespace

std::map<std::string, torch::Tensor> module_tensors(const torch::nn::Module& m) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : m.named_parameters(true)) out[p.key()] = p.value();
  for (const auto& b : m.named_buffers(true)) out[b.key()] = b.value();
  return out;
}

void load_module_tensors(torch::nn::Module& m, const std::map<std::string, torch::Tensor>& t,
                         const std::string& what) {
  auto mine = module_tensors(m);
  const std::string fix =
      "; the weights were written for a different model config: use the config stored with them "
      "or retrain";
  for (const auto& [name, dst] : mine) {
    auto it = t.find(name);
    if (it == t.end()) throw ModelError(what + ": tensor '" + name + "' is missing" + fix);
    if (it->second.sizes() != dst.sizes())
      throw ModelError(what + ": tensor '" + name + "' has shape " + shape_str(it->second.sizes()) +
                       " but the config needs " + shape_str(dst.sizes()) + fix);
  }
  for (const auto& [name, src] : t)
    if (!mine.count(name)) throw ModelError(what + ": unexpected tensor '" + name + "'" + fix);
  torch::NoGradGuard ng;
  for (auto& [name, dst] : mine)
    dst.copy_(t.at(name).to(dst.device(), dst.scalar_type()));
}

void save_prior(VQAutoencoder& prior, const fs::path& path, const nlohmann::json& card,
                StorageDtype dtype) {
  SafeTensors st;
  st.tensors = module_tensors(*prior);
  st.tensors.erase("quantizer.usage");  // training statistics, not weights
  st.metadata[kKindKey] = "prior";
  st.metadata[kConfigKey] = prior->config().to_json().dump();
  st.metadata[kCardKey] = card.dump();
  st.metadata["format"] = "pt";
  write_safetensors(st, path, dtype);
}

static PriorConfig config_from_metadata(const std::map<std::string, std::string>& md,
                                        const fs::path& path) {
  auto it = md.find(kConfigKey);
  if (it == md.end())
    throw ModelError(path.string() + ": no '" + kConfigKey +
                     "' in the safetensors metadata, so this is not a mapprior prior; export one "
                     "with `mapprior train prior`");
  try {
    PriorConfig cfg = PriorConfig::from_json(nlohmann::json::parse(it->second));
    cfg.check();
    return cfg;
  } catch (const nlohmann::json::exception& e) {
    throw ModelError(path.string() + ": the stored model config is not valid JSON (" + e.what() +
                     "); re-export the weights");
  } catch (const ModelError& e) {
    throw ModelError(path.string() + ": " + e.what());
  }
}

VQAutoencoder load_prior(const fs::path& path, const PriorConfig* expect) {
  SafeTensors st = read_safetensors(path);
  auto kind = st.metadata.find(kKindKey);
  if (kind != st.metadata.end() && kind->second != "prior")
    throw ModelError(path.string() + ": this is a '" + kind->second +
                     "' model, not a map prior; pass the prior's .safetensors file");
  PriorConfig cfg = config_from_metadata(st.metadata, path);
  if (expect && expect->to_json() != cfg.to_json())
    throw ModelError(path.string() + ": the stored config " + cfg.to_json().dump() +
                     " does not match the expected config " + expect->to_json().dump() +
                     "; drop --config or use the config the weights were trained with");
  VQAutoencoder prior(cfg);
  // usage is a training statistic and is not shipped.
  auto t = st.tensors;
  if (!t.count("quantizer.usage")) t["quantizer.usage"] = torch::zeros({cfg.codebook_size});
  load_module_tensors(*prior, t, path.string());
  use_channels_last(*prior);
  prior->eval();
  return prior;
}

nlohmann::json read_model_card(const fs::path& path) {
  auto md = read_safetensors_metadata(path);
  nlohmann::json out;
  auto kind = md.find(kKindKey);
  out["kind"] = kind == md.end() ? "unknown" : kind->second;
  if (out["kind"] == "sampler") {
    out["config"] = sampler_config_from_metadata(md, path).to_json();
  } else if (out["kind"] == "code_stats") {
    out["config"] = nlohmann::json::object();
    for (const char* k : {"prior_id", "sub", "windows"})
      if (md.count(k)) out["config"][k] = md.at(k);
  } else {
    out["config"] = config_from_metadata(md, path).to_json();
  }
  auto card = md.find(kCardKey);
  try {
    out["card"] = card == md.end() ? nlohmann::json::object() : nlohmann::json::parse(card->second);
  } catch (const nlohmann::json::exception&) {
    out["card"] = card->second;  // a plain-text card is fine too
  }
  return out;
}

void save_training_checkpoint(torch::serialize::OutputArchive& archive, const fs::path& path) {
  // Serialized in memory first: LibTorch's file writer finishes the zip in its destructor, so a
  // write that fails there (a full disk) threw from a destructor and aborted the process.
  std::string bytes;
  try {
    archive.save_to([&bytes](const void* data, std::size_t n) -> std::size_t {
      bytes.append(static_cast<const char*>(data), n);
      return n;
    });
  } catch (const c10::Error& e) {
    throw OutputError(path.string() + ": cannot serialize the checkpoint (" +
                      std::string(e.what_without_backtrace()).substr(0, 200) + ")");
  }
  try {
    write_file_atomic(path, bytes);
  } catch (const OutputError& e) {
    throw OutputError(std::string(e.what()) + "; the previous checkpoint is kept");
  }
}

nlohmann::json open_training_checkpoint(torch::serialize::InputArchive& archive,
                                        const fs::path& path) {
  try {
    archive.load_from(path.string());
  } catch (const c10::Error& e) {
    throw ModelError(path.string() + ": cannot read the checkpoint (" +
                     std::string(e.what_without_backtrace()).substr(0, 200) +
                     "); it is corrupt: start a new run or restore a copy");
  }
  c10::IValue v;
  archive.read("config", v);
  return nlohmann::json::parse(v.toStringRef());
}

}  // namespace mapprior
