#pragma once
// A unique temporary campaign folder per test, and summaries written as `aeroasis fly` writes them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "aeroasis/campaign/layout.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis::testing {

class CampaignFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_.scenario = "field-demo";
    spec_.scenario_name = "field-demo";
    spec_.first_seed = 5;
    spec_.runs = 3;
  }

  // The summary.json of `task` with the given outcome (the fields a fly summary has that the
  // campaign reads, plus a wall time that must never reach campaign.json).
  void WriteSummary(const campaign::CampaignTask& task, double science_value, int goals,
                    int reserve_violations = 0) {
    WriteSummaryIn(dir_, task, science_value, goals, 1.5, reserve_violations);
  }
  void WriteSummaryIn(const std::filesystem::path& dir, const campaign::CampaignTask& task,
                      double science_value, int goals, double wall_s = 1.5,
                      int reserve_violations = 0) {
    std::filesystem::create_directories(campaign::RunDir(dir, task));
    const nlohmann::json j = {{"scenario", spec_.scenario_name},
                              {"seed", task.seed},
                              {"policy", task.policy},
                              {"science_value", science_value},
                              {"goals_achieved", goals},
                              {"wall_s", wall_s},
                              {"reserve_violations", reserve_violations}};
    std::ofstream(campaign::SummaryPath(dir, task)) << j.dump(2);
  }

  testing::UniqueTempDir temp_{"campaign"};
  std::filesystem::path dir_ = temp_.path();
  campaign::CampaignSpec spec_;
};

}  // namespace aeroasis::testing
