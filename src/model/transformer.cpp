#include "mapprior/model/transformer.h"

#include <cmath>
#include <cstdlib>
#include <string>
#include <limits>
#include <type_traits>

#include "mapprior/core/error.h"
#include "mapprior/model/json_fields.h"

namespace mapprior {

namespace {
// A Linear layer. One row (incremental decoding at batch 1) goes through gemv: OpenBLAS's sgemm
// packs the whole weight matrix on every call even for a single row, which made a KV-cached
// step several times slower than the arithmetic needs (docs/benchmarks.md, Sampler).
// MAPPRIOR_NO_GEMV=1 turns it off, for the benchmark's before/after.
const bool kGemv = [] {
  const char* e = std::getenv("MAPPRIOR_NO_GEMV");
  return !(e && *e && std::string(e) != "0");
}();

torch::Tensor apply_linear(torch::nn::Linear& lin, const torch::Tensor& x) {
  const auto in = x.size(-1);
  if (!kGemv || x.numel() != in || x.requires_grad() ||
      (lin->weight.requires_grad() && torch::GradMode::is_enabled()))
    return lin(x);
  auto sizes = x.sizes().vec();
  sizes.back() = lin->weight.size(0);
  auto y = lin->bias.defined() ? torch::addmv(lin->bias, lin->weight, x.reshape({in}))
                               : torch::mv(lin->weight, x.reshape({in}));
  return y.view(sizes);
}

const char* kWhere = "sampler config: ";

template <typename T>
void get(const nlohmann::json& j, const char* key, T& field) {
  if (!j.contains(key)) return;
  if constexpr (std::is_same_v<T, int>)
    if (!json_whole_ints(j.at(key)))
      throw ModelError(std::string(kWhere) + "field '" + key + "' (" + j.at(key).dump() +
                       ") is not a whole number in the range of int");
  try {
    field = j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw ModelError(std::string(kWhere) + "field '" + key + "' has the wrong type (" +
                     j.at(key).dump() + ")");
  }
}
}  // namespace

void TransformerConfig::check() const {
  auto fail = [](const std::string& m) { throw ModelError(kWhere + m); };
  if (vocab_size < 2) fail("vocab_size must be >= 2 (the prior's codebook size)");
  // Upper bounds far above any model this tool trains (a 12 x 12 window), so that sizes read
  // from a file cannot overflow the position counts (window^2 + cond_length) in int.
  if (window < 1 || window > 256) fail("window must be in 1..256 (the prior's latent grid side)");
  if (orders < 1) fail("orders must be >= 1 (8 for the dihedral scan orders)");
  if ((cond_vocab_size > 0) != (cond_length > 0) || cond_vocab_size < 0 || cond_length < 0)
    fail("cond_vocab_size and cond_length must both be 0 (unconditional) or both > 0");
  if (cond_length > 65536) fail("cond_length must be at most 65536 condition tokens");
  if (feature_channels < 0 || feature_embd < 0 || (feature_channels > 0) != (feature_embd > 0))
    fail("feature_channels and feature_embd must both be 0 (no features) or both > 0");
  if (n_layer < 1) fail("n_layer must be >= 1");
  if (n_head < 1 || n_embd < 1 || n_embd % n_head != 0)
    fail("n_embd (" + std::to_string(n_embd) + ") must be a positive multiple of n_head (" +
         std::to_string(n_head) + ")");
  if (feature_embd >= n_embd)
    fail("feature_embd must be smaller than n_embd (the rest embeds the token)");
  if (!(dropout >= 0 && dropout < 1)) fail("dropout must be in [0, 1)");
  if (one_step && cond_length != z_length())
    fail("a one_step model reads one condition token per cell: cond_length must be window^2 (" +
         std::to_string(z_length()) + ")");
}

nlohmann::json TransformerConfig::to_json() const {
  return {{"vocab_size", vocab_size},       {"window", window},
          {"orders", orders},               {"cond_vocab_size", cond_vocab_size},
          {"cond_length", cond_length},     {"feature_channels", feature_channels},
          {"feature_embd", feature_embd},   {"n_layer", n_layer},
          {"n_head", n_head},               {"n_embd", n_embd},
          {"dropout", dropout},             {"one_step", one_step}};
}

TransformerConfig TransformerConfig::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw ModelError(std::string(kWhere) + "expected a JSON object");
  TransformerConfig c;
  const nlohmann::json known = c.to_json();
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.contains(it.key()))
      throw ModelError(std::string(kWhere) + "unknown field '" + it.key() + "'");
  get(j, "vocab_size", c.vocab_size);
  get(j, "window", c.window);
  get(j, "orders", c.orders);
  get(j, "cond_vocab_size", c.cond_vocab_size);
  get(j, "cond_length", c.cond_length);
  get(j, "feature_channels", c.feature_channels);
  get(j, "feature_embd", c.feature_embd);
  get(j, "n_layer", c.n_layer);
  get(j, "n_head", c.n_head);
  get(j, "n_embd", c.n_embd);
  get(j, "dropout", c.dropout);
  get(j, "one_step", c.one_step);
  return c;
}

TransformerConfig TransformerConfig::tiny() {
  TransformerConfig c;
  c.vocab_size = 16;
  c.window = 4;
  c.n_layer = 2;
  c.n_head = 2;
  c.n_embd = 32;
  c.dropout = 0.0f;
  return c;
}

CausalSelfAttentionImpl::CausalSelfAttentionImpl(const TransformerConfig& cfg)
    : n_head_(cfg.n_head), causal_(!cfg.one_step) {
  qkv_ = register_module("qkv", torch::nn::Linear(cfg.n_embd, 3 * cfg.n_embd));
  proj_ = register_module("proj", torch::nn::Linear(cfg.n_embd, cfg.n_embd));
  attn_drop_ = register_module("attn_drop", torch::nn::Dropout(cfg.dropout));
  resid_drop_ = register_module("resid_drop", torch::nn::Dropout(cfg.dropout));
}

torch::Tensor CausalSelfAttentionImpl::forward(const torch::Tensor& x, torch::Tensor* k_cache,
                                               torch::Tensor* v_cache, long past, long capacity) {
  const auto B = x.size(0), n = x.size(1), C = x.size(2);
  const auto hd = C / n_head_;
  auto qkv = apply_linear(qkv_, x).chunk(3, -1);
  auto heads = [&](const torch::Tensor& t) { return t.view({B, n, n_head_, hd}).transpose(1, 2); };
  auto q = heads(qkv[0]), k = heads(qkv[1]), v = heads(qkv[2]);
  if (k_cache) {
    if (!k_cache->defined()) {
      *k_cache = torch::zeros({B, n_head_, capacity, hd}, x.options());
      *v_cache = torch::zeros({B, n_head_, capacity, hd}, x.options());
    }
    k_cache->slice(2, past, past + n).copy_(k);
    v_cache->slice(2, past, past + n).copy_(v);
    k = k_cache->slice(2, 0, past + n);
    v = v_cache->slice(2, 0, past + n);
  } else {
    past = 0;
  }
  const auto T = k.size(2);
  auto att = torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(static_cast<double>(hd)));
  if (n > 1 && causal_) {
    // New position i (absolute past + i) sees keys j <= past + i.
    auto mask = torch::ones({n, T}, torch::TensorOptions().dtype(torch::kBool).device(x.device()))
                    .triu(past + 1);
    att = att.masked_fill(mask, -std::numeric_limits<float>::infinity());
  }
  att = attn_drop_(torch::softmax(att, -1));
  auto y = torch::matmul(att, v).transpose(1, 2).contiguous().view({B, n, C});
  return resid_drop_(apply_linear(proj_, y));
}

TransformerBlockImpl::TransformerBlockImpl(const TransformerConfig& cfg) {
  ln1_ = register_module("ln1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({cfg.n_embd})));
  attn_ = register_module("attn", CausalSelfAttention(cfg));
  ln2_ = register_module("ln2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({cfg.n_embd})));
  fc_ = register_module("fc", torch::nn::Linear(cfg.n_embd, 4 * cfg.n_embd));
  fc_proj_ = register_module("fc_proj", torch::nn::Linear(4 * cfg.n_embd, cfg.n_embd));
  drop_ = register_module("drop", torch::nn::Dropout(cfg.dropout));
}

torch::Tensor TransformerBlockImpl::forward(const torch::Tensor& x, torch::Tensor* k_cache,
                                            torch::Tensor* v_cache, long past, long capacity) {
  auto h = x + attn_(ln1_(x), k_cache, v_cache, past, capacity);
  return h + drop_(apply_linear(fc_proj_, torch::gelu(apply_linear(fc_, ln2_(h)))));
}

TokenTransformerImpl::TokenTransformerImpl(const TransformerConfig& cfg) : cfg_(cfg) {
  cfg_.check();
  const int tok_width = cfg.n_embd - cfg.feature_embd;
  tok_emb_ = register_module("tok_emb", torch::nn::Embedding(cfg.vocab_size + cfg.orders, tok_width));
  if (cfg.cond_length > 0)
    cond_emb_ = register_module("cond_emb", torch::nn::Embedding(cfg.cond_vocab_size, tok_width));
  pos_emb_ = register_module("pos_emb", torch::nn::Embedding(cfg.sequence_length(), cfg.n_embd));
  seg_emb_ = register_module("seg_emb", torch::nn::Embedding(2, cfg.n_embd));
  if (cfg.feature_channels > 0)
    feat_proj_ = register_module("feat_proj", torch::nn::Linear(cfg.feature_channels, cfg.feature_embd));
  drop_ = register_module("drop", torch::nn::Dropout(cfg.dropout));
  blocks_ = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < cfg.n_layer; ++i) blocks_->push_back(TransformerBlock(cfg));
  ln_f_ = register_module("ln_f", torch::nn::LayerNorm(torch::nn::LayerNormOptions({cfg.n_embd})));
  head_ = register_module("head", torch::nn::Linear(torch::nn::LinearOptions(cfg.n_embd, cfg.vocab_size).bias(false)));
  // GPT-2 initialisation: small normal weights, zero biases.
  torch::NoGradGuard ng;
  for (auto& p : named_parameters()) {
    if (p.key().find("ln") != std::string::npos) continue;  // LayerNorms keep (1, 0)
    if (p.key().size() >= 4 && p.key().compare(p.key().size() - 4, 4, "bias") == 0)
      p.value().zero_();
    else
      p.value().normal_(0.0, 0.02);
  }
}

void TokenTransformerImpl::check_inputs(long batch, const torch::Tensor& cond,
                                        const torch::Tensor& features) const {
  if (cfg_.cond_length > 0) {
    if (!cond.defined() || cond.dim() != 2 || cond.size(0) != batch || cond.size(1) != cfg_.cond_length)
      throw ModelError("sampler: this model needs condition tokens [B, " +
                       std::to_string(cfg_.cond_length) + "]");
  } else if (cond.defined()) {
    throw ModelError("sampler: condition tokens given to an unconditional model");
  }
  if (cfg_.feature_channels > 0) {
    if (!features.defined() || features.dim() != 4 || features.size(0) != batch ||
        features.size(1) != cfg_.feature_channels || features.size(2) != cfg_.window ||
        features.size(3) != cfg_.window)
      throw ModelError("sampler: this model needs features [B, " +
                       std::to_string(cfg_.feature_channels) + ", " + std::to_string(cfg_.window) +
                       ", " + std::to_string(cfg_.window) + "]");
  } else if (features.defined()) {
    throw ModelError("sampler: features given to a model without feature channels");
  }
}

torch::Tensor TokenTransformerImpl::embed_z(const torch::Tensor& inputs, long p0,
                                            const torch::Tensor& features) {
  const long B = inputs.size(0), n = inputs.size(1);
  auto x = tok_emb_(inputs);  // [B, n, tok_width]
  if (cfg_.feature_channels > 0) {
    // The input at z position p predicts cell p (scan order, row-major in the given grid).
    auto f = features.flatten(2).transpose(1, 2).slice(1, p0, p0 + n);  // [B, n, F]
    x = torch::cat({x, feat_proj_(f.to(x.dtype()))}, -1);
  }
  auto pos = torch::arange(cfg_.cond_length + p0, cfg_.cond_length + p0 + n,
                           torch::TensorOptions().dtype(torch::kLong).device(inputs.device()));
  auto seg = torch::zeros({1}, pos.options());
  (void)B;
  return x + pos_emb_(pos).unsqueeze(0) + seg_emb_(seg).unsqueeze(0);
}

torch::Tensor TokenTransformerImpl::embed_cond(const torch::Tensor& cond,
                                               const torch::Tensor& features) {
  const long B = cond.size(0), L = cond.size(1);
  auto x = cond_emb_(cond);
  if (cfg_.feature_channels > 0) {
    auto f = features.defined()
                 ? feat_proj_(features.flatten(2).transpose(1, 2).to(x.dtype()))  // [B, L, E]
                 : x.new_zeros({B, L, cfg_.feature_embd});
    x = torch::cat({x, f}, -1);
  }
  auto pos = torch::arange(0, L, torch::TensorOptions().dtype(torch::kLong).device(cond.device()));
  auto seg = torch::ones({1}, pos.options());
  return x + pos_emb_(pos).unsqueeze(0) + seg_emb_(seg).unsqueeze(0);
}

torch::Tensor TokenTransformerImpl::run(torch::Tensor x, KVCache* cache) {
  x = drop_(x);
  if (cache && cache->k.empty()) {
    cache->k.resize(blocks_->size());
    cache->v.resize(blocks_->size());
  }
  for (std::size_t i = 0; i < blocks_->size(); ++i) {
    auto block = blocks_[i]->as<TransformerBlock>();
    x = block->forward(x, cache ? &cache->k[i] : nullptr, cache ? &cache->v[i] : nullptr,
                       cache ? cache->fed : 0, cfg_.sequence_length());
  }
  return apply_linear(head_, ln_f_(x));
}

torch::Tensor TokenTransformerImpl::forward_one_step(const torch::Tensor& cond,
                                                     const torch::Tensor& features) {
  if (!cfg_.one_step) throw ModelError("sampler: forward_one_step() needs a one_step model");
  check_inputs(cond.size(0), cond, features);
  return run(embed_cond(cond.to(torch::kLong), features), nullptr);
}

torch::Tensor TokenTransformerImpl::forward(const torch::Tensor& z, const torch::Tensor& order,
                                            const torch::Tensor& cond,
                                            const torch::Tensor& features) {
  if (cfg_.one_step) throw ModelError("sampler: a one_step model has no autoregressive forward()");
  const long B = z.size(0), N = z.size(1);
  if (z.dim() != 2 || N < 1 || N > cfg_.z_length())
    throw ModelError("sampler: z must be [B, N] with 1 <= N <= " + std::to_string(cfg_.z_length()));
  check_inputs(B, cond, features);
  auto start_tok = (order.to(torch::kLong) + cfg_.vocab_size).view({B, 1});
  auto inputs = torch::cat({start_tok, z.slice(1, 0, N - 1).to(torch::kLong)}, 1);
  auto x = embed_z(inputs, 0, features);
  if (cfg_.cond_length > 0) x = torch::cat({embed_cond(cond.to(torch::kLong)), x}, 1);
  auto logits = run(x, nullptr);
  return logits.slice(1, logits.size(1) - N, logits.size(1));
}

torch::Tensor TokenTransformerImpl::start(KVCache& cache, const torch::Tensor& order,
                                          const torch::Tensor& cond,
                                          const torch::Tensor& features) {
  if (cfg_.one_step) throw ModelError("sampler: a one_step model has no incremental decoding");
  const long B = order.size(0);
  check_inputs(B, cond, features);
  cache.clear();
  cache.features = features;
  auto start_tok = (order.to(torch::kLong) + cfg_.vocab_size).view({B, 1});
  auto x = embed_z(start_tok, 0, features);
  if (cfg_.cond_length > 0) x = torch::cat({embed_cond(cond.to(torch::kLong)), x}, 1);
  cache.cond_length = cfg_.cond_length;
  auto logits = run(x, &cache);
  cache.fed = x.size(1);
  return logits.select(1, logits.size(1) - 1);
}

torch::Tensor TokenTransformerImpl::extend(KVCache& cache, const torch::Tensor& tokens, long t) {
  const long n = tokens.size(1);
  if (cache.k.empty()) throw ModelError("sampler: extend() before start()");
  if (cache.fed != cache.cond_length + 1 + t)
    throw ModelError("sampler: z position " + std::to_string(t) + " fed out of order (" +
                     std::to_string(cache.fed - cache.cond_length - 1) + " fed so far)");
  if (t + n > cfg_.z_length() - 1)
    throw ModelError("sampler: feeding z_" + std::to_string(t + n - 1) +
                     " would predict past the window's last token");
  auto x = embed_z(tokens.to(torch::kLong), t + 1, cache.features);
  auto logits = run(x, &cache);
  cache.fed += n;
  return logits;
}

torch::Tensor TokenTransformerImpl::step(KVCache& cache, const torch::Tensor& token, long t) {
  return extend(cache, token.view({-1, 1}), t).select(1, 0);
}

}  // namespace mapprior

#include "mapprior/model/checkpoint.h"

namespace mapprior {

void save_sampler(TokenTransformer& model, const std::filesystem::path& path,
                  const std::string& mode, const nlohmann::json& card, StorageDtype dtype) {
  SafeTensors st;
  st.tensors = module_tensors(*model);
  st.metadata[kKindKey] = "sampler";
  st.metadata["mapprior_mode"] = mode;
  st.metadata[kConfigKey] = model->config().to_json().dump();
  st.metadata[kCardKey] = card.dump();
  st.metadata["format"] = "pt";
  write_safetensors(st, path, dtype);
}

TransformerConfig sampler_config_from_metadata(const std::map<std::string, std::string>& metadata,
                                               const std::filesystem::path& path) {
  auto cfg_text = metadata.find(kConfigKey);
  if (cfg_text == metadata.end())
    throw ModelError(path.string() + ": no '" + std::string(kConfigKey) + "' in the metadata; re-export it");
  TransformerConfig cfg;
  try {
    cfg = TransformerConfig::from_json(nlohmann::json::parse(cfg_text->second));
    cfg.check();
  } catch (const nlohmann::json::exception& e) {
    throw ModelError(path.string() + ": the stored sampler config is not valid JSON (" + e.what() + ")");
  } catch (const ModelError& e) {
    throw ModelError(path.string() + ": " + e.what());
  }
  return cfg;
}

TokenTransformer load_sampler(const std::filesystem::path& path, std::string* mode) {
  SafeTensors st = read_safetensors(path);
  auto kind = st.metadata.find(kKindKey);
  if (kind == st.metadata.end() || kind->second != "sampler")
    throw ModelError(path.string() + ": this is " +
                     (kind == st.metadata.end() ? std::string("not a mapprior model")
                                                : "a '" + kind->second + "' model") +
                     ", not a sampler; pass a sampler .safetensors (from `mapprior train sampler`)");
  const TransformerConfig cfg = sampler_config_from_metadata(st.metadata, path);
  if (mode) {
    auto m = st.metadata.find("mapprior_mode");
    *mode = m == st.metadata.end() ? "" : m->second;
  }
  TokenTransformer model(cfg);
  load_module_tensors(*model, st.tensors, path.string());
  model->eval();
  return model;
}

}  // namespace mapprior
