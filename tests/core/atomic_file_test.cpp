#include "mapprior/core/atomic_file.h"

#include <sys/stat.h>

#include <fstream>

#include <gtest/gtest.h>

#include "mapprior/core/error.h"
#include "mapprior_test/test_paths.h"

using namespace mapprior;

TEST(AtomicFile, NothingAppearsUntilCommit) {
  mapprior_test::TempDir tmp;
  {
    AtomicFile f(tmp / "out.txt");
    std::ofstream(f.temp_path()) << "half";
    EXPECT_FALSE(std::filesystem::exists(tmp / "out.txt"));
  }
  EXPECT_TRUE(std::filesystem::is_empty(tmp.path)) << "temp file left behind";
}

TEST(AtomicFile, CommittedFileGetsTheUsualModeEvenIfCreated0600) {
  mapprior_test::TempDir tmp;
  AtomicFile f(tmp / "out.bin");
  std::ofstream(f.temp_path()) << "x";
  ::chmod(f.temp_path().c_str(), 0600);  // as giflib creates its files
  f.commit();
  struct stat st {};
  ASSERT_EQ(::stat((tmp / "out.bin").c_str(), &st), 0);
  mode_t mask = ::umask(022);
  ::umask(mask);
  EXPECT_EQ(st.st_mode & 0777, 0666 & ~mask);
}

TEST(AtomicFile, UnwritableDirectoryNamesIt) {
  mapprior_test::TempDir tmp;
  std::ofstream(tmp / "file") << "x";
  try {
    ensure_writable_dir(tmp / "file");
    FAIL();
  } catch (const OutputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a directory"), std::string::npos);
  }
  EXPECT_THROW(require_input_file(tmp / "missing"), InputError);
}
