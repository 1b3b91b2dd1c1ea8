// `aeroasis uplink keygen|sign|verify` and `aeroasis fly --uplink`, asserted from what they write:
// a valid goal message is received like a ground goal; a forged, a replayed and a wrong-key one
// are fault events naming the file and the reason, and change nothing.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/mission_events.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;
using testing::ReadEvents;
using testing::RunCli;

std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
}

class UplinkCliTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  void Keygen(const std::string& name, const std::string& mission = "field-demo") {
    const auto run = RunCli("uplink keygen --mission " + mission + " --out " + P(name));
    ASSERT_EQ(run.exit_code, 0) << run.output;
  }
  void Sign(const std::string& key, int seq, double at, const std::string& payload,
            const std::string& out) {
    const auto run =
        RunCli("uplink sign --key " + P(key + "/uplink.key") + " --seq " + std::to_string(seq) +
               " --at " + std::to_string(at) + " " + P(payload) + " --out " + P(out));
    ASSERT_EQ(run.exit_code, 0) << run.output;
  }

  testing::UniqueTempDir temp_{"uplink_cli"};
  fs::path dir_ = temp_.path();
};

constexpr const char* kGoal =
    "goals:\n  - {id: uplinked-1, lat_deg: 34.601, lon_deg: -117.379, priority: 8}\n";

TEST_F(UplinkCliTest, KeygenSignVerifyAndEveryBadInputNamesTheFileAndField) {
  Keygen("ground");
  struct stat st {};
  ASSERT_EQ(::stat(P("ground/uplink.key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  // keygen never replaces a key.
  const std::string key_before = ReadText(P("ground/uplink.key"));
  EXPECT_NE(RunCli("uplink keygen --mission field-demo --out " + P("ground")).exit_code, 0);
  EXPECT_EQ(ReadText(P("ground/uplink.key")), key_before);

  WriteText(P("goal.yaml"), kGoal);
  Sign("ground", 1, 30, "goal.yaml", "msgs/001.msg");
  auto ok = RunCli("uplink verify --key " + P("ground/uplink.pub") + " " + P("msgs/001.msg"));
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_NE(ok.output.find("authentic: mission field-demo, sequence 1"), std::string::npos)
      << ok.output;
  // A flipped payload byte: verify says tampered and exits non-zero.
  std::string tampered = ReadText(P("msgs/001.msg"));
  tampered[tampered.find("priority: 8")] = 'q';
  WriteText(P("tampered.msg"), tampered);
  auto bad = RunCli("uplink verify --key " + P("ground/uplink.pub") + " " + P("tampered.msg"));
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("rejected (tampered): " + P("tampered.msg")), std::string::npos)
      << bad.output;

  const std::string sign = "uplink sign --key " + P("ground/uplink.key") + " ";
  const auto expect_refused = [&](const std::string& args, const std::string& says) {
    const auto run = RunCli(sign + args);
    EXPECT_NE(run.exit_code, 0) << args;
    EXPECT_NE(run.output.find(says), std::string::npos) << args << "\n" << run.output;
  };
  expect_refused("--seq -1 " + P("goal.yaml") + " --out " + P("x.msg"), "--seq: expected");
  expect_refused("--seq 0 " + P("goal.yaml") + " --out " + P("x.msg"), "--seq: expected");
  expect_refused("--seq 2 --at nan " + P("goal.yaml") + " --out " + P("x.msg"), "--at: expected");
  WriteText(P("bad.yaml"), "goals:\n  - {id: a, lat_deg: 100, lon_deg: 0, priority: 1}\n");
  expect_refused("--seq 2 " + P("bad.yaml") + " --out " + P("x.msg"),
                 P("bad.yaml") + ": goals[0].lat_deg");
  WriteText(P("neither.yaml"), "reboot: now\n");
  expect_refused("--seq 2 " + P("neither.yaml") + " --out " + P("x.msg"),
                 "expected a goal file (goals:) or a withdrawal (withdraw:)");
  expect_refused("--seq 2 " + P("goal.yaml") + " --out " + P("msgs/001.msg"), "already exists");
  EXPECT_FALSE(fs::exists(P("x.msg")));
  // A secret key others can read is refused.
  ASSERT_EQ(::chmod(P("ground/uplink.key").c_str(), 0644), 0);
  expect_refused("--seq 2 " + P("goal.yaml") + " --out " + P("x.msg"), "permissions");
}

// A short field-demo flight (90 s of mission) with an uplink folder holding a valid goal, a
// replayed copy of it, a forged message (the ground's content, another key's signature), one
// signed with another key, and a withdrawal of the uplinked goal.
TEST_F(UplinkCliTest, FlyReceivesTheValidGoalAndRejectsForgedReplayedAndForeignMessages) {
  Keygen("ground");
  Keygen("attacker");
  WriteText(P("goal.yaml"), kGoal);
  WriteText(P("other.yaml"),
            "goals:\n  - {id: injected, lat_deg: 34.6, lon_deg: -117.37, priority: 50}\n");
  Sign("ground", 1, 30, "goal.yaml", "msgs/a-goal.msg");
  fs::copy_file(P("msgs/a-goal.msg"), P("msgs/b-replayed.msg"));
  // Forged: the ground's own message for sequence 2 with a signature from the attacker's key.
  Sign("ground", 2, 40, "other.yaml", "genuine-2.msg");
  Sign("attacker", 2, 40, "other.yaml", "attacker-2.msg");
  const std::string genuine = ReadText(P("genuine-2.msg"));
  const std::string theirs = ReadText(P("attacker-2.msg"));
  WriteText(P("msgs/c-forged.msg"), genuine.substr(0, genuine.find("signature: ")) +
                                        theirs.substr(theirs.find("signature: ")));
  fs::copy_file(P("attacker-2.msg"), P("msgs/d-wrong-key.msg"));
  WriteText(P("withdraw.yaml"), "withdraw:\n  - {id: uplinked-1, reason: \"not needed\"}\n");
  Sign("ground", 3, 60, "withdraw.yaml", "msgs/e-withdraw.msg");

  const fs::path out = dir_ / "out";
  const std::string uplink = " --uplink " + P("msgs") + " --uplink-key " + P("ground/uplink.pub") +
                             " --uplink-state " + P("window.state");
  const auto run = RunCli("fly --duration 90 --out " + out.string() + uplink);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto events = ReadEvents(out / "events.jsonl");
  int received = 0, injected = 0;
  std::map<std::string, std::string> rejected;  // file name -> rejection
  bool withdrawn = false;
  for (const auto& e : events) {
    if (e["type"] == "goal_received" && e["id"] == "uplinked-1") {
      ++received;
      EXPECT_EQ(e["origin"], "ground");
      EXPECT_GE(e["t"].get<double>(), 30.0);
      EXPECT_LT(e["t"].get<double>(), 31.0);
    }
    if (e["type"] == "goal_received" && e["id"] == "injected") ++injected;
    if (e["type"] == "fault" && e["what"] == "uplink rejected") {
      rejected[fs::path(e["file"].get<std::string>()).filename().string()] = e["rejection"];
      EXPECT_NE(e["reason"].get<std::string>().find(e["file"].get<std::string>()),
                std::string::npos)
          << e.dump();
    }
    if (e["type"] == "observation_state" && e["id"] == "uplinked-1" && e["to"] == "withdrawn") {
      withdrawn = true;
    }
  }
  EXPECT_EQ(received, 1);
  EXPECT_EQ(injected, 0);
  const std::map<std::string, std::string> expected = {
      {"b-replayed.msg", "replayed"}, {"c-forged.msg", "forged"}, {"d-wrong-key.msg", "wrong key"}};
  EXPECT_EQ(rejected, expected);
  EXPECT_TRUE(withdrawn);
  // The window on disk: 1 and 3 spent, 2 still free (the forged one did not spend it).
  const std::string state = ReadText(P("window.state"));
  EXPECT_NE(state.find("highest_accepted: 3\nrecent_accepted: 1,3\n"), std::string::npos) << state;
  const auto summary = nlohmann::json::parse(ReadText(out / "summary.json"));
  bool summarized = false;
  for (const auto& g : summary["goals"]) {
    if (g["id"] == "uplinked-1") summarized = g["state"] == "withdrawn";
    EXPECT_NE(g["id"], "injected");
  }
  EXPECT_TRUE(summarized) << summary["goals"].dump();

  // The next flight keeps the window (the aerobot's state outlives a run): the same folder again
  // is all rejected, and the goal is not received a second time.
  const auto again = RunCli("fly --duration 65 --out " + P("out-again") + uplink);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  std::map<std::string, std::string> second;
  for (const auto& e : ReadEvents(dir_ / "out-again" / "events.jsonl")) {
    EXPECT_FALSE(e["type"] == "goal_received" && e["id"] == "uplinked-1") << e.dump();
    EXPECT_NE(e["type"], "uplink") << e.dump();
    if (e["type"] == "fault" && e["what"] == "uplink rejected") {
      second[fs::path(e["file"].get<std::string>()).filename().string()] = e["rejection"];
    }
  }
  const std::map<std::string, std::string> all_rejected = {{"a-goal.msg", "replayed"},
                                                           {"b-replayed.msg", "replayed"},
                                                           {"c-forged.msg", "forged"},
                                                           {"d-wrong-key.msg", "wrong key"},
                                                           {"e-withdraw.msg", "replayed"}};
  EXPECT_EQ(second, all_rejected);
}

TEST_F(UplinkCliTest, FlyRefusesAKeyForAnotherMissionAndACorruptWindowState) {
  Keygen("titan", "titan-huygens");
  fs::create_directories(P("msgs"));
  auto run = RunCli("fly --duration 5 --out " + P("out") + " --uplink " + P("msgs") +
                    " --uplink-key " + P("titan/uplink.pub"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("mission: expected field-demo"), std::string::npos) << run.output;
  Keygen("ground");
  WriteText(P("corrupt.state"), "aeroasis-uplink-window 1\ngarbage\n");
  run = RunCli("fly --duration 5 --out " + P("out") + " --uplink " + P("msgs") + " --uplink-key " +
               P("ground/uplink.pub") + " --uplink-state " + P("corrupt.state"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find(P("corrupt.state") + ": mission"), std::string::npos) << run.output;
  EXPECT_EQ(ReadText(P("corrupt.state")), "aeroasis-uplink-window 1\ngarbage\n");
  run = RunCli("fly --duration 5 --out " + P("out2") + " --uplink " + P("no-such-folder") +
               " --uplink-key " + P("ground/uplink.pub"));
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("no-such-folder: --uplink: expected a folder"), std::string::npos)
      << run.output;
  // --uplink without its key is a usage error.
  EXPECT_NE(RunCli("fly --duration 5 --out " + P("out3") + " --uplink " + P("msgs")).exit_code, 0);
}

}  // namespace
}  // namespace aeroasis
