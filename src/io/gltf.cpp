#include "mapprior/io/gltf.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <vector>

#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>  // Debian's tinygltf 2.7 uses the system nlohmann/json.hpp

#include "mapprior/core/atomic_file.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/version.h"
#include "mapprior/io/contours.h"
#include "mapprior/io/triangulate.h"

namespace mapprior {

void GltfOptions::check() const {
  if (!(simplify_tolerance >= 0 && simplify_tolerance < 100))
    throw InputError("glTF: simplify_tolerance must be in [0, 100) metres, got " +
                     std::to_string(simplify_tolerance));
  if (!(tile_size >= 8 && tile_size <= 100000))
    throw InputError("glTF: tile_size must be in [8, 100000] metres, got " +
                     std::to_string(tile_size));
  if (!(curb_height >= 0 && curb_height <= 10))
    throw InputError("glTF: curb_height must be in [0, 10] metres, got " +
                     std::to_string(curb_height));
  if (!(decal_offset >= 0 && decal_offset <= 1))
    throw InputError("glTF: decal_offset must be in [0, 1] metres, got " +
                     std::to_string(decal_offset));
  if (threshold == 0) throw InputError("glTF: threshold must be at least 1");
}

namespace {

// Surface height of each class in metres.
double class_height(int c, const GltfOptions& o) {
  switch (static_cast<LayoutClass>(c)) {
    case LayoutClass::kWalkway: return o.curb_height;
    case LayoutClass::kPedCrossing: return o.decal_offset;
    case LayoutClass::kStopLine: return o.decal_offset + 0.005;
    case LayoutClass::kDivider: return o.decal_offset + 0.010;
    default: return 0.0;
  }
}

double srgb_to_linear(std::uint8_t v) {
  double c = v / 255.0;
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

// Corners cut at 45 degrees, then Douglas-Peucker per chain between vertices on the tile border,
// which stay fixed so the neighbouring tile's outline meets them exactly.
Ring simplify_anchored(const Ring& ring, int w, int h, double tol) {
  if (tol <= 0 || ring.size() < 4) return ring;
  auto anchored = [&](const Vec2& p) {
    return p.x() == 0 || p.x() == w || p.y() == 0 || p.y() == -h;
  };
  const Ring cut = chamfer_corners(ring, anchored);
  std::vector<std::size_t> anchors;
  for (std::size_t i = 0; i < cut.size(); ++i)
    if (anchored(cut[i])) anchors.push_back(i);
  Ring out;
  if (anchors.empty()) {
    out = simplify_ring(cut, tol);
  } else {
    const std::size_t n = cut.size();
    for (std::size_t k = 0; k < anchors.size(); ++k) {
      std::size_t a = anchors[k], b = anchors[(k + 1) % anchors.size()];
      Polyline chain;
      for (std::size_t i = a;; i = (i + 1) % n) {
        chain.push_back(cut[i]);
        if (i == b && chain.size() > 1) break;
      }
      chain = simplify(chain, tol);
      out.insert(out.end(), chain.begin(), chain.end() - 1);
    }
  }
  if (out.size() < 3 || std::abs(ring_area(out)) < 0.5) return ring;
  return out;
}

struct MeshBuffer {
  std::vector<float> pos, nrm;
  std::vector<std::uint32_t> idx;
  std::size_t vertices() const { return pos.size() / 3; }
  void vertex(double x, double y, double z, float nx, float ny, float nz) {
    pos.insert(pos.end(), {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
    nrm.insert(nrm.end(), {nx, ny, nz});
  }
  bool empty() const { return idx.empty(); }
};

// y-up pixel corners (x = col, y = -row within the tile) to node-relative glTF coordinates.
struct TileFrame {
  double res;
  double gx(const Vec2& p) const { return p.x() * res; }
  double gz(const Vec2& p) const { return -p.y() * res; }
};

void add_surface(const Polygon& poly, const std::vector<Triangle>& tris, double height,
                 const TileFrame& f, MeshBuffer* m) {
  const auto base = static_cast<std::uint32_t>(m->vertices());
  auto put = [&](const Ring& r) {
    for (const Vec2& p : r) m->vertex(f.gx(p), height, f.gz(p), 0, 1, 0);
  };
  put(poly.outer);
  for (const Ring& h : poly.holes) put(h);
  for (const Triangle& t : tris) m->idx.insert(m->idx.end(), {base + t[0], base + t[1], base + t[2]});
}

void add_box(const Box2& b, double height, const TileFrame& f, MeshBuffer* m) {
  const auto base = static_cast<std::uint32_t>(m->vertices());
  for (const Vec2& p : {b.min, Vec2(b.max.x(), b.min.y()), b.max, Vec2(b.min.x(), b.max.y())})
    m->vertex(f.gx(p), height, f.gz(p), 0, 1, 0);
  m->idx.insert(m->idx.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

// Vertical walls from 0 to height along every ring edge except edges lying on a tile border
// that another tile continues. Rings run with the surface on their left, so the wall faces right.
void add_walls(const Polygon& poly, double height, const TileFrame& f, int w, int h,
               const std::array<bool, 4>& open_border,  // west, east, north, south continue
               MeshBuffer* m) {
  auto on_open_border = [&](const Vec2& a, const Vec2& b) {
    return (open_border[0] && a.x() == 0 && b.x() == 0) ||
           (open_border[1] && a.x() == w && b.x() == w) ||
           (open_border[2] && a.y() == 0 && b.y() == 0) ||
           (open_border[3] && a.y() == -h && b.y() == -h);
  };
  auto ring_walls = [&](const Ring& r) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      const Vec2& a = r[i];
      const Vec2& b = r[(i + 1) % r.size()];
      if (on_open_border(a, b)) continue;
      Vec2 d = b - a;
      double len = d.norm();
      if (len <= 0) continue;
      // Outward (right of travel) in east/north is (dy, -dx); glTF (x, z) = (east, -north).
      float nx = static_cast<float>(d.y() / len), nz = static_cast<float>(d.x() / len);
      const auto base = static_cast<std::uint32_t>(m->vertices());
      m->vertex(f.gx(a), 0, f.gz(a), nx, 0, nz);
      m->vertex(f.gx(b), 0, f.gz(b), nx, 0, nz);
      m->vertex(f.gx(b), height, f.gz(b), nx, 0, nz);
      m->vertex(f.gx(a), height, f.gz(a), nx, 0, nz);
      m->idx.insert(m->idx.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    }
  };
  ring_walls(poly.outer);
  for (const Ring& hr : poly.holes) ring_walls(hr);
}

template <typename T>
std::size_t append_bytes(std::vector<unsigned char>* buf, const std::vector<T>& v) {
  std::size_t off = buf->size();
  const auto* p = reinterpret_cast<const unsigned char*>(v.data());
  buf->insert(buf->end(), p, p + v.size() * sizeof(T));
  return off;
}

}  // namespace

GltfStats write_glb(const LayoutRaster& raster, const fs::path& path, const GltfOptions& options) {
  return write_glb(RasterSource(raster), path, options);
}

GltfStats write_glb(const MapSource& source, const fs::path& path, const GltfOptions& options) {
  options.check();
  if (source.width() == 0 || source.height() == 0)
    throw InputError(path.string() + ": the layout raster is empty (0 x 0 pixels); nothing to mesh");
  const GeoReference& geo = source.geo();
  const double res = geo.resolution;
  const int W = source.width(), H = source.height();
  const int tile_px = std::max(1, static_cast<int>(std::lround(options.tile_size / res)));
  const double tol_px = options.simplify_tolerance / res;
  const LayoutRaster* whole = source.in_memory();

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = std::string("mapprior ") + MAPPRIOR_VERSION;
  {
    tinygltf::Value::Object info;
    info["axes"] = tinygltf::Value(std::string("x = east, y = up, z = -north (south); metres"));
    info["frame"] = tinygltf::Value(std::string(
        "local metric frame of the raster; node translations are tile north-west corners"));
    info["crs"] = tinygltf::Value(geo.crs);
    info["crs_offset"] = tinygltf::Value(tinygltf::Value::Array{
        tinygltf::Value(geo.crs_offset.x()), tinygltf::Value(geo.crs_offset.y())});
    info["resolution_m"] = tinygltf::Value(res);
    info["tile_size_m"] = tinygltf::Value(tile_px * res);
    info["raster_origin"] = tinygltf::Value(tinygltf::Value::Array{
        tinygltf::Value(geo.origin_x), tinygltf::Value(geo.origin_y)});
    tinygltf::Value::Object extras;
    extras["mapprior"] = tinygltf::Value(info);
    model.asset.extras = tinygltf::Value(extras);
  }
  for (int c = 0; c < kNumClasses; ++c) {
    tinygltf::Material mat;
    mat.name = class_name(c);
    Rgb rgb = class_color(c);
    mat.pbrMetallicRoughness.baseColorFactor = {srgb_to_linear(rgb.r), srgb_to_linear(rgb.g),
                                                srgb_to_linear(rgb.b), 1.0};
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 0.9;
    model.materials.push_back(mat);
  }

  GltfStats stats;
  std::vector<unsigned char> pos_bytes, nrm_bytes, idx_bytes;
  struct PendingAccessors {
    std::size_t pos_off, nrm_off, idx_off, nverts, nidx;
    std::array<double, 3> mn, mx;
  };
  std::vector<std::vector<std::pair<int, PendingAccessors>>> tile_prims;
  std::vector<tinygltf::Node> tile_nodes;

  const int tiles_x = (W + tile_px - 1) / tile_px, tiles_y = (H + tile_px - 1) / tile_px;
  const TileFrame frame{res};
  std::vector<Triangle> tris;
  for (int ty = 0; ty < tiles_y; ++ty)
    for (int tx = 0; tx < tiles_x; ++tx) {
      const int x0 = tx * tile_px, y0 = ty * tile_px;
      const int w = std::min(tile_px, W - x0), h = std::min(tile_px, H - y0);
      const std::array<bool, 4> open{tx > 0, x0 + w < W, ty > 0, y0 + h < H};
      std::vector<std::pair<int, PendingAccessors>> prims;
      // In memory: the tile in place (stride W); on disk: the tile read alone (stride w).
      LayoutRaster part;
      if (!whole) {
        if (!source.may_have_data(x0, y0, w, h)) continue;
        part = source.window(x0, y0, w, h);
      }
      const LayoutRaster& r = whole ? *whole : part;
      const std::size_t off = whole ? static_cast<std::size_t>(y0) * W + x0 : 0;
      const int stride = whole ? W : w;
      const std::uint8_t* valid = r.valid().empty() ? nullptr : r.valid().data() + off;
      for (int c = 0; c < kNumClasses; ++c) {
        MaskRegions regions = trace_regions(r.plane(c) + off, w, h, stride, options.threshold,
                                            valid, stride);
        if (regions.polygons.empty()) continue;
        MeshBuffer mesh;
        const double height = class_height(c, options);
        const bool walls = c == static_cast<int>(LayoutClass::kWalkway) && options.curb_walls &&
                           height > 0;
        GltfClassStats& cs = stats.per_class[static_cast<std::size_t>(c)];
        for (std::size_t k = 0; k < regions.polygons.size(); ++k) {
          const Polygon& exact = regions.polygons[k];
          if (exact.outer.empty()) continue;
          ++cs.polygons;
          Polygon simple;
          simple.outer = simplify_anchored(exact.outer, w, h, tol_px);
          for (const Ring& hr : exact.holes) simple.holes.push_back(simplify_anchored(hr, w, h, tol_px));
          const Polygon* used = &simple;
          if (!triangulate(simple, &tris)) {
            used = &exact;  // simplification made rings cross; the pixel outline never does
            if (!triangulate(exact, &tris)) used = nullptr;
          }
          if (used) {
            add_surface(*used, tris, height, frame, &mesh);
          } else {
            ++cs.fallbacks;
            for (const Box2& b : region_rectangles(regions, static_cast<int>(k) + 1))
              add_box(b, height, frame, &mesh);
            used = &exact;
          }
          if (walls) add_walls(*used, height, frame, w, h, open, &mesh);
        }
        if (mesh.empty()) continue;
        PendingAccessors pa{};
        pa.mn = {INFINITY, INFINITY, INFINITY};
        pa.mx = {-INFINITY, -INFINITY, -INFINITY};
        for (std::size_t i = 0; i < mesh.pos.size(); ++i) {
          pa.mn[i % 3] = std::min(pa.mn[i % 3], static_cast<double>(mesh.pos[i]));
          pa.mx[i % 3] = std::max(pa.mx[i % 3], static_cast<double>(mesh.pos[i]));
        }
        pa.nverts = mesh.vertices();
        pa.nidx = mesh.idx.size();
        pa.pos_off = append_bytes(&pos_bytes, mesh.pos);
        pa.nrm_off = append_bytes(&nrm_bytes, mesh.nrm);
        pa.idx_off = append_bytes(&idx_bytes, mesh.idx);
        cs.triangles += pa.nidx / 3;
        cs.vertices += pa.nverts;
        prims.emplace_back(c, pa);
      }
      if (prims.empty()) continue;
      tinygltf::Node node;
      node.name = "tile_" + std::to_string(ty) + "_" + std::to_string(tx);
      Vec2 nw = geo.pixel_to_world(x0, y0);
      node.translation = {nw.x(), 0.0, -nw.y()};
      tinygltf::Value::Object ex;
      ex["pixel_window"] = tinygltf::Value(tinygltf::Value::Array{
          tinygltf::Value(x0), tinygltf::Value(y0), tinygltf::Value(w), tinygltf::Value(h)});
      node.extras = tinygltf::Value(ex);
      tile_nodes.push_back(node);
      tile_prims.push_back(std::move(prims));
    }

  // One buffer, three views (positions, normals, indices); accessors index into them.
  tinygltf::Buffer buffer;
  const std::size_t pos_view_off = 0;
  buffer.data = pos_bytes;
  const std::size_t nrm_view_off = buffer.data.size();
  buffer.data.insert(buffer.data.end(), nrm_bytes.begin(), nrm_bytes.end());
  const std::size_t idx_view_off = buffer.data.size();
  buffer.data.insert(buffer.data.end(), idx_bytes.begin(), idx_bytes.end());
  tinygltf::Node root;
  root.name = "map";
  if (!buffer.data.empty()) {
    model.buffers.push_back(buffer);
    auto view = [&](std::size_t off, std::size_t len, int target) {
      tinygltf::BufferView v;
      // Shared vertex views need an explicit stride (validator rule); vec3 float = 12 bytes.
      if (target == TINYGLTF_TARGET_ARRAY_BUFFER) v.byteStride = 12;
      v.buffer = 0;
      v.byteOffset = off;
      v.byteLength = len;
      v.target = target;
      model.bufferViews.push_back(v);
    };
    view(pos_view_off, pos_bytes.size(), TINYGLTF_TARGET_ARRAY_BUFFER);
    view(nrm_view_off, nrm_bytes.size(), TINYGLTF_TARGET_ARRAY_BUFFER);
    view(idx_view_off, idx_bytes.size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    for (std::size_t t = 0; t < tile_nodes.size(); ++t) {
      tinygltf::Mesh mesh;
      mesh.name = tile_nodes[t].name;
      for (const auto& [c, pa] : tile_prims[t]) {
        auto accessor = [&](int view_index, std::size_t off, std::size_t count, int comp,
                            int type) {
          tinygltf::Accessor a;
          a.bufferView = view_index;
          a.byteOffset = off;
          a.count = count;
          a.componentType = comp;
          a.type = type;
          model.accessors.push_back(a);
          return static_cast<int>(model.accessors.size()) - 1;
        };
        tinygltf::Primitive prim;
        int ip = accessor(0, pa.pos_off, pa.nverts, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
        model.accessors[static_cast<std::size_t>(ip)].minValues = {pa.mn[0], pa.mn[1], pa.mn[2]};
        model.accessors[static_cast<std::size_t>(ip)].maxValues = {pa.mx[0], pa.mx[1], pa.mx[2]};
        int in = accessor(1, pa.nrm_off, pa.nverts, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3);
        int ii = accessor(2, pa.idx_off, pa.nidx, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                          TINYGLTF_TYPE_SCALAR);
        prim.attributes["POSITION"] = ip;
        prim.attributes["NORMAL"] = in;
        prim.indices = ii;
        prim.material = c;
        prim.mode = TINYGLTF_MODE_TRIANGLES;
        mesh.primitives.push_back(prim);
      }
      model.meshes.push_back(mesh);
      tile_nodes[t].mesh = static_cast<int>(model.meshes.size()) - 1;
      model.nodes.push_back(tile_nodes[t]);
      root.children.push_back(static_cast<int>(model.nodes.size()) - 1);
    }
  }
  model.nodes.push_back(root);
  tinygltf::Scene scene;
  scene.name = "mapprior";
  scene.nodes.push_back(static_cast<int>(model.nodes.size()) - 1);
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  for (const GltfClassStats& cs : stats.per_class) {
    stats.triangles += cs.triangles;
    stats.vertices += cs.vertices;
  }
  stats.tiles = tile_nodes.size();

  AtomicFile out(path);
  {
    std::ofstream stream(out.temp_path(), std::ios::binary);
    if (!stream)
      throw OutputError(path.string() + ": cannot create the file; check that the directory " +
                        "exists and is writable");
    tinygltf::TinyGLTF writer;
    bool ok = writer.WriteGltfSceneToStream(&model, stream, false, true);
    stream.flush();
    if (ok && stream) stream.close();
    if (!ok || !stream)
      throw OutputError(path.string() + ": writing the glTF failed" +
                        disk_full_hint(path.parent_path()));
  }
  out.commit();
  stats.file_bytes = fs::file_size(path);
  log::debug() << path.string() << ": " << stats.tiles << " tiles, " << stats.triangles
               << " triangles, " << stats.file_bytes << " bytes";
  return stats;
}

}  // namespace mapprior
