#include "mapprior/io/gltf.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>
// mapprior_io compiles tinygltf without image codecs; declare the same here.
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include "mapprior/core/error.h"
#include "mapprior_test/test_paths.h"

namespace mapprior {
namespace {

void fill(LayoutRaster* r, LayoutClass c, int x0, int y0, int x1, int y1, std::uint8_t v = 255) {
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) r->at(c, y, x) = v;
}

// 300 x 260 px (150 m x 130 m): a square road with a square hole, a walkway ring outside it, a
// 2-px divider along the top of the road, a crossing and a stop line. Shapes cross tile borders.
LayoutRaster synthetic() {
  LayoutRaster r(300, 260, GeoReference::local(1000.0, 2000.0));
  r.geo.crs = "EPSG:32633";
  r.geo.crs_offset = {390000.0, 5800000.0};
  fill(&r, LayoutClass::kDrivable, 30, 30, 230, 230);
  fill(&r, LayoutClass::kDrivable, 70, 70, 190, 190, 0);  // the hole
  fill(&r, LayoutClass::kWalkway, 20, 20, 240, 240);
  fill(&r, LayoutClass::kWalkway, 30, 30, 230, 230, 0);
  fill(&r, LayoutClass::kDivider, 35, 49, 225, 51);
  fill(&r, LayoutClass::kPedCrossing, 100, 30, 116, 70);
  fill(&r, LayoutClass::kStopLine, 120, 30, 124, 48);
  // A diagonal stripe, so simplification has staircases to straighten.
  for (int k = 0; k < 60; ++k) fill(&r, LayoutClass::kCarpark, 240 + k / 2, 150 + k, 250 + k / 2, 151 + k);
  return r;
}

double pixel_area(const LayoutRaster& r, LayoutClass c) {
  double n = 0;
  for (int y = 0; y < r.height(); ++y)
    for (int x = 0; x < r.width(); ++x) n += r.at(c, y, x) >= 128;
  return n * r.geo.resolution * r.geo.resolution;
}

struct Loaded {
  tinygltf::Model model;
  std::array<double, kNumClasses> area{};  // projected on the ground plane
  std::array<std::set<float>, kNumClasses> heights;
};

template <typename T>
const T* data(const tinygltf::Model& m, int accessor) {
  const tinygltf::Accessor& a = m.accessors[static_cast<std::size_t>(accessor)];
  const tinygltf::BufferView& v = m.bufferViews[static_cast<std::size_t>(a.bufferView)];
  return reinterpret_cast<const T*>(m.buffers[static_cast<std::size_t>(v.buffer)].data.data() +
                                    v.byteOffset + a.byteOffset);
}

Loaded load(const fs::path& path) {
  Loaded out;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&out.model, &err, &warn, path.string())) << err;
  const tinygltf::Model& m = out.model;
  for (const tinygltf::Mesh& mesh : m.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives) {
      const int c = p.material;
      EXPECT_GE(c, 0);
      EXPECT_LT(c, kNumClasses);
      EXPECT_EQ(p.mode, TINYGLTF_MODE_TRIANGLES);
      const tinygltf::Accessor& pa = m.accessors.at(static_cast<std::size_t>(p.attributes.at("POSITION")));
      const tinygltf::Accessor& ia = m.accessors.at(static_cast<std::size_t>(p.indices));
      EXPECT_TRUE(p.attributes.count("NORMAL"));
      EXPECT_EQ(ia.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT);
      EXPECT_EQ(pa.minValues.size(), 3u);
      EXPECT_EQ(pa.maxValues.size(), 3u);
      const float* pos = data<float>(m, p.attributes.at("POSITION"));
      const std::uint32_t* idx = data<std::uint32_t>(m, p.indices);
      for (std::size_t i = 0; i < pa.count * 3; ++i) {
        EXPECT_TRUE(std::isfinite(pos[i]));
        EXPECT_GE(pos[i], pa.minValues[i % 3]);
        EXPECT_LE(pos[i], pa.maxValues[i % 3]);
        if (i % 3 == 1) out.heights[static_cast<std::size_t>(c)].insert(pos[i]);
      }
      for (std::size_t t = 0; t + 2 < ia.count; t += 3) {
        for (int k = 0; k < 3; ++k) EXPECT_LT(idx[t + k], pa.count);
        const float* a = pos + 3 * idx[t];
        const float* b = pos + 3 * idx[t + 1];
        const float* d = pos + 3 * idx[t + 2];
        // Signed area on the ground (x east, -z north); walls project to zero.
        double e1x = b[0] - a[0], e1n = -(b[2] - a[2]), e2x = d[0] - a[0], e2n = -(d[2] - a[2]);
        double area = 0.5 * (e1x * e2n - e1n * e2x);
        EXPECT_GE(area, -1e-9) << "a top triangle faces down";
        out.area[static_cast<std::size_t>(c)] += area;
      }
    }
  return out;
}

TEST(Gltf, SyntheticRasterRoundTrip) {
  mapprior_test::TempDir dir;
  LayoutRaster r = synthetic();
  GltfOptions opt;
  opt.tile_size = 50;  // 100 px tiles: 3 x 3
  GltfStats s = write_glb(r, dir / "map.glb", opt);
  EXPECT_EQ(s.tiles, 9u);
  EXPECT_GT(s.triangles, 0u);
  EXPECT_EQ(fs::file_size(dir / "map.glb"), s.file_bytes);
  Loaded g = load(dir / "map.glb");
  const tinygltf::Model& m = g.model;

  ASSERT_EQ(m.materials.size(), static_cast<std::size_t>(kNumClasses));
  for (int c = 0; c < kNumClasses; ++c) EXPECT_EQ(m.materials[c].name, class_name(c));
  // One root with a child node per tile, each translated to its tile corner.
  ASSERT_EQ(m.scenes.size(), 1u);
  ASSERT_EQ(m.scenes[0].nodes.size(), 1u);
  const tinygltf::Node& root = m.nodes[static_cast<std::size_t>(m.scenes[0].nodes[0])];
  EXPECT_EQ(root.name, "map");
  EXPECT_EQ(root.children.size(), 9u);
  std::set<std::string> names;
  for (int ch : root.children) {
    const tinygltf::Node& n = m.nodes[static_cast<std::size_t>(ch)];
    names.insert(n.name);
    EXPECT_GE(n.mesh, 0);
    ASSERT_EQ(n.translation.size(), 3u);
    EXPECT_EQ(n.translation[1], 0.0);
  }
  EXPECT_TRUE(names.count("tile_0_0"));
  EXPECT_TRUE(names.count("tile_2_2"));
  const tinygltf::Node& t00 = m.nodes[static_cast<std::size_t>(root.children[0])];
  EXPECT_DOUBLE_EQ(t00.translation[0], 1000.0);   // east of the west edge
  EXPECT_DOUBLE_EQ(t00.translation[2], -2000.0);  // z = -north

  for (int c = 0; c < kNumClasses; ++c) {
    double want = pixel_area(r, static_cast<LayoutClass>(c));
    EXPECT_NEAR(g.area[c], want, 0.03 * want + 1e-9) << class_name(c);
  }
  // Walkway: tops at the curb height, walls from the road up to it; road flat; paint above it.
  EXPECT_EQ(g.heights[2], (std::set<float>{0.0f, 0.15f}));
  EXPECT_EQ(g.heights[0], (std::set<float>{0.0f}));
  EXPECT_EQ(g.heights[4], (std::set<float>{0.0f}));
  ASSERT_EQ(g.heights[1].size(), 1u);
  EXPECT_NEAR(*g.heights[1].begin(), 0.02f, 1e-6);
  EXPECT_GT(*g.heights[5].begin(), *g.heights[1].begin());

  // Georeference in the asset extras.
  ASSERT_TRUE(m.asset.extras.Has("mapprior"));
  const tinygltf::Value& info = m.asset.extras.Get("mapprior");
  EXPECT_EQ(info.Get("crs").Get<std::string>(), "EPSG:32633");
  EXPECT_DOUBLE_EQ(info.Get("crs_offset").Get(0).GetNumberAsDouble(), 390000.0);
}

TEST(Gltf, ExactOutlinesTileWithoutGaps) {
  mapprior_test::TempDir dir;
  LayoutRaster r = synthetic();
  GltfOptions opt;
  opt.simplify_tolerance = 0;
  opt.tile_size = 37;  // tiles that cut shapes at odd places
  write_glb(r, dir / "exact.glb", opt);
  Loaded g = load(dir / "exact.glb");
  for (int c = 0; c < kNumClasses; ++c)
    EXPECT_DOUBLE_EQ(g.area[c], pixel_area(r, static_cast<LayoutClass>(c))) << class_name(c);
}

TEST(Gltf, WallsFaceOutward) {
  // One walkway square: its four walls have normals pointing away from its centre.
  mapprior_test::TempDir dir;
  LayoutRaster r(20, 20, GeoReference::local(0, 10));
  fill(&r, LayoutClass::kWalkway, 5, 5, 15, 15);
  write_glb(r, dir / "w.glb");
  Loaded g = load(dir / "w.glb");
  const tinygltf::Primitive& p = g.model.meshes.at(0).primitives.at(0);
  const tinygltf::Accessor& pa = g.model.accessors[static_cast<std::size_t>(p.attributes.at("POSITION"))];
  const float* pos = data<float>(g.model, p.attributes.at("POSITION"));
  const float* nrm = data<float>(g.model, p.attributes.at("NORMAL"));
  int walls = 0;
  for (std::size_t i = 0; i < pa.count; ++i) {
    if (nrm[3 * i + 1] != 0) continue;
    ++walls;
    // Tile-relative centre of the square: (5 m, -5 m) from the node at (0, 0, -10).
    double dx = pos[3 * i] - 5.0, dz = pos[3 * i + 2] - 5.0;
    EXPECT_GT(dx * nrm[3 * i] + dz * nrm[3 * i + 2], 0.0);
  }
  EXPECT_EQ(walls, 16);  // 4 walls x 4 vertices
}

TEST(Gltf, BadInputAndOutput) {
  mapprior_test::TempDir dir;
  EXPECT_THROW(write_glb(LayoutRaster(), dir / "e.glb"), InputError);
  EXPECT_FALSE(fs::exists(dir / "e.glb"));
  GltfOptions bad;
  bad.tile_size = 0;
  EXPECT_THROW(write_glb(synthetic(), dir / "b.glb", bad), InputError);
  EXPECT_THROW(write_glb(synthetic(), dir / "missing" / "x.glb"), OutputError);
  EXPECT_TRUE(fs::is_empty(dir.path));
}

}  // namespace
}  // namespace mapprior
