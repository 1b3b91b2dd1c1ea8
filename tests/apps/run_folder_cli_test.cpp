// An output folder belongs to one run, as a user meets it: re-running `fly` or `sim` into a
// folder of an earlier run is refused and changes nothing; --overwrite starts clean; a folder
// that no aeroasis run made is never deleted; replay never writes over its own flight.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "aeroasis/data/product_store.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::RunCli;

class RunFolderCliTest : public ::testing::Test {
 protected:
  static std::string Read(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  static std::string StoreId(const fs::path& store) {
    auto opened = ProductStore::Open(store.string());
    EXPECT_TRUE(opened) << opened.error().message;
    return opened ? opened->store_id() : "";
  }
  testing::UniqueTempDir temp_{"run_folder_cli"};
  fs::path dir_ = temp_.path();
};

TEST_F(RunFolderCliTest, FlyIntoAnEarlierRunsFolderIsRefusedAndOverwriteStartsClean) {
  const fs::path out = dir_ / "mission";
  const std::string fly = "fly --duration 60 --seed 4 --out " + out.string();
  const CliRun first = RunCli(fly);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const std::string catalog = Read(out / "store" / "catalog.sqlite");
  const std::string events = Read(out / "events.jsonl");
  const std::string store_id = StoreId(out / "store");
  ASSERT_FALSE(events.empty());

  const CliRun again = RunCli(fly);
  EXPECT_NE(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find(out.string() + ": the output folder holds the outputs of an "
                                             "earlier run (`fly` started"),
            std::string::npos)
      << again.output;
  EXPECT_NE(again.output.find("--overwrite"), std::string::npos) << again.output;
  EXPECT_EQ(Read(out / "store" / "catalog.sqlite"), catalog) << "the old store is unchanged";
  EXPECT_EQ(Read(out / "events.jsonl"), events);

  std::ofstream(out / "left-over.txt") << "from the first run";
  const CliRun overwrite = RunCli(fly + " --overwrite");
  ASSERT_EQ(overwrite.exit_code, 0) << overwrite.output;
  EXPECT_FALSE(fs::exists(out / "left-over.txt")) << "--overwrite starts clean";
  EXPECT_NE(StoreId(out / "store"), store_id) << "a new store, not the old one reopened";
  EXPECT_EQ(Read(out / "events.jsonl"), events) << "the same mission as the first time";
}

TEST_F(RunFolderCliTest, FlyNeverDeletesAFolderThatNoRunMade) {
  const fs::path out = dir_ / "my-documents";
  fs::create_directories(out);
  std::ofstream(out / "notes.txt") << "keep me";
  for (const std::string extra : {"", " --overwrite"}) {
    const CliRun r = RunCli("fly --duration 30 --out " + out.string() + extra);
    EXPECT_NE(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(out.string() + ": the output folder holds other things"),
              std::string::npos)
        << r.output;
  }
  EXPECT_EQ(Read(out / "notes.txt"), "keep me");
  EXPECT_EQ(std::distance(fs::directory_iterator(out), fs::directory_iterator()), 1);
}

TEST_F(RunFolderCliTest, SimIsRefusedOverAnEarlierFlightAndReplayNeverWritesOverItsFlight) {
  const fs::path flight = dir_ / "flight";
  const std::string sim = "sim --duration 20 --out " + flight.string();
  ASSERT_EQ(RunCli(sim).exit_code, 0);
  const std::string poses = Read(flight / "poses.csv");
  const CliRun again = RunCli(sim);
  EXPECT_NE(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("holds the outputs of an earlier run (`sim` started"),
            std::string::npos)
      << again.output;
  EXPECT_EQ(Read(flight / "poses.csv"), poses);
  for (const std::string extra : {"", " --overwrite"}) {
    const CliRun replay = RunCli("replay " + flight.string() + " --out " + flight.string() + extra);
    EXPECT_NE(replay.exit_code, 0) << replay.output;
    EXPECT_NE(replay.output.find("the output folder holds the flight being replayed"),
              std::string::npos)
        << replay.output;
  }
  EXPECT_EQ(Read(flight / "poses.csv"), poses);
}

}  // namespace
}  // namespace aeroasis
