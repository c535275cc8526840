// mapprior dataset build / preview end to end, and their bad inputs.
#include <sys/stat.h>

#include <gtest/gtest.h>

#include "cli_run.h"

namespace fs = std::filesystem;
using mapprior_test::count_entries;
using mapprior_test::run_cli;
using mapprior_test::TempDir;

namespace {
const fs::path kBerlin = mapprior_test::kSumoTools / "game/DRT/osm.net.xml";
}

TEST(CliDataset, BuildsAndPreviewsASmallBerlinDataset) {
  if (!fs::exists(kBerlin)) GTEST_SKIP() << "sumo-tools not installed";
  TempDir tmp;
  fs::path out = tmp / "ds";
  auto r = run_cli("--threads 2 dataset build --source berlin=" + kBerlin.string() +
                       " --train 40 --val 10 --seed 3 --out " + out.string(),
                   tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(out / "train.mpw"));
  EXPECT_TRUE(fs::is_regular_file(out / "val.mpw"));
  EXPECT_TRUE(fs::is_regular_file(out / "manifest.json"));
  EXPECT_EQ(count_entries(out), 3);  // no temporaries left behind
  EXPECT_NE(r.out.find("\"windows\": 40"), std::string::npos) << r.out;

  r = run_cli("dataset preview --data " + out.string() + " --split val --count 8 --out " +
                  (tmp / "sheet.png").string(),
              tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(fs::file_size(tmp / "sheet.png"), 1000u);
}

TEST(CliDataset, MissingSourceFailsCleanly) {
  TempDir tmp;
  auto r = run_cli("dataset build --source x=" + (tmp / "missing.net.xml").string() +
                       " --out " + (tmp / "ds").string(),
                   tmp);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("missing.net.xml"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
  EXPECT_EQ(count_entries(tmp / "ds"), 0);
}

TEST(CliDataset, UnwritableOutputDirectoryFailsCleanly) {
  if (!fs::exists(kBerlin)) GTEST_SKIP() << "sumo-tools not installed";
  TempDir tmp;
  fs::path ro = tmp / "ro";
  fs::create_directories(ro);
  // A regular file where the output directory should go cannot be made writable by root either.
  std::ofstream(ro / "ds") << "not a directory";
  auto r = run_cli("dataset build --source b=" + kBerlin.string() + " --train 4 --val 2 --out " +
                       (ro / "ds").string(),
                   tmp);
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_NE(r.err.find("not a directory"), std::string::npos) << r.err;
}

TEST(CliDataset, PreviewOfMissingDatasetNamesTheFile) {
  TempDir tmp;
  auto r = run_cli("dataset preview --data " + (tmp / "nowhere").string() + " --out " +
                       (tmp / "p.png").string(),
                   tmp);
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("train.mpw"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "p.png"));
}

TEST(CliDataset, HelpExplainsTheCommand) {
  TempDir tmp;
  auto r = run_cli("dataset build --help", tmp);
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--train"), std::string::npos);
  EXPECT_NE(r.out.find("hold-out"), std::string::npos);
}
