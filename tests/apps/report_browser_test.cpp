// The reports as a person sees them: rendered in headless Chromium (Debian package `chromium`,
// installed by scripts/deps.sh). Each test checks the page's DOM has every section and that the
// screenshot shows the figures: the map area is not blank, and the tracks, the background raster
// and the plotted lines are there in their colours. Without chromium the tests skip locally and
// fail under CI=true (like tests that need ../shared/data).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "aeroasis/vehicle/image_io.hpp"
#include "common/run_cli.hpp"
#include "common/shared_data.hpp"
#include "common/temp_dir.hpp"
#include "report/sample_report.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

using Shell = testing::CliRun;
using testing::RunShell;

bool ChromiumInstalled() { return std::system("command -v chromium >/dev/null 2>&1") == 0; }

#define AEROASIS_REQUIRE_CHROMIUM()                                                        \
  do {                                                                                     \
    if (!ChromiumInstalled()) {                                                            \
      if (::aeroasis::testing::RunningInCi()) {                                            \
        FAIL() << "chromium is not installed (Debian package chromium, scripts/deps.sh): " \
                  "the report cannot be checked in a browser";                             \
      }                                                                                    \
      GTEST_SKIP() << "chromium not installed: the report is not checked in a browser";    \
    }                                                                                      \
  } while (0)

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Chromium's log without the D-Bus complaints of a machine without a session bus.
std::string LogTail(const fs::path& log) {
  std::istringstream in(ReadText(log));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    if (line.find("dbus") == std::string::npos) lines.push_back(line);
  }
  std::string tail;
  for (std::size_t i = lines.size() > 15 ? lines.size() - 15 : 0; i < lines.size(); ++i) {
    tail += "  " + lines[i] + "\n";
  }
  return tail;
}

struct Rect {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};

// A page rendered by headless Chromium at a fixed window size, one pixel per CSS pixel.
class BrowserTest : public ::testing::Test {
 protected:
  static constexpr int kWindowW = 1200;
  static constexpr int kWindowH = 3000;

  void TearDown() override {
    if (HasFailure()) {
      std::printf("kept for inspection: %s\n", dir_.c_str());
      temp_.Keep();
    }
  }

  // Runs chromium on `page` with `mode` (--dump-dom or --screenshot=...): bounded by `timeout`,
  // with a profile of its own; a failure says what happened and shows chromium's log.
  ::testing::AssertionResult Chromium(const fs::path& page, const std::string& mode,
                                      std::string* stdout_text = nullptr) {
    const fs::path log = dir_ / "chromium.log";
    const std::string command =
        "timeout 60 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars "
        "--no-first-run --disable-extensions --force-device-scale-factor=1 --user-data-dir='" +
        (dir_ / "profile").string() + "' --window-size=" + std::to_string(kWindowW) + "," +
        std::to_string(kWindowH) + " " + mode + " 'file://" + fs::absolute(page).string() +
        "' 2>'" + log.string() + "'";
    const Shell r = RunShell(command);
    if (r.exit_code != 0) {
      return ::testing::AssertionFailure()
             << "chromium " << mode << " on " << page << " exited with " << r.exit_code
             << (r.exit_code == 124 ? " (timed out after 60 s)" : "") << "; its log:\n"
             << LogTail(log);
    }
    if (stdout_text) *stdout_text = r.output;
    return ::testing::AssertionSuccess();
  }

  // The rendered DOM, and for each section the box of its first figure's drawing (CSS pixels),
  // measured by a copy of the page with a measuring script added (the report itself has none).
  ::testing::AssertionResult RenderDom(const fs::path& page, std::string* dom,
                                       std::map<std::string, Rect>* boxes) {
    std::string html = ReadText(page);
    const std::size_t body_end = html.rfind("</body>");
    if (body_end == std::string::npos) return ::testing::AssertionFailure() << "no </body>";
    html.insert(body_end,
                "<script>for(const s of document.querySelectorAll('section')){"
                "const f=s.querySelector('figure');if(!f)continue;"
                "const r=(f.querySelector('svg')||f).getBoundingClientRect();"
                "s.setAttribute('data-box',[r.left,r.top,r.width,r.height].map(Math.round)"
                ".join(','));}</script>");
    const fs::path measured = dir_ / "measured.html";
    std::ofstream(measured, std::ios::binary) << html;
    auto ok = Chromium(measured, "--dump-dom", dom);
    if (!ok) return ok;
    const std::regex box(
        R"re(<section id="([a-z0-9_-]+)" data-box="(-?\d+),(-?\d+),(\d+),(\d+)")re");
    for (auto it = std::sregex_iterator(dom->begin(), dom->end(), box);
         it != std::sregex_iterator(); ++it) {
      (*boxes)[(*it)[1]] = {std::stoi((*it)[2]), std::stoi((*it)[3]), std::stoi((*it)[4]),
                            std::stoi((*it)[5])};
    }
    return ::testing::AssertionSuccess();
  }

  ::testing::AssertionResult Screenshot(const fs::path& page, Image* shot) {
    const fs::path png = dir_ / (page.stem().string() + ".png");
    auto ok = Chromium(page, "--screenshot=" + png.string());
    if (!ok) return ok;
    auto image = ReadImageFile(png.string());
    if (!image) return ::testing::AssertionFailure() << "screenshot: " << image.error().message;
    if (image->channels != 3 || image->width != kWindowW || image->height != kWindowH) {
      return ::testing::AssertionFailure()
             << "screenshot is " << image->width << "x" << image->height << "x" << image->channels
             << ", expected " << kWindowW << "x" << kWindowH << "x3";
    }
    *shot = std::move(*image);
    return ::testing::AssertionSuccess();
  }

  testing::UniqueTempDir temp_{"browser"};
  fs::path dir_ = temp_.path();
};

// What is drawn inside a box of the screenshot.
struct Ink {
  double non_white = 0;   // fraction of pixels that are not near-white
  double grey_sigma = 0;  // standard deviation of brightness
  int count = 0;          // pixels within 40 (per channel) of the colour asked for
};

Ink Measure(const Image& shot, const Rect& box, const std::string& css_colour = "#000000") {
  const int r = std::stoi(css_colour.substr(1, 2), nullptr, 16);
  const int g = std::stoi(css_colour.substr(3, 2), nullptr, 16);
  const int b = std::stoi(css_colour.substr(5, 2), nullptr, 16);
  Ink ink;
  double sum = 0;
  double sum2 = 0;
  int n = 0;
  int non_white = 0;
  for (int y = std::max(0, box.y); y < std::min(shot.height, box.y + box.height); ++y) {
    for (int x = std::max(0, box.x); x < std::min(shot.width, box.x + box.width); ++x) {
      const int pb = shot.at(x, y, 0);
      const int pg = shot.at(x, y, 1);
      const int pr = shot.at(x, y, 2);
      const double grey = (pb + pg + pr) / 3.0;
      sum += grey;
      sum2 += grey * grey;
      ++n;
      if (std::min({pb, pg, pr}) < 235) ++non_white;
      if (std::abs(pb - b) <= 40 && std::abs(pg - g) <= 40 && std::abs(pr - r) <= 40) ++ink.count;
    }
  }
  if (n > 0) {
    ink.non_white = static_cast<double>(non_white) / n;
    ink.grey_sigma = std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
  }
  return ink;
}

std::string Describe(const Ink& ink) {
  return "non-white " + std::to_string(ink.non_white) + ", brightness sigma " +
         std::to_string(ink.grey_sigma) + ", pixels of the colour " + std::to_string(ink.count);
}

TEST_F(BrowserTest, EveryFigureKindRendersInChromium) {
  AEROASIS_REQUIRE_CHROMIUM();
  const fs::path page = dir_ / "report.html";
  ASSERT_TRUE(testing::SampleMissionReport().Write(page.string()));

  std::string dom;
  std::map<std::string, Rect> boxes;
  ASSERT_TRUE(RenderDom(page, &dom, &boxes));
  for (const std::string id : {"summary", "map", "plan", "energy", "storage", "downlink"}) {
    EXPECT_NE(dom.find("<section id=\"" + id + "\""), std::string::npos) << id;
  }
  EXPECT_NE(dom.find("<h2>Downlink manifest</h2>"), std::string::npos);
  EXPECT_NE(dom.find("signature \"lake\" &amp; map"), std::string::npos);  // a text node
  for (const std::string id : {"map", "plan", "energy", "storage", "downlink"}) {
    ASSERT_TRUE(boxes.count(id)) << "no figure measured in section " << id;
    EXPECT_GT(boxes[id].width, 300) << id;
    EXPECT_GT(boxes[id].height, 100) << id;
    EXPECT_LE(boxes[id].y + boxes[id].height, kWindowH) << id << " is below the screenshot";
  }

  Image shot;
  ASSERT_TRUE(Screenshot(page, &shot));
  const Ink map = Measure(shot, boxes["map"], "#c8a05a");  // the sand raster, BGR (90,160,200)
  EXPECT_GT(map.non_white, 0.5) << "map: " << Describe(map);
  EXPECT_GT(map.grey_sigma, 10) << "map: " << Describe(map);
  EXPECT_GT(map.count, boxes["map"].width * boxes["map"].height / 4)
      << "the background raster is not drawn: " << Describe(map);
  const Ink flown = Measure(shot, boxes["map"], report_colour::kFlown);
  EXPECT_GT(flown.count, 300) << "the flown track is not drawn: " << Describe(flown);

  const Ink plan = Measure(shot, boxes["plan"], StateColour("traverse"));
  EXPECT_GT(plan.count, 1000) << "the activity bars are not drawn: " << Describe(plan);
  const Ink energy = Measure(shot, boxes["energy"], report_colour::kGps);
  EXPECT_GT(energy.count, 300) << "the energy line is not drawn: " << Describe(energy);
  const Ink storage = Measure(shot, boxes["storage"], "#6a3d9a");
  EXPECT_GT(storage.count, 200) << "the storage steps are not drawn: " << Describe(storage);
  const Ink table = Measure(shot, boxes["downlink"]);
  EXPECT_GT(table.non_white, 0.02) << "the manifest is blank: " << Describe(table);
}

TEST_F(BrowserTest, ReplayReportOfASimulatedFlightRendersInChromium) {
  AEROASIS_REQUIRE_CHROMIUM();
  const fs::path flight = dir_ / "flight";
  const fs::path out = dir_ / "replay";
  const Shell sim = RunShell(std::string(AEROASIS_CLI_PATH) + " sim --duration 120 --out '" +
                             flight.string() + "' 2>&1");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const Shell replay = RunShell(std::string(AEROASIS_CLI_PATH) + " replay '" + flight.string() +
                                "' --quiet --out '" + out.string() + "' 2>&1");
  ASSERT_EQ(replay.exit_code, 0) << replay.output;
  const fs::path page = out / "report.html";
  ASSERT_TRUE(fs::exists(page)) << replay.output;

  std::string dom;
  std::map<std::string, Rect> boxes;
  ASSERT_TRUE(RenderDom(page, &dom, &boxes));
  for (const std::string id : {"summary", "map", "error", "frames", "details"}) {
    EXPECT_NE(dom.find("<section id=\"" + id + "\""), std::string::npos) << id;
  }
  EXPECT_NE(dom.find("<dt>mean error, smoothed</dt>"), std::string::npos);
  ASSERT_TRUE(boxes.count("map") && boxes.count("error"));

  Image shot;
  ASSERT_TRUE(Screenshot(page, &shot));
  const Ink map = Measure(shot, boxes["map"]);
  EXPECT_GT(map.grey_sigma, 5) << "the map is blank: " << Describe(map);
  const Ink gps = Measure(shot, boxes["map"], report_colour::kGps);
  EXPECT_GT(gps.count, 100) << "the GPS track is not drawn: " << Describe(gps);
  const Ink tracked = Measure(shot, boxes["map"], StateColour("tracked"));
  EXPECT_GT(tracked.count, 50) << "no frame dots: " << Describe(tracked);
  const Ink error = Measure(shot, boxes["error"], report_colour::kGps);
  EXPECT_GT(error.count, 200) << "the error plot is blank: " << Describe(error);
}

// The mission report as a person opens it: the map over the terrain with the flown track, the
// plan's Gantt chart and the energy timeline are drawn, and every section is there.
TEST_F(BrowserTest, FlyReportRendersInChromium) {
  AEROASIS_REQUIRE_CHROMIUM();
  const fs::path out = dir_ / "fly";
  const Shell fly = RunShell(std::string(AEROASIS_CLI_PATH) + " fly --duration 600 --out '" +
                             out.string() + "' 2>&1");
  ASSERT_EQ(fly.exit_code, 0) << fly.output;
  const fs::path page = out / "report.html";
  ASSERT_TRUE(fs::exists(page)) << fly.output;

  std::string dom;
  std::map<std::string, Rect> boxes;
  ASSERT_TRUE(RenderDom(page, &dom, &boxes));
  for (const std::string id : {"summary", "map", "plan", "energy", "storage", "downlink"}) {
    EXPECT_NE(dom.find("<section id=\"" + id + "\""), std::string::npos) << id;
  }
  EXPECT_NE(dom.find("ground-goal-1"), std::string::npos);
  ASSERT_TRUE(boxes.count("map") && boxes.count("plan") && boxes.count("energy"));

  Image shot;
  ASSERT_TRUE(Screenshot(page, &shot));
  const Ink map = Measure(shot, boxes["map"]);
  EXPECT_GT(map.grey_sigma, 5) << "the map is blank: " << Describe(map);
  // The estimate is drawn over the flown track and follows it within metres: the flown track
  // shows at its flanks.
  const Ink flown = Measure(shot, boxes["map"], report_colour::kFlown);
  EXPECT_GT(flown.count, 20) << "the flown track is not drawn: " << Describe(flown);
  for (const char* id : {"plan", "energy"}) {
    ASSERT_LE(boxes[id].y + boxes[id].height, kWindowH) << id << " is below the screenshot";
  }
  const Ink plan = Measure(shot, boxes["plan"]);
  EXPECT_GT(plan.non_white, 0.02) << "the plan chart is blank: " << Describe(plan);
  const Ink energy = Measure(shot, boxes["energy"], report_colour::kFlown);
  EXPECT_GT(energy.count, 50) << "the energy timeline is blank: " << Describe(energy);
}

}  // namespace
}  // namespace aeroasis
