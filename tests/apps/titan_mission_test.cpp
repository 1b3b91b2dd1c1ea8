// `aeroasis fly --scenario titan-huygens`: the paper's Figure 2 concept. No ground goal is at the
// lake, the drainage system or the dunes; onboard analysis must find them in the survey imagery
// and request them itself. Requests are scored against the generated terrain's true unit map.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "aeroasis/core/geodesy.hpp"
#include "aeroasis/mission/scenario.hpp"
#include "aeroasis/sim/terrain.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

// Fraction of the ground within radius_m of `centre` that is `unit`.
double UnitFractionAround(const Terrain& t, const Eigen::Vector2d& centre, TerrainUnit unit,
                          double radius_m) {
  int inside = 0, on_unit = 0;
  const double step = t.resolution_m();
  for (double de = -radius_m; de <= radius_m; de += step) {
    for (double dn = -radius_m; dn <= radius_m; dn += step) {
      if (de * de + dn * dn > radius_m * radius_m) continue;
      const Eigen::Vector2d p = centre + Eigen::Vector2d(de, dn);
      if (!t.Contains(p.x(), p.y())) continue;
      ++inside;
      on_unit += t.UnitAt(p.x(), p.y()) == unit ? 1 : 0;
    }
  }
  return inside > 0 ? static_cast<double>(on_unit) / inside : 0.0;
}

TEST(TitanHuygensMission, OnboardAnalysisFindsAtLeastTwoOfTheThreeSites) {
  const testing::UniqueTempDir tmp("fly_titan");
  const fs::path dir = tmp / "out";
  const testing::CliRun run = testing::RunCli("fly --scenario titan-huygens --out " + dir.string());
  ASSERT_EQ(run.exit_code, 0) << run.output;

  const Scenario scenario = LoadScenario("titan-huygens").value();
  const LocalFrame frame(scenario.origin, scenario.body);
  const Terrain terrain = MakeTerrain(scenario.terrain, frame, scenario.name).value();
  const std::map<std::string, TerrainUnit> sites = {{"lake", TerrainUnit::kLake},
                                                    {"channel", TerrainUnit::kChannel},
                                                    {"dunes", TerrainUnit::kDunes}};

  std::set<std::string> found;
  int site_requests = 0, on_unit = 0;
  std::string off_unit;
  std::ifstream in(dir / "events.jsonl");
  for (std::string line; std::getline(in, line);) {
    const auto e = nlohmann::json::parse(line);
    if (e["type"] != "opportunistic_request") continue;
    const std::string signature = e["signature"];
    const Eigen::Vector2d at =
        frame.ToEnu(GeoPoint{e["lat_deg"].get<double>(), e["lon_deg"].get<double>(), 0}).head<2>();
    const auto site = sites.find(signature);
    // A site is found when the request lies on its unit: a channel is a thin line, so some of the
    // ground around the request is enough; a lake or a dune field covers most of it.
    if (site != sites.end()) {
      const double fraction = UnitFractionAround(terrain, at, site->second, 300);
      const double needed = site->second == TerrainUnit::kChannel ? 0.05 : 0.5;
      ++site_requests;
      if (fraction >= needed) {
        found.insert(signature);
        ++on_unit;
      } else {
        off_unit += e.dump() + "\n";
      }
    }
  }
  EXPECT_GE(found.size(), 2u) << "sites found onboard: " << found.size() << " of 3";
  // Most requests for these units are really on them (a channel's edge can miss by a little).
  EXPECT_GE(3 * on_unit, 2 * site_requests) << "requests off their unit:\n" << off_unit;

  // The ground asked for more than fits: the planner chose, and what it flew kept the reserve.
  const auto summary = nlohmann::json::parse(std::ifstream(dir / "summary.json"));
  int ground = 0, ground_executed = 0, onboard_executed = 0;
  for (const auto& g : summary["goals"]) {
    if (g["origin"] == "ground") {
      ++ground;
      ground_executed += g["state"] == "executed" ? 1 : 0;
    } else if (g["state"] == "executed") {
      ++onboard_executed;
    }
  }
  EXPECT_EQ(ground, 8);
  EXPECT_LT(ground_executed, ground);
  EXPECT_GE(onboard_executed, 1);
}

}  // namespace
}  // namespace aeroasis
