#include "mapprior/model/token_canvas.h"

#include <algorithm>

#include "mapprior/core/error.h"

namespace mapprior {

namespace {
std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
}
}  // namespace

TokenCanvas::TokenCanvas(int chunk_size) : chunk_(chunk_size) {
  if (chunk_size < 1) throw InputError("token canvas: chunk size must be >= 1");
}

TokenCanvas::Key TokenCanvas::key_of(std::int64_t col, std::int64_t row, int* local) const {
  Key k{floor_div(col, chunk_), floor_div(row, chunk_)};
  *local = static_cast<int>((row - k.cy * chunk_) * chunk_ + (col - k.cx * chunk_));
  return k;
}

std::int32_t TokenCanvas::get(std::int64_t col, std::int64_t row) const {
  int local = 0;
  auto it = chunks_.find(key_of(col, row, &local));
  return it == chunks_.end() ? kUnknown : it->second.tokens[local];
}

void TokenCanvas::set(std::int64_t col, std::int64_t row, std::int32_t token) {
  if (token < kUnknown) throw InputError("token canvas: codes are >= 0 (or kUnknown to clear)");
  int local = 0;
  Key k = key_of(col, row, &local);
  auto it = chunks_.find(k);
  if (it == chunks_.end()) {
    if (token == kUnknown) return;  // clearing an unset token allocates nothing
    it = chunks_.emplace(k, Chunk{std::vector<std::int32_t>(chunk_ * chunk_, kUnknown), 0}).first;
  }
  Chunk& c = it->second;
  std::int32_t& t = c.tokens[local];
  if (t == kUnknown && token != kUnknown) {
    ++c.known;
    ++known_;
  } else if (t != kUnknown && token == kUnknown) {
    --c.known;
    --known_;
  }
  t = token;
  if (c.known == 0) chunks_.erase(it);
}

std::vector<std::int32_t> TokenCanvas::window(std::int64_t col0, std::int64_t row0,
                                              int size) const {
  std::vector<std::int32_t> w(static_cast<std::size_t>(size) * size);
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) w[static_cast<std::size_t>(r) * size + c] = get(col0 + c, row0 + r);
  return w;
}

void TokenCanvas::set_window(std::int64_t col0, std::int64_t row0, int size,
                             const std::vector<std::int32_t>& tokens) {
  if (tokens.size() != static_cast<std::size_t>(size) * size)
    throw InputError("token canvas: set_window needs size x size codes");
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c) {
      std::int32_t t = tokens[static_cast<std::size_t>(r) * size + c];
      if (t != kUnknown) set(col0 + c, row0 + r, t);
    }
}

void TokenCanvas::for_each_chunk(
    const std::function<void(TokenCoord, const std::vector<std::int32_t>&)>& f) const {
  std::vector<Key> keys;
  keys.reserve(chunks_.size());
  for (const auto& kv : chunks_) keys.push_back(kv.first);
  std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
    return a.cy != b.cy ? a.cy < b.cy : a.cx < b.cx;
  });
  for (const Key& k : keys) f({k.cx * chunk_, k.cy * chunk_}, chunks_.at(k).tokens);
}

bool TokenCanvas::bounds(TokenCoord* min, TokenCoord* max) const {
  bool any = false;
  for (const auto& [k, c] : chunks_)
    for (int i = 0; i < chunk_ * chunk_; ++i) {
      if (c.tokens[i] == kUnknown) continue;
      std::int64_t col = k.cx * chunk_ + i % chunk_, row = k.cy * chunk_ + i / chunk_;
      if (!any) {
        *min = *max = {col, row};
        any = true;
      }
      min->col = std::min(min->col, col);
      min->row = std::min(min->row, row);
      max->col = std::max(max->col, col);
      max->row = std::max(max->row, row);
    }
  return any;
}

std::size_t TokenCanvas::memory_bytes() const {
  return chunks_.size() * (sizeof(Chunk) + sizeof(Key) + 2 * sizeof(void*) +
                           static_cast<std::size_t>(chunk_) * chunk_ * sizeof(std::int32_t));
}

}  // namespace mapprior
