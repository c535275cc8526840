#include "mapprior/model/safetensors.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"

namespace mapprior {

namespace {

// The format is little-endian; so is every machine this builds for (x86-64, aarch64).
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "safetensors I/O assumes little-endian");

constexpr std::uint64_t kMaxHeader = 100u << 20;  // the reference reader's limit

struct DtypeInfo {
  const char* name;
  torch::ScalarType type;
  int bytes;
};
const DtypeInfo kDtypes[] = {
    {"F32", torch::kFloat, 4}, {"F16", torch::kHalf, 2},  {"BF16", torch::kBFloat16, 2},
    {"F64", torch::kDouble, 8}, {"I64", torch::kLong, 8}, {"I32", torch::kInt, 4},
    {"I16", torch::kShort, 2},  {"I8", torch::kChar, 1},  {"U8", torch::kByte, 1},
    {"BOOL", torch::kBool, 1},
};

const DtypeInfo* by_name(const std::string& n) {
  for (const auto& d : kDtypes)
    if (n == d.name) return &d;
  return nullptr;
}
const DtypeInfo* by_type(torch::ScalarType t) {
  for (const auto& d : kDtypes)
    if (t == d.type) return &d;
  return nullptr;
}

ModelError bad(const fs::path& path, const std::string& what) {
  return ModelError(path.string() + ": " + what +
                    "; the weights file is corrupt or not a safetensors file: re-export it "
                    "(mapprior train prior writes RUN/prior.safetensors) or restore the original");
}

struct Header {
  nlohmann::json json;
  std::uint64_t data_start = 0;
  std::uint64_t file_size = 0;
};

Header read_header(std::ifstream& in, const fs::path& path) {
  Header h;
  std::error_code ec;
  h.file_size = fs::file_size(path, ec);
  if (ec) throw bad(path, "cannot get the file size");
  if (h.file_size < 8) throw bad(path, "file is " + std::to_string(h.file_size) +
                                           " bytes, shorter than the 8-byte header length");
  unsigned char len_bytes[8];
  in.read(reinterpret_cast<char*>(len_bytes), 8);
  std::uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | len_bytes[i];
  if (n > kMaxHeader) throw bad(path, "header length " + std::to_string(n) + " is implausible");
  if (8 + n > h.file_size)
    throw bad(path, "header length " + std::to_string(n) + " runs past the end of the file (" +
                        std::to_string(h.file_size) + " bytes): the file is truncated");
  std::string text(n, '\0');
  in.read(text.data(), static_cast<std::streamsize>(n));
  if (!in) throw bad(path, "could not read the header");
  try {
    h.json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw bad(path, std::string("header is not valid JSON (") + e.what() + ")");
  }
  if (!h.json.is_object()) throw bad(path, "header is not a JSON object");
  h.data_start = 8 + n;
  return h;
}

std::map<std::string, std::string> parse_metadata(const nlohmann::json& j, const fs::path& path) {
  std::map<std::string, std::string> m;
  if (!j.contains("__metadata__")) return m;
  const auto& md = j.at("__metadata__");
  if (!md.is_object()) throw bad(path, "__metadata__ is not an object");
  for (auto it = md.begin(); it != md.end(); ++it) {
    if (!it.value().is_string())
      throw bad(path, "__metadata__ value '" + it.key() + "' is not a string");
    m[it.key()] = it.value().get<std::string>();
  }
  return m;
}

}  // namespace

void write_safetensors(const SafeTensors& st, const fs::path& path, StorageDtype dtype) {
  nlohmann::json header = nlohmann::json::object();
  if (!st.metadata.empty()) header["__metadata__"] = st.metadata;
  std::vector<torch::Tensor> blobs;
  std::uint64_t offset = 0;
  for (const auto& [name, t0] : st.tensors) {
    if (name == "__metadata__") throw OutputError(path.string() + ": tensor name __metadata__ is reserved");
    auto t = t0.detach().to(torch::kCPU);
    if (t.is_floating_point())
      t = t.to(dtype == StorageDtype::kF16 ? torch::kHalf : torch::kFloat);
    t = t.contiguous();
    const DtypeInfo* d = by_type(t.scalar_type());
    if (!d) throw OutputError(path.string() + ": tensor '" + name + "' has an unsupported dtype");
    std::uint64_t bytes = static_cast<std::uint64_t>(t.numel()) * d->bytes;
    header[name] = {{"dtype", d->name},
                    {"shape", t.sizes().vec()},
                    {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
    blobs.push_back(t);
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // keeps tensor data 8-byte aligned
  std::uint64_t n = text.size();
  unsigned char len_bytes[8];
  for (int i = 0; i < 8; ++i) len_bytes[i] = static_cast<unsigned char>(n >> (8 * i));

  AtomicFile out(path);
  {
    std::ofstream f(out.temp_path(), std::ios::binary);
    if (!f) throw OutputError(path.string() + ": cannot create the file; check the directory exists and is writable");
    f.write(reinterpret_cast<const char*>(len_bytes), 8);
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    for (const auto& t : blobs)
      f.write(static_cast<const char*>(t.data_ptr()),
              static_cast<std::streamsize>(t.numel() * t.element_size()));
    f.flush();
    if (f) f.close();
    if (!f)
      throw OutputError(path.string() + ": write failed (" + std::strerror(errno) + ")" +
                        disk_full_hint(path.parent_path()));
  }
  out.commit();
}

std::map<std::string, std::string> read_safetensors_metadata(const fs::path& path) {
  if (!fs::is_regular_file(path))
    throw ModelError(path.string() + ": weights file not found; give the path of a .safetensors "
                     "file (the default prior is assets/models/prior.safetensors)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path.string() + ": cannot open the weights file (permissions?)");
  return parse_metadata(read_header(in, path).json, path);
}

SafeTensors read_safetensors(const fs::path& path) {
  if (!fs::is_regular_file(path))
    throw ModelError(path.string() + ": weights file not found; give the path of a .safetensors "
                     "file (the default prior is assets/models/prior.safetensors)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path.string() + ": cannot open the weights file (permissions?)");
  Header h = read_header(in, path);
  SafeTensors st;
  st.metadata = parse_metadata(h.json, path);
  const std::uint64_t data_size = h.file_size - h.data_start;

  struct Entry {
    std::string name;
    const DtypeInfo* dtype;
    std::vector<int64_t> shape;
    std::uint64_t begin, end;
  };
  std::vector<Entry> entries;
  for (auto it = h.json.begin(); it != h.json.end(); ++it) {
    if (it.key() == "__metadata__") continue;
    const auto& v = it.value();
    const std::string where = "tensor '" + it.key() + "'";
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") ||
        !v.contains("data_offsets"))
      throw bad(path, where + " needs dtype, shape and data_offsets");
    if (!v["dtype"].is_string()) throw bad(path, where + ": dtype is not a string");
    Entry e;
    e.name = it.key();
    e.dtype = by_name(v["dtype"].get<std::string>());
    if (!e.dtype) throw bad(path, where + ": unsupported dtype " + v["dtype"].dump());
    if (!v["shape"].is_array()) throw bad(path, where + ": shape is not an array");
    constexpr std::uint64_t kMaxElements = 1ull << 40;
    std::uint64_t numel = 1;
    for (const auto& s : v["shape"]) {
      if (!s.is_number_unsigned()) throw bad(path, where + ": shape " + v["shape"].dump() + " is not a list of sizes");
      // Checked before multiplying: a size past int64 or a product that wraps around 2^64 (with
      // a 0 elsewhere in the shape) would pass and make torch::empty throw c10::Error.
      const std::uint64_t n = s.get<std::uint64_t>();
      if (n > kMaxElements || (n != 0 && numel > kMaxElements / n))
        throw bad(path, where + ": shape is implausibly large");
      e.shape.push_back(static_cast<int64_t>(n));
      numel *= n;
    }
    const auto& off = v["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() ||
        !off[1].is_number_unsigned())
      throw bad(path, where + ": data_offsets must be [begin, end]");
    e.begin = off[0].get<std::uint64_t>();
    e.end = off[1].get<std::uint64_t>();
    if (e.begin > e.end || e.end > data_size)
      throw bad(path, where + ": data_offsets [" + std::to_string(e.begin) + ", " +
                          std::to_string(e.end) + "] are outside the " + std::to_string(data_size) +
                          " data bytes (truncated file?)");
    if (e.end - e.begin != numel * e.dtype->bytes)
      throw bad(path, where + ": " + std::to_string(e.end - e.begin) + " bytes do not fit shape " +
                          v["shape"].dump() + " of " + e.dtype->name);
    entries.push_back(std::move(e));
  }
  // The data must be covered exactly once, without holes (as the reference reader demands).
  std::vector<const Entry*> order;
  for (const auto& e : entries) order.push_back(&e);
  std::sort(order.begin(), order.end(),
            [](const Entry* a, const Entry* b) { return a->begin < b->begin; });
  std::uint64_t pos = 0;
  for (const Entry* e : order) {
    if (e->begin != pos)
      throw bad(path, "tensor '" + e->name + "' " +
                          (e->begin < pos ? "overlaps the previous tensor" : "leaves a gap before it"));
    pos = e->end;
  }
  if (pos != data_size)
    throw bad(path, std::to_string(data_size - pos) + " bytes after the last tensor");

  std::vector<char> buf;
  for (const auto& e : entries) {
    buf.resize(e.end - e.begin);
    in.seekg(static_cast<std::streamoff>(h.data_start + e.begin));
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (!in) throw bad(path, "could not read tensor '" + e.name + "' (truncated file?)");
    auto t = torch::empty(e.shape, torch::TensorOptions().dtype(e.dtype->type));
    if (!buf.empty()) std::memcpy(t.data_ptr(), buf.data(), buf.size());
    if (t.scalar_type() == torch::kHalf || t.scalar_type() == torch::kBFloat16)
      t = t.to(torch::kFloat);
    st.tensors[e.name] = t;
  }
  return st;
}

}  // namespace mapprior
