// An output folder belongs to one run: claimed new or empty, refused when it holds another run's
// outputs (unless overwrite), never deleted when it is not a run folder, refused while in use.
#include "aeroasis/core/run_folder.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

class RunFolderTest : public ::testing::Test {
 protected:
  void SetUp() override { out_ = (dir_ / "out").string(); }
  static std::string Read(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  testing::UniqueTempDir temp_{"run_folder"};
  fs::path dir_ = temp_.path();
  std::string out_;
};

TEST_F(RunFolderTest, ANewOrEmptyFolderIsClaimedAndMarked) {
  {
    auto run = RunFolder::Claim(out_, "fly", false);
    ASSERT_TRUE(run) << run.error().message;
    const std::string marker = Read(fs::path(out_) / RunFolder::kMarkerName);
    EXPECT_NE(marker.find("command: fly\n"), std::string::npos) << marker;
    EXPECT_NE(marker.find("started_utc: "), std::string::npos) << marker;
    EXPECT_NE(marker.find("command_line: "), std::string::npos) << marker;
  }
  const std::string empty = (dir_ / "empty").string();
  fs::create_directories(empty);
  EXPECT_TRUE(RunFolder::Claim(empty, "sim", false));
  // A folder a run claimed but wrote nothing into is claimed again without --overwrite.
  EXPECT_TRUE(RunFolder::Claim(out_, "fly", false));
}

TEST_F(RunFolderTest, AnEarlierRunsOutputsAreRefusedAndKeptUnlessOverwrite) {
  {
    auto run = RunFolder::Claim(out_, "fly", false);
    ASSERT_TRUE(run) << run.error().message;
    fs::create_directories(fs::path(out_) / "store");
    std::ofstream(fs::path(out_) / "store" / "catalog.sqlite") << "the first run's catalog";
    std::ofstream(fs::path(out_) / "events.jsonl") << "{}\n";
  }
  auto again = RunFolder::Claim(out_, "fly", false);
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find(out_ + ": the output folder holds the outputs of an "
                                              "earlier run (`fly` started "),
            std::string::npos)
      << again.error().message;
  EXPECT_NE(again.error().message.find("--overwrite"), std::string::npos);
  EXPECT_EQ(Read(fs::path(out_) / "store" / "catalog.sqlite"), "the first run's catalog");

  auto fresh = RunFolder::Claim(out_, "sim", true);
  ASSERT_TRUE(fresh) << fresh.error().message;
  EXPECT_FALSE(fs::exists(fs::path(out_) / "store"));
  EXPECT_FALSE(fs::exists(fs::path(out_) / "events.jsonl"));
  EXPECT_NE(Read(fs::path(out_) / RunFolder::kMarkerName).find("command: sim\n"),
            std::string::npos);
}

TEST_F(RunFolderTest, AFolderThatIsNotARunFolderIsNeverDeleted) {
  fs::create_directories(fs::path(out_) / "thesis");
  std::ofstream(fs::path(out_) / "thesis" / "chapter1.tex") << "years of work";
  for (const bool overwrite : {false, true}) {
    auto run = RunFolder::Claim(out_, "fly", overwrite);
    ASSERT_FALSE(run) << "overwrite " << overwrite;
    EXPECT_NE(run.error().message.find(out_ + ": the output folder holds other things (\"thesis\") "
                                              "and is not an aeroasis run folder"),
              std::string::npos)
        << run.error().message;
    EXPECT_EQ(Read(fs::path(out_) / "thesis" / "chapter1.tex"), "years of work");
    EXPECT_FALSE(fs::exists(fs::path(out_) / RunFolder::kLockName));
  }
  std::ofstream(dir_ / "a-file") << "x";
  auto file = RunFolder::Claim((dir_ / "a-file").string(), "fly", true);
  ASSERT_FALSE(file);
  EXPECT_NE(file.error().message.find("expected an output folder, got a file"), std::string::npos);
}

TEST_F(RunFolderTest, AFolderInUseByARunningProcessIsRefusedEvenWithOverwrite) {
  auto running = RunFolder::Claim(out_, "fly", false);
  ASSERT_TRUE(running) << running.error().message;
  std::ofstream(fs::path(out_) / "events.jsonl") << "being written\n";
  // flock(2) locks belong to an open file, so a second claim here conflicts like another
  // process's would.
  for (const bool overwrite : {false, true}) {
    auto second = RunFolder::Claim(out_, "fly", overwrite);
    ASSERT_FALSE(second);
    EXPECT_NE(second.error().message.find(out_ + ": the output folder is in use by another "
                                                 "running aeroasis"),
              std::string::npos)
        << second.error().message;
  }
  EXPECT_EQ(Read(fs::path(out_) / "events.jsonl"), "being written\n");
}

}  // namespace
}  // namespace aeroasis
