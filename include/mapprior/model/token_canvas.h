#pragma once
// A sparse, unbounded grid of code indices (the frontier sampler's global canvas): square chunks
// in a hash map, created on first write, so memory grows with what is set and not with the
// bounding box. Token (col, row): col grows east, row grows south (like raster rows).
// Needs no LibTorch.
//
//   TokenCanvas canvas;
//   canvas.set(-3, 7, 42);
//   canvas.known(-3, 7);                           // true; canvas.get(-3, 7) == 42
//   std::vector<std::int32_t> w = canvas.window(-8, 0, 12);   // 12 x 12, kUnknown where unset
//   canvas.set_window(-8, 0, 12, w);               // writes the known entries of w back
#include <cstdint>
#include <functional>
#include <unordered_map>
#include <vector>

namespace mapprior {

struct TokenCoord {
  std::int64_t col = 0, row = 0;
  bool operator==(const TokenCoord& o) const { return col == o.col && row == o.row; }
};

class TokenCanvas {
 public:
  static constexpr std::int32_t kUnknown = -1;

  explicit TokenCanvas(int chunk_size = 32);

  bool known(std::int64_t col, std::int64_t row) const { return get(col, row) != kUnknown; }
  // The code at (col, row), or kUnknown.
  std::int32_t get(std::int64_t col, std::int64_t row) const;
  // Sets a code (>= 0), or clears it with kUnknown.
  void set(std::int64_t col, std::int64_t row, std::int32_t token);

  // size x size codes starting at (col0, row0), row-major; kUnknown where unset.
  std::vector<std::int32_t> window(std::int64_t col0, std::int64_t row0, int size) const;
  // Writes every entry of `tokens` (size x size, row-major) that is not kUnknown.
  void set_window(std::int64_t col0, std::int64_t row0, int size,
                  const std::vector<std::int32_t>& tokens);

  int chunk_size() const { return chunk_; }
  std::size_t chunk_count() const { return chunks_.size(); }
  std::size_t known_count() const { return known_; }
  // Calls f(chunk origin token, codes chunk_size^2 row-major) for every chunk, in a fixed order
  // (sorted by row, then column), so iteration is deterministic.
  void for_each_chunk(
      const std::function<void(TokenCoord origin, const std::vector<std::int32_t>&)>& f) const;
  // Inclusive token bounds of the known codes; false when nothing is known.
  bool bounds(TokenCoord* min, TokenCoord* max) const;
  std::size_t memory_bytes() const;  // approximate: chunk storage plus the hash map

 private:
  struct Key {
    std::int64_t cx, cy;
    bool operator==(const Key& o) const { return cx == o.cx && cy == o.cy; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return std::hash<std::int64_t>()(k.cx * 0x9E3779B97F4A7C15LL ^ k.cy);
    }
  };
  struct Chunk {
    std::vector<std::int32_t> tokens;
    int known = 0;
  };
  Key key_of(std::int64_t col, std::int64_t row, int* local) const;

  int chunk_;
  std::unordered_map<Key, Chunk, KeyHash> chunks_;
  std::size_t known_ = 0;
};

}  // namespace mapprior
