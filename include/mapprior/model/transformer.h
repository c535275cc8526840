#pragma once
// The sampler: a minGPT-style causal transformer over the prior's code indices, with a KV cache
// for incremental decoding (DESIGN §3).
//
//   TokenTransformer gpt(TransformerConfig::tiny());
//   auto logits = gpt->forward(z, order);          // z [B, N] codes, order [B] in 0..7 -> [B, N, K]
//   KVCache cache;
//   auto next = gpt->start(cache, order);          // logits for z_0, [B, K]
//   next = gpt->step(cache, z0, 0);                // feeds z_0, returns logits for z_1
//
// Sequence: [c_0 .. c_{L-1}] (condition tokens, optional, their own embedding and segment),
// then a start token, then z_0 .. z_{N-2}; the output at the start token predicts z_0 and the one
// at z_{t-1} predicts z_t. The start token is one of `orders` learned tokens: the dihedral scan
// order of the window (frontier_sampler.h), so the model knows in which order it reads the grid.
// Optional features x ([B, F, window, window], at token resolution) are projected per cell and
// concatenated channel-wise to the embedding of the input that predicts that cell.
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

namespace mapprior {

struct TransformerConfig {
  int vocab_size = 512;      // K: the prior's codebook size
  int window = 12;           // token grid side; the z sequence has window^2 tokens
  int orders = 8;            // start tokens, one per dihedral scan order
  int cond_vocab_size = 0;   // condition codebook (sketch guidance); 0 = unconditional
  int cond_length = 0;       // condition tokens before z; 0 when unconditional
  int feature_channels = 0;  // channels of the optional features x; 0 = none
  int feature_embd = 0;      // width the features take of n_embd (> 0 iff feature_channels > 0)
  int n_layer = 6;
  int n_head = 8;
  int n_embd = 256;
  float dropout = 0.1f;      // attention, residual and embedding dropout (training only)
  // One-step refine (DESIGN §3): no autoregression. The sequence is the window x window condition
  // tokens only (each with its cell's features), attention is bidirectional, and the output at
  // cell p is the logits of z_p. Needs cond_length == window^2.
  bool one_step = false;

  int z_length() const { return window * window; }
  // Positions in one pass (a one-step model reads only its condition tokens).
  int sequence_length() const { return one_step ? cond_length : cond_length + z_length(); }

  void check() const;  // throws ModelError naming the field and the fix
  nlohmann::json to_json() const;
  static TransformerConfig from_json(const nlohmann::json& j);  // unknown keys are an error
  static TransformerConfig tiny();  // for tests: 16 codes, 4 x 4 window, 2 layers, 32 wide
};

// Per-layer keys and values, preallocated [B, heads, sequence_length, head_dim]; positions
// [0, fed) hold everything fed so far.
struct KVCache {
  std::vector<torch::Tensor> k, v;
  torch::Tensor features;  // [B, F, window, window] or undefined
  long fed = 0;            // sequence positions in the cache
  long cond_length = 0;    // of which condition tokens
  void clear() { *this = KVCache{}; }
};

class CausalSelfAttentionImpl : public torch::nn::Module {
 public:
  explicit CausalSelfAttentionImpl(const TransformerConfig& cfg);
  // x [B, n, C]; with a cache, keys/values of the n new positions are written at positions
  // [past, past + n) of the (preallocated) buffers, and the new positions attend to everything
  // before them plus themselves, causally.
  torch::Tensor forward(const torch::Tensor& x, torch::Tensor* k_cache, torch::Tensor* v_cache,
                        long past = 0, long capacity = 0);

 private:
  int n_head_;
  bool causal_;
  torch::nn::Linear qkv_{nullptr}, proj_{nullptr};
  torch::nn::Dropout attn_drop_{nullptr}, resid_drop_{nullptr};
};
TORCH_MODULE(CausalSelfAttention);

// Pre-LN block: x + attn(ln1(x)), then x + mlp(ln2(x)).
class TransformerBlockImpl : public torch::nn::Module {
 public:
  explicit TransformerBlockImpl(const TransformerConfig& cfg);
  torch::Tensor forward(const torch::Tensor& x, torch::Tensor* k_cache, torch::Tensor* v_cache,
                        long past = 0, long capacity = 0);

 private:
  torch::nn::LayerNorm ln1_{nullptr}, ln2_{nullptr};
  CausalSelfAttention attn_{nullptr};
  torch::nn::Linear fc_{nullptr}, fc_proj_{nullptr};
  torch::nn::Dropout drop_{nullptr};
};
TORCH_MODULE(TransformerBlock);

class TokenTransformerImpl : public torch::nn::Module {
 public:
  explicit TokenTransformerImpl(const TransformerConfig& cfg);

  // Teacher forcing: z [B, N] (N <= window^2) codes in scan order, order [B] start tokens,
  // cond [B, L] when cond_length > 0, features when feature_channels > 0.
  // Returns logits [B, N, vocab]: row t predicts z_t from everything before it.
  torch::Tensor forward(const torch::Tensor& z, const torch::Tensor& order,
                        const torch::Tensor& cond = {}, const torch::Tensor& features = {});

  // Incremental decoding. start() clears the cache, feeds the condition and the start token and
  // returns logits for z_0 [B, vocab]. step() feeds z_t ([B] codes, t = position in the z
  // sequence, which must equal the number of z tokens fed so far) and returns logits for
  // z_{t+1}. extend() feeds z_t .. z_{t+n-1} ([B, n]) at once and returns [B, n, vocab].
  torch::Tensor start(KVCache& cache, const torch::Tensor& order, const torch::Tensor& cond = {},
                      const torch::Tensor& features = {});
  torch::Tensor step(KVCache& cache, const torch::Tensor& token, long t);
  torch::Tensor extend(KVCache& cache, const torch::Tensor& tokens, long t);

  // One-step models only: logits [B, N, vocab] of every z_p from cond [B, N] (raster order) and
  // the features, in one bidirectional pass.
  torch::Tensor forward_one_step(const torch::Tensor& cond, const torch::Tensor& features = {});

  const TransformerConfig& config() const { return cfg_; }

 private:
  // Embeds z inputs (start token or codes) at z positions [p0, p0 + n): token + position +
  // segment, with the features of the cells they predict concatenated.
  torch::Tensor embed_z(const torch::Tensor& inputs, long p0, const torch::Tensor& features);
  // Condition tokens at positions [0, L); one-step models concatenate each cell's features.
  torch::Tensor embed_cond(const torch::Tensor& cond, const torch::Tensor& features = {});
  torch::Tensor run(torch::Tensor x, KVCache* cache);  // blocks + final LayerNorm + head
  void check_inputs(long batch, const torch::Tensor& cond, const torch::Tensor& features) const;

  TransformerConfig cfg_;
  torch::nn::Embedding tok_emb_{nullptr};   // vocab + orders (start tokens)
  torch::nn::Embedding cond_emb_{nullptr};  // condition codes
  torch::nn::Embedding pos_emb_{nullptr};   // sequence positions
  torch::nn::Embedding seg_emb_{nullptr};   // 0 = z, 1 = condition
  torch::nn::Linear feat_proj_{nullptr};    // features -> feature_embd per cell
  torch::nn::Dropout drop_{nullptr};
  torch::nn::ModuleList blocks_{nullptr};
  torch::nn::LayerNorm ln_f_{nullptr};
  torch::nn::Linear head_{nullptr};
};
TORCH_MODULE(TokenTransformer);

}  // namespace mapprior

#include <filesystem>

#include "mapprior/model/safetensors.h"

namespace mapprior {

// Shipping the sampler: weights plus config, kind "sampler", mode and model card in the
// safetensors metadata (keys of checkpoint.h).
//   save_sampler(gpt, "sampler-uncond.safetensors", "uncond", card);
//   TokenTransformer gpt = load_sampler("assets/models/sampler-uncond.safetensors");
void save_sampler(TokenTransformer& model, const std::filesystem::path& path,
                  const std::string& mode, const nlohmann::json& card,
                  StorageDtype dtype = StorageDtype::kF16);
// Throws ModelError naming the file: missing, not a sampler, bad config or tensors.
TokenTransformer load_sampler(const std::filesystem::path& path, std::string* mode = nullptr);
// The checked config stored in a sampler file's metadata; ModelError naming `path` otherwise.
TransformerConfig sampler_config_from_metadata(const std::map<std::string, std::string>& metadata,
                                               const std::filesystem::path& path);

}  // namespace mapprior
