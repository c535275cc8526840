#include "mapprior/core/atomic_file.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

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

// Issue 7: what a SIGKILLed process leaves is removed by the next run, but only when the pid in
// the name no longer runs.
TEST(AtomicFile, StaleTemporariesOfDeadProcessesAreRemoved) {
  mapprior_test::TempDir tmp;
  // A pid that does not run: a child that has exited and been reaped.
  pid_t dead = fork();
  if (dead == 0) _exit(0);
  int st = 0;
  waitpid(dead, &st, 0);
  const std::string d = std::to_string(dead), me = std::to_string(getpid());
  for (const std::string& n :
       {".checkpoint.pt.tmp-" + d + "-ab12", ".mapprior-export-" + d + "-77", ".partial-" + d,
        ".map.tif.tmp-" + me + "-cd34", std::string("keep.txt"), ".notours-" + d})
    std::ofstream(tmp / n) << "x";
  std::filesystem::create_directories(tmp / (".mapprior-export-" + d + "-88") / "strips");
  EXPECT_EQ(remove_stale_temporaries(tmp.path), 4);
  EXPECT_TRUE(std::filesystem::exists(tmp / (".map.tif.tmp-" + me + "-cd34")));  // still running
  EXPECT_TRUE(std::filesystem::exists(tmp / "keep.txt"));
  EXPECT_TRUE(std::filesystem::exists(tmp / (".notours-" + d)));
  EXPECT_FALSE(std::filesystem::exists(tmp / (".partial-" + d)));
  // The temporaries of an AtomicFile carry this process's pid.
  AtomicFile f(tmp / "x.bin");
  EXPECT_NE(f.temp_path().filename().string().find(".tmp-" + me + "-"), std::string::npos);
}

TEST(AtomicFile, InputSizeLimitNamesTheFileAndTheLimit) {
  mapprior_test::TempDir tmp;
  std::ofstream(tmp / "big.bin") << "x";
  std::filesystem::resize_file(tmp / "big.bin", 3000000);  // sparse
  EXPECT_NO_THROW(require_input_size(tmp / "big.bin", 3000000));
  try {
    require_input_size(tmp / "big.bin", 2000000, "route file");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("big.bin: route file is 3.0 MB"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("limit of 2.0 MB"), std::string::npos) << e.what();
  }
}

TEST(AtomicFile, FreeSpaceCheckSaysNoSpace) {
  mapprior_test::TempDir tmp;
  EXPECT_GT(free_bytes(tmp / "not" / "yet"), 0u);  // measured on the nearest existing parent
  setenv("MAPPRIOR_FREE_BYTES", "5000", 1);
  EXPECT_EQ(free_bytes(tmp.path), 5000u);
  try {
    require_free_space(tmp / "out", 6000, "the outputs");
    FAIL() << "no error";
  } catch (const OutputError& e) {
    EXPECT_NE(std::string(e.what()).find("out: no space for the outputs"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(require_free_space(tmp / "out", 4000, "the outputs"));
  unsetenv("MAPPRIOR_FREE_BYTES");
  EXPECT_EQ(human_bytes(999), "999 bytes");
  EXPECT_EQ(human_bytes(10737418240ull), "10.7 GB");
}
