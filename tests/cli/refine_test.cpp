// mapprior perceive and refine end to end with the shipped models: outputs that GDAL reads back,
// determinism, inputs the project did not make (.npy [6, 200, 200] and a UTM GeoTIFF written by
// numpy/GDAL in Python), and for each bad input the exit code, a message that names the problem,
// no output left behind and the input unchanged.
#include <gdal_priv.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "cli_run.h"

namespace fs = std::filesystem;
using mapprior_test::kAssets;
using mapprior_test::kFixtures;
using mapprior_test::TempDir;
using mapprior_test::CliRun;

namespace {

CliRun run(const std::string& args, const TempDir& tmp) { return mapprior_test::run_cli(args, tmp); }

bool have_models() {
  return fs::exists(kAssets / "models" / "sampler-refine-lidar.safetensors") &&
         fs::exists(kAssets / "models" / "sampler-refine-lidar-1step.safetensors");
}

// Python with numpy and GDAL writes the outside inputs (tests/fixtures/bev/make_outside_inputs.py).
bool make_outside(const fs::path& dir) {
  const std::string cmd = "/usr/bin/python3 " + (kFixtures / "bev" / "make_outside_inputs.py").string() +
                          " " + dir.string() + " > /dev/null 2>&1";
  return std::system(cmd.c_str()) == 0 && fs::exists(dir / "outside.npy");
}

std::string bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Writes a .npy with the given header dict and raw float data.
void write_npy(const fs::path& p, const std::string& dict, const std::vector<char>& data) {
  std::string header = dict;
  while ((10 + header.size() + 1) % 64) header += ' ';
  header += '\n';
  std::ofstream o(p, std::ios::binary);
  o.write("\x93NUMPY\x01\x00", 8);
  const unsigned short len = static_cast<unsigned short>(header.size());
  o.write(reinterpret_cast<const char*>(&len), 2);
  o << header;
  o.write(data.data(), static_cast<std::streamsize>(data.size()));
}

std::vector<char> floats(std::size_t n, float v) {
  std::vector<float> f(n, v);
  return std::vector<char>(reinterpret_cast<char*>(f.data()), reinterpret_cast<char*>(f.data() + n));
}

}  // namespace

TEST(CliRefine, OutsideNpyAndGeoTiffEndToEnd) {
  if (!have_models()) GTEST_SKIP() << "the shipped refine models are missing";
  TempDir tmp;
  if (!make_outside(tmp.path)) GTEST_SKIP() << "python3 with numpy and GDAL is not installed";
  for (const char* in : {"outside.npy", "outside.tif"}) {
    const fs::path out = tmp / (std::string(in) + ".out");
    CliRun r = run("refine --input " + (tmp / in).string() + " --samples 2 --out " + out.string(), tmp);
    ASSERT_EQ(r.code, 0) << r.err;
    for (const char* f : {"sample_00.tif", "sample_01.tif", "mean.tif", "uncertainty.tif", "mean.png",
                          "uncertainty.png", "input.png", "run.json"})
      EXPECT_TRUE(fs::is_regular_file(out / f)) << in << " " << f;
    GDALAllRegister();
    GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen((out / "mean.tif").c_str(), GA_ReadOnly));
    ASSERT_NE(ds, nullptr);
    EXPECT_EQ(ds->GetRasterCount(), 6);
    EXPECT_EQ(ds->GetRasterXSize(), 200);
    EXPECT_EQ(ds->GetRasterYSize(), 200);
    EXPECT_EQ(ds->GetRasterBand(1)->GetRasterDataType(), GDT_Float32);
    std::vector<float> v(200 * 200);
    ASSERT_EQ(ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, 200, 200, v.data(), 200, 200, GDT_Float32, 0, 0), CE_None);
    double road = 0, off = 0;
    for (int r0 = 0; r0 < 200; ++r0)
      for (int c = 0; c < 200; ++c) {
        ASSERT_TRUE(v[r0 * 200 + c] >= 0 && v[r0 * 200 + c] <= 1);
        (r0 >= 85 && r0 < 115 ? road : off) += v[r0 * 200 + c];
      }
    // The input's road (rows 80-119) is drivable in the mean; most of the rest is not.
    EXPECT_GT(road / (30 * 200), 0.6) << in;
    EXPECT_LT(off / (170 * 200), 0.5) << in;
    if (std::string(in) == "outside.tif") {
      double gt[6];
      ds->GetGeoTransform(gt);
      EXPECT_DOUBLE_EQ(gt[0], 389000.0);  // the input's UTM georeference is kept
    }
    GDALClose(ds);
  }
}

TEST(CliRefine, PerceiveThenRefineIsDeterministicAndOneStepWorks) {
  if (!have_models()) GTEST_SKIP() << "the shipped refine models are missing";
  TempDir tmp;
  CliRun r = run("render " + (kFixtures / "tiny_crossing.net.xml").string() + " --out " + (tmp / "gt").string(), tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run("perceive --preset lidar --seed 3 --in " + (tmp / "gt" / "map.tif").string() + " --out " +
              (tmp / "noisy.tif").string(), tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(tmp / "noisy_visibility.tif"));
  r = run("perceive --preset lidar --seed 3 --in " + (tmp / "gt" / "map.tif").string() + " --out " +
              (tmp / "noisy2.tif").string(), tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(bytes(tmp / "noisy.tif").size(), bytes(tmp / "noisy2.tif").size());
  const std::string args = "refine --input " + (tmp / "noisy.tif").string() + " --samples 2 --seed 4 --no-png --out ";
  ASSERT_EQ(run(args + (tmp / "a").string(), tmp).code, 0);
  ASSERT_EQ(run(args + (tmp / "b").string(), tmp).code, 0);
  EXPECT_EQ(bytes(tmp / "a" / "mean.tif"), bytes(tmp / "b" / "mean.tif"));
  // By default the shipped one-step model guides the autoregressive one; --guide none turns it off.
  EXPECT_NE(bytes(tmp / "a" / "run.json").find("sampler-refine-lidar-1step.safetensors"), std::string::npos);
  ASSERT_EQ(run(args + (tmp / "u").string() + " --guide none", tmp).code, 0);
  EXPECT_NE(bytes(tmp / "u" / "run.json").find("\"guide\": \"\""), std::string::npos);
  EXPECT_NE(bytes(tmp / "a" / "mean.tif"), bytes(tmp / "u" / "mean.tif"));
  r = run(args + (tmp / "g").string() + " --guide " + (tmp / "none.safetensors").string(), tmp);
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_NE(r.err.find("none.safetensors"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "g"));
  r = run("refine --one-step --input " + (tmp / "noisy.tif").string() + " --out " + (tmp / "c").string(), tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp / "c" / "sample_00.tif"));
  EXPECT_FALSE(fs::exists(tmp / "c" / "sample_01.tif"));
}

TEST(CliRefine, BadInputsAreClearErrorsAndLeaveNothing) {
  TempDir tmp;
  const std::size_t n = 6 * 16 * 16;
  struct Case { std::string name, dict; std::vector<char> data; std::string expect; };
  std::vector<float> nan(n, 0.2f);
  nan[5] = NAN;
  std::vector<Case> cases{
      {"bands.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 16, 16), }", floats(3 * 256, 0.1f), "6"},
      {"nan.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (6, 16, 16), }",
       std::vector<char>(reinterpret_cast<char*>(nan.data()), reinterpret_cast<char*>(nan.data() + n)), "NaN"},
      {"range.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (6, 16, 16), }", floats(n, 3.0f), "[0, 1]"},
      {"dtype.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (6, 16, 16), }",
       std::vector<char>(n * 8, 0), "float32"},
  };
  for (const auto& c : cases) write_npy(tmp / c.name, c.dict, c.data);
  { std::ofstream(tmp / "empty.npy"); }
  cases.push_back({"empty.npy", "", {}, "empty"});
  for (const auto& c : cases) {
    const std::string before = bytes(tmp / c.name);
    const fs::path out = tmp / ("out-" + c.name);
    CliRun r = run("refine --input " + (tmp / c.name).string() + " --out " + out.string(), tmp);
    EXPECT_EQ(r.code, 3) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.name), std::string::npos) << c.name << ": " << r.err;
    EXPECT_EQ(mapprior_test::count_entries(out), 0) << c.name;
    EXPECT_EQ(bytes(tmp / c.name), before) << c.name;
  }
  // A missing model names the file and how to make one.
  write_npy(tmp / "ok.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (6, 16, 16), }", floats(n, 0.1f));
  CliRun r = run("refine --input " + (tmp / "ok.npy").string() + " --model " + (tmp / "none.safetensors").string() +
                     " --out " + (tmp / "o").string(), tmp);
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_NE(r.err.find("none.safetensors"), std::string::npos) << r.err;
  EXPECT_EQ(mapprior_test::count_entries(tmp / "o"), 0);
}
