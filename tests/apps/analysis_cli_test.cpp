// `aeroasis signatures learn` and `aeroasis analyze` as a user runs them, on small images the test
// draws itself: the signature file, the results CSV, a corrupt image reported by name and skipped,
// and a bad signature file rejected with its field.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/core/random.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

using RunResult = testing::CliRun;
using testing::RunCli;

std::vector<std::string> Lines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// 96x96 grey images of three kinds: stripes, dark blobs on bright ground, fine noise.
Image Draw(const std::string& kind, int seed) {
  Rng rng(static_cast<std::uint64_t>(seed) * 7919 + kind.size());
  Image img;
  img.width = img.height = 96;
  img.channels = 1;
  img.pixels.resize(96 * 96);
  const double phase = rng.Uniform(0, 6.28), angle = rng.Uniform(0, 3.14);
  const double bx = rng.Uniform(30, 66), by = rng.Uniform(30, 66);
  for (int y = 0; y < 96; ++y) {
    for (int x = 0; x < 96; ++x) {
      double v = 0;
      if (kind == "stripes") {
        v = 128 + 70 * std::sin(0.6 * (x * std::cos(angle) + y * std::sin(angle)) + phase);
      } else if (kind == "blobs") {
        const double d = std::hypot(x - bx, y - by);
        v = d < 20 ? 50 : 190;
      } else {
        v = 128;
      }
      v += rng.Normal(0, kind == "noise" ? 40 : 6);
      img.pixels[static_cast<std::size_t>(y) * 96 + x] =
          static_cast<std::uint8_t>(std::clamp(v, 5.0, 250.0));
    }
  }
  return img;
}

class AnalysisCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_ / "images");
    std::ofstream labels(dir_ / "labels.csv");
    labels << "filename,class_id,class_name,source_observation\n";
    int id = 0;
    for (const std::string kind : {"stripes", "blobs", "noise"}) {
      for (int i = 0; i < 6; ++i) {
        const std::string name = kind + "_" + std::to_string(i) + ".png";
        ASSERT_TRUE(WriteImageFile(Draw(kind, i), (dir_ / "images" / name).string()));
        labels << name << "," << id << "," << kind << ",obs_" << kind << "_" << (i % 3) << "\n";
      }
      ++id;
    }
  }
  testing::UniqueTempDir temp_{"analysis_cli"};
  fs::path dir_ = temp_.path();
};

TEST_F(AnalysisCliTest, LearnWritesOneEditableSignaturePerClassAndAnalyzeUsesThem) {
  const std::string sigs = (dir_ / "sigs.yaml").string();
  const RunResult learn = RunCli("signatures learn --examples " + (dir_ / "labels.csv").string() +
                                 " --images " + (dir_ / "images").string() + " --out " + sigs);
  ASSERT_EQ(learn.exit_code, 0) << learn.output;
  std::stringstream yaml;
  yaml << std::ifstream(sigs).rdbuf();
  for (const char* name : {"name: \"stripes\"", "name: \"blobs\"", "name: \"noise\""}) {
    EXPECT_NE(yaml.str().find(name), std::string::npos) << name << "\n" << yaml.str();
  }
  EXPECT_NE(yaml.str().find("science_value:"), std::string::npos);

  // A corrupt image in the folder is reported by name and skipped.
  std::ofstream(dir_ / "images" / "broken.jpg") << "this is not a JPEG";
  const fs::path results = dir_ / "results.csv";
  const RunResult analyze =
      RunCli("analyze --signatures " + sigs + " --images " + (dir_ / "images").string() +
             " --labels " + (dir_ / "labels.csv").string() + " --out " + results.string());
  ASSERT_EQ(analyze.exit_code, 0) << analyze.output;
  EXPECT_NE(analyze.output.find("broken.jpg"), std::string::npos) << analyze.output;
  EXPECT_NE(analyze.output.find("balanced accuracy"), std::string::npos) << analyze.output;
  const std::vector<std::string> lines = Lines(results);
  ASSERT_EQ(lines.size(), 19u);  // header + 18 images, broken.jpg skipped
  EXPECT_EQ(lines[0], "filename,best_signature,match_score,novelty_score,bad_data,priority");
  int correct = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    std::stringstream row(lines[i]);
    std::vector<std::string> cells;
    for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
    ASSERT_EQ(cells.size(), 6u) << lines[i];
    EXPECT_EQ(cells[0].find("broken"), std::string::npos);
    const std::string kind = cells[0].substr(0, cells[0].find('_'));
    correct += cells[1] == kind;
    const double score = std::stod(cells[2]), novelty = std::stod(cells[3]);
    const double priority = std::stod(cells[5]);
    EXPECT_TRUE(score >= 0 && score <= 1 && novelty >= 0 && novelty <= 1) << lines[i];
    EXPECT_TRUE(cells[4] == "true" || cells[4] == "false") << lines[i];
    EXPECT_TRUE(priority >= 0 && priority <= 1) << lines[i];
  }
  EXPECT_GE(correct, 16) << "the training images themselves should mostly match their class";
}

TEST_F(AnalysisCliTest, ExcludedClassGetsNoSignature) {
  const std::string sigs = (dir_ / "sigs.yaml").string();
  const RunResult learn =
      RunCli("signatures learn --examples " + (dir_ / "labels.csv").string() + " --images " +
             (dir_ / "images").string() + " --exclude-class noise --out " + sigs);
  ASSERT_EQ(learn.exit_code, 0) << learn.output;
  std::stringstream yaml;
  yaml << std::ifstream(sigs).rdbuf();
  EXPECT_NE(yaml.str().find("name: \"stripes\""), std::string::npos);
  EXPECT_EQ(yaml.str().find("name: \"noise\""), std::string::npos);
}

TEST_F(AnalysisCliTest, LearnMeasuresWhetherTheTileModelHelpsAndAnalyzeLoadsIt) {
  // auto: the choice between hand-made and learned features is measured on grouped folds and
  // written into the file.
  const std::string chosen = (dir_ / "auto.yaml").string();
  const RunResult learn = RunCli("signatures learn --examples " + (dir_ / "labels.csv").string() +
                                 " --images " + (dir_ / "images").string() + " --out " + chosen);
  ASSERT_EQ(learn.exit_code, 0) << learn.output;
  std::stringstream auto_yaml;
  auto_yaml << std::ifstream(chosen).rdbuf();
  EXPECT_NE(auto_yaml.str().find("features chosen on 4 grouped folds of the examples"),
            std::string::npos)
      << auto_yaml.str();

  // both: the signatures may name the embedded model's outputs, and analyze finds the model
  // by the name in the file, with no flag.
  const std::string sigs = (dir_ / "both.yaml").string();
  const RunResult both =
      RunCli("signatures learn --features both --examples " + (dir_ / "labels.csv").string() +
             " --images " + (dir_ / "images").string() + " --out " + sigs);
  ASSERT_EQ(both.exit_code, 0) << both.output;
  std::stringstream yaml;
  yaml << std::ifstream(sigs).rdbuf();
  EXPECT_NE(yaml.str().find("tile_model: \"hirise-tiles\""), std::string::npos) << yaml.str();
  EXPECT_NE(yaml.str().find("{name: learned_s"), std::string::npos) << yaml.str();
  const fs::path results = dir_ / "results.csv";
  const RunResult analyze = RunCli("analyze --signatures " + sigs + " --images " +
                                   (dir_ / "images").string() + " --out " + results.string());
  ASSERT_EQ(analyze.exit_code, 0) << analyze.output;
  EXPECT_EQ(Lines(results).size(), 19u);

  const RunResult no_model =
      RunCli("signatures learn --tile-model no-such-model --features both --examples " +
             (dir_ / "labels.csv").string() + " --images " + (dir_ / "images").string() +
             " --out " + (dir_ / "x.yaml").string());
  EXPECT_EQ(no_model.exit_code, 2) << no_model.output;
  EXPECT_NE(no_model.output.find("no-such-model"), std::string::npos) << no_model.output;
  EXPECT_FALSE(fs::exists(dir_ / "x.yaml"));
}

TEST_F(AnalysisCliTest, BadSignatureFileIsRejectedNamingTheField) {
  const fs::path sigs = dir_ / "bad.yaml";
  std::ofstream(sigs) << "format_version: 1\nsignatures:\n  - name: x\n    description: d\n"
                         "    science_value: 2\n    model:\n      kind: gaussian\n"
                         "      features: [{name: grey_mean, center: 0.5, scale: 0.1}]\n";
  const RunResult r = RunCli("analyze --signatures " + sigs.string() + " --images " +
                             (dir_ / "images").string() + " --out " + (dir_ / "r.csv").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("bad.yaml: signatures[0].science_value"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "r.csv"));
}

}  // namespace
}  // namespace aeroasis
