#include "mapprior/core/window_dataset.h"

#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;

TEST(WindowDataset, RoundTripsBitsAndRecords) {
  mapprior_test::TempDir tmp;
  const int c = 3, h = 5, w = 7;  // 105 bits: not a multiple of 8
  std::mt19937 rng(3);
  std::vector<std::vector<std::uint8_t>> wins(4, std::vector<std::uint8_t>(c * h * w));
  {
    WindowDatasetWriter writer(tmp / "x.mpw", c, h, w);
    for (int i = 0; i < 4; ++i) {
      for (auto& v : wins[i]) v = rng() % 2;
      writer.append(wins[i].data(), {static_cast<std::uint16_t>(i), 3, 0, 12.5f * i, 1.f, -2.f});
    }
    EXPECT_FALSE(std::filesystem::exists(tmp / "x.mpw")) << "visible before close()";
    writer.close();
  }
  WindowDataset ds(tmp / "x.mpw");
  ASSERT_EQ(ds.size(), 4u);
  EXPECT_EQ(ds.classes(), c);
  EXPECT_EQ(ds.height(), h);
  EXPECT_EQ(ds.width(), w);
  std::vector<std::uint8_t> out(ds.values_per_window());
  std::vector<float> outf(ds.values_per_window());
  for (int i = 0; i < 4; ++i) {
    ds.unpack(i, out.data());
    ds.unpack(i, outf.data());
    EXPECT_EQ(out, wins[i]);
    for (std::size_t k = 0; k < out.size(); ++k) EXPECT_EQ(outf[k], static_cast<float>(wins[i][k]));
    EXPECT_EQ(ds.record(i).source, i);
    EXPECT_FLOAT_EQ(ds.record(i).angle_deg, 12.5f * i);
  }
  EXPECT_THROW(ds.unpack(4, out.data()), std::out_of_range);
}

TEST(WindowDataset, AbandonedWriterLeavesNoFile) {
  mapprior_test::TempDir tmp;
  {
    WindowDatasetWriter writer(tmp / "y.mpw", 1, 2, 2);
    std::uint8_t v[4] = {1, 0, 1, 0};
    writer.append(v, {});
  }
  EXPECT_TRUE(std::filesystem::is_empty(tmp.path));
}

TEST(WindowDataset, RejectsTruncatedAndForeignFiles) {
  mapprior_test::TempDir tmp;
  {
    WindowDatasetWriter writer(tmp / "z.mpw", 6, 16, 16);
    std::vector<std::uint8_t> v(6 * 16 * 16, 1);
    for (int i = 0; i < 3; ++i) writer.append(v.data(), {});
    writer.close();
  }
  auto size = std::filesystem::file_size(tmp / "z.mpw");
  std::filesystem::copy_file(tmp / "z.mpw", tmp / "cut.mpw");
  std::filesystem::resize_file(tmp / "cut.mpw", size - 100);
  try {
    WindowDataset bad(tmp / "cut.mpw");
    FAIL() << "truncated file accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cut.mpw"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos);
  }
  std::ofstream(tmp / "text.mpw") << "hello, this is not a window file at all, not even close.....";
  EXPECT_THROW(WindowDataset(tmp / "text.mpw"), InputError);
  EXPECT_THROW(WindowDataset(tmp / "missing.mpw"), InputError);
}

// Found by fuzz/window_header_fuzz.cpp: a data_offset near 2^64 made data_offset + count *
// window_bytes wrap to a records_offset that matched the file size, so the header passed and
// unpack() read before the start of the mapping.
TEST(WindowDataset, RejectsOffsetsThatWrapAround) {
  mapprior_test::TempDir tmp;
  const std::uint64_t count = 5, window_bytes = 12, size = 100;  // 6 x 4 x 4 windows
  const std::uint64_t records = size - 16 * count, data = records - count * window_bytes;  // wraps
  std::string b = "MPWIN001";
  auto put = [&](std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) b += static_cast<char>(v >> (8 * i));
  };
  put(1, 4), put(6, 4), put(4, 4), put(4, 4);
  put(count, 8), put(data, 8), put(records, 8), put(window_bytes, 8);
  b.resize(size, '\0');
  std::ofstream(tmp / "wrap.mpw", std::ios::binary) << b;
  try {
    WindowDataset bad(tmp / "wrap.mpw");
    FAIL() << "header with a wrapped data_offset accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("wrap.mpw: truncated or inconsistent"), std::string::npos)
        << e.what();
  }
}
