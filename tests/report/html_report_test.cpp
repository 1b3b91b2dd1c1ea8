// The report writer's output as bytes: sections, escaping, determinism, "no data" notes, and the
// embedded background. How it looks in a browser: report_browser_test.cpp.
#include "aeroasis/report/html_report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include "aeroasis/vehicle/image_io.hpp"
#include "common/temp_dir.hpp"
#include "report/sample_report.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

std::size_t Count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// An independent decoder (not the writer's), so a symmetric mistake cannot pass.
std::vector<std::uint8_t> DecodeBase64(const std::string& text) {
  const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::vector<std::uint8_t> out;
  std::uint32_t buffer = 0;
  int bits = 0;
  for (char c : text) {
    if (c == '=') break;
    const std::size_t v = alphabet.find(c);
    if (v == std::string::npos) {
      ADD_FAILURE() << "not base64: '" << c << "'";
      return {};
    }
    buffer = (buffer << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((buffer >> bits) & 0xFF));
    }
  }
  return out;
}

// The base64 payload of the first data URI of `mime` in the page.
std::string DataUriPayload(const std::string& html, const std::string& mime) {
  const std::string prefix = "data:" + mime + ";base64,";
  const std::size_t begin = html.find(prefix);
  if (begin == std::string::npos) return "";
  const std::size_t start = begin + prefix.size();
  const std::size_t end = html.find_first_of("'\"", start);
  return html.substr(start, end - start);
}

TEST(HtmlReport, HasEverySectionWithItsIdHeadingAndContentsLink) {
  const std::string html = testing::SampleMissionReport().Render();
  for (const auto& [id, heading] :
       std::vector<std::pair<std::string, std::string>>{{"summary", "Summary"},
                                                        {"map", "Map"},
                                                        {"plan", "Plan and observations"},
                                                        {"energy", "Energy"},
                                                        {"storage", "Storage"},
                                                        {"downlink", "Downlink manifest"}}) {
    EXPECT_NE(html.find("<section id=\"" + id + "\"><h2>" + heading + "</h2>"), std::string::npos)
        << id;
    EXPECT_NE(html.find("<a href=\"#" + id + "\">" + heading + "</a>"), std::string::npos) << id;
  }
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(html.substr(html.size() - 8), "</html>\n");
  // Self-contained: nothing to fetch, nothing to run.
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"),
            html.find("http://www.w3.org/2000/svg"));  // only the SVG namespace
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(Count(html, "<svg xmlns="), 5u);  // map, two Gantt charts, two plots
}

TEST(HtmlReport, EscapesMarkupInEveryKindOfLabel) {
  const std::string nasty = "a<b & \"c\" 'd'";
  const std::string escaped = "a&lt;b &amp; &quot;c&quot; &#39;d&#39;";
  EXPECT_EQ(EscapeHtml(nasty), escaped);

  HtmlReport report(nasty, nasty);
  MapFigure map;
  map.caption = nasty;
  map.polylines.push_back({nasty, "#000", false, 2, {{0, 0}, {100, 50}}});
  map.markers.push_back({{50, 20}, nasty, nasty, nasty, "", 6, 10});
  GanttChart gantt;
  gantt.caption = nasty;
  gantt.rows.push_back({nasty, {{0, 10, nasty, ""}}, {{5, nasty, ""}}});
  LinePlot plot;
  plot.caption = plot.x_label = plot.y_label = plot.y_unit = nasty;
  plot.series.push_back({nasty, "#000", false, false, false, {0, 1}, {1, 2}});
  plot.references.push_back({1.5, nasty, "#f00"});
  plot.intervals.push_back({0.2, 0.4, nasty, "#0f0"});
  report.AddSection("all", nasty)
      .Paragraph(nasty)
      .Summary({{nasty, nasty}})
      .Map(map)
      .Gantt(gantt)
      .Plot(plot)
      .AddTable({nasty, {nasty}, {{nasty}}})
      .BulletList({nasty})
      .Preformatted(nasty);
  const std::string html = report.Render();
  EXPECT_EQ(html.find(nasty), std::string::npos) << "a label went out unescaped";
  EXPECT_EQ(html.find("<b "), std::string::npos);
  EXPECT_GE(Count(html, escaped), 20u);
}

TEST(HtmlReport, SameInputGivesTheSameBytes) {
  const std::string first = testing::SampleMissionReport().Render();
  const std::string second = testing::SampleMissionReport().Render();
  EXPECT_EQ(first, second);

  const testing::UniqueTempDir tmp("html_report");
  const fs::path path = tmp / "determinism.html";
  ASSERT_TRUE(testing::SampleMissionReport().Write(path.string()));
  std::ifstream in(path, std::ios::binary);
  const std::string written((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(written, first);
  fs::remove(path);
  // Fixed formatting, outside the embedded image: no negative zero, no exponent notation.
  std::string text = first;
  const std::size_t data = text.find(";base64,");
  ASSERT_NE(data, std::string::npos);
  text.erase(data, text.find('\'', data) - data);
  EXPECT_FALSE(std::regex_search(text, std::regex("[^0-9.]-0(\\.0+)?[^0-9.]"))) << "negative zero";
  EXPECT_FALSE(std::regex_search(text, std::regex("[0-9]e[-+][0-9]"))) << "exponent notation";
}

TEST(HtmlReport, AFigureWithNothingToDrawSaysSoInsteadOfAnEmptyPlot) {
  MapFigure empty_map;
  empty_map.caption = "flown track";
  empty_map.polylines.push_back({"flown", "#000", false, 2, {}});
  LinePlot nan_plot;
  nan_plot.series.push_back({"energy",
                             "#000",
                             false,
                             false,
                             false,
                             {0, 1},
                             {std::nan(""), std::numeric_limits<double>::infinity()}});
  GanttChart no_spans;
  no_spans.rows.push_back({"goal-a", {}, {}});
  for (const std::string& html :
       {RenderMap(empty_map), RenderMap(MapFigure{}), RenderGantt(GanttChart{}),
        RenderGantt(no_spans), RenderPlot(LinePlot{}), RenderPlot(nan_plot), RenderTable(Table{}),
        RenderKeyValues({})}) {
    EXPECT_NE(html.find("class='nodata'>No data: "), std::string::npos) << html;
    EXPECT_EQ(html.find("<svg"), std::string::npos) << html;
  }
  EXPECT_NE(RenderMap(empty_map).find("<figcaption>flown track"), std::string::npos);
}

TEST(HtmlReport, Base64MatchesTheRfc4648Vectors) {
  const auto enc = [](const std::string& s) {
    return Base64Encode(std::vector<std::uint8_t>(s.begin(), s.end()));
  };
  EXPECT_EQ(enc(""), "");
  EXPECT_EQ(enc("f"), "Zg==");
  EXPECT_EQ(enc("fo"), "Zm8=");
  EXPECT_EQ(enc("foo"), "Zm9v");
  EXPECT_EQ(enc("foob"), "Zm9vYg==");
  EXPECT_EQ(enc("fooba"), "Zm9vYmE=");
  EXPECT_EQ(enc("foobar"), "Zm9vYmFy");
  EXPECT_EQ(Base64Encode({0xFF, 0xFE, 0x00}), "//4A");
}

TEST(HtmlReport, TheBackgroundIsEmbeddedAndDecodesToTheSamePixels) {
  constexpr int kW = 48;
  constexpr int kH = 36;
  const std::vector<std::uint8_t> raster = testing::SandRaster(kW, kH);
  auto png = EncodeRaster(kW, kH, 3, raster.data());
  ASSERT_TRUE(png) << png.error().message;
  MapFigure map;
  map.background = MapBackground{*png, 0, 480, 0, 360, "test raster"};
  const std::string html = RenderMap(map);
  const std::vector<std::uint8_t> embedded = DecodeBase64(DataUriPayload(html, "image/png"));
  ASSERT_EQ(embedded, *png) << "the embedded bytes are not the PNG given";
  EXPECT_NE(html.find("Background: test raster."), std::string::npos);

  // And the PNG holds the pixels (PNG is lossless).
  const testing::UniqueTempDir tmp("html_report");
  const fs::path path = tmp / "background.png";
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(embedded.data()),
             static_cast<std::streamsize>(embedded.size()));
  auto decoded = ReadImageFile(path.string());
  fs::remove(path);
  ASSERT_TRUE(decoded) << decoded.error().message;
  EXPECT_EQ(decoded->width, kW);
  EXPECT_EQ(decoded->height, kH);
  EXPECT_EQ(decoded->pixels, raster);

  // A JPEG is recognised by its bytes; bytes that are neither are not shown, and the caption
  // says so.
  auto jpeg = EncodeRaster(kW, kH, 3, raster.data(), 0, 85);
  ASSERT_TRUE(jpeg);
  map.background->encoded = *jpeg;
  EXPECT_EQ(DecodeBase64(DataUriPayload(RenderMap(map), "image/jpeg")), *jpeg);
  map.background->encoded = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(RenderMap(map).find("<image"), std::string::npos);
  map.polylines.push_back({"track", "#000", false, 2, {{0, 0}, {10, 10}}});
  EXPECT_NE(RenderMap(map).find("could not be shown"), std::string::npos);
}

TEST(HtmlReport, EncodeRasterShrinksLargeImagesAndRefusesBadOnes) {
  const std::vector<std::uint8_t> raster = testing::SandRaster(400, 100);
  auto small = EncodeRaster(400, 100, 3, raster.data(), 100);
  ASSERT_TRUE(small);
  const testing::UniqueTempDir tmp("html_report");
  const fs::path path = tmp / "small.png";
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(small->data()),
             static_cast<std::streamsize>(small->size()));
  auto decoded = ReadImageFile(path.string());
  fs::remove(path);
  ASSERT_TRUE(decoded);
  EXPECT_EQ(decoded->width, 100);
  EXPECT_EQ(decoded->height, 25);

  EXPECT_FALSE(EncodeRaster(0, 10, 3, raster.data()));
  EXPECT_FALSE(EncodeRaster(10, 10, 2, raster.data()));
  EXPECT_FALSE(EncodeRaster(10, 10, 3, nullptr));
  const auto bad = EncodeRaster(10, 10, 4, raster.data());
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("channels"), std::string::npos);
}

TEST(HtmlReport, StatesKeepOneColourEverywhere) {
  EXPECT_EQ(StateColour("executed"), StateColour("Executed"));
  EXPECT_EQ(StateColour("station_keep"), StateColour("station-keep"));
  EXPECT_EQ(StateColour("tracked"), "#1a9850");
  EXPECT_EQ(StateColour("some new state"), StateColour("some new state"));
  const std::vector<std::string> lifecycle = {"requested", "pending", "committed", "executing",
                                              "executed",  "failed",  "rescinded"};
  for (std::size_t i = 0; i < lifecycle.size(); ++i) {
    for (std::size_t j = i + 1; j < lifecycle.size(); ++j) {
      EXPECT_NE(StateColour(lifecycle[i]), StateColour(lifecycle[j]))
          << lifecycle[i] << " and " << lifecycle[j];
    }
  }
  // The Gantt chart and the map legend use the same colour for the same state.
  const std::string gantt = RenderGantt(testing::SampleLifecycles());
  const std::string map = RenderMap(testing::SampleMap(false));
  EXPECT_NE(gantt.find("fill='" + StateColour("executed") + "'"), std::string::npos);
  EXPECT_NE(map.find("fill='" + StateColour("executed") + "'"), std::string::npos);
}

TEST(HtmlReport, FiguresCarryTheirUnitsLegendsAndTooltips) {
  const std::string energy = RenderPlot(testing::SampleEnergy());
  EXPECT_NE(energy.find(">battery energy (Wh)</text>"), std::string::npos);
  EXPECT_NE(energy.find(">mission time (min)</text>"), std::string::npos);
  EXPECT_NE(energy.find("reserve</span>"), std::string::npos);
  EXPECT_EQ(Count(energy, "downlink window</span>"), 1u);  // one legend entry for both windows
  EXPECT_EQ(Count(energy, "<title>downlink window: "), 2u);

  const std::string lifecycles = RenderGantt(testing::SampleLifecycles());
  EXPECT_NE(lifecycles.find("mission time (min)"), std::string::npos);  // 60 min: minutes
  EXPECT_NE(lifecycles.find("<title>goal-a captured 12 m from the target</title>"),
            std::string::npos);
  EXPECT_NE(lifecycles.find("<title>goal-b: captured at 28.2 min</title>"), std::string::npos);
  GanttChart short_chart;
  short_chart.rows.push_back({"a", {{0, 90, "traverse", ""}}, {}});
  EXPECT_NE(RenderGantt(short_chart).find("mission time (s)"), std::string::npos);

  const std::string map = RenderMap(testing::SampleMap(false));
  EXPECT_NE(map.find(" m</text>"), std::string::npos);  // the scale bar
  EXPECT_NE(map.find("east (m)"), std::string::npos);
  EXPECT_NE(map.find("planned track</span>"), std::string::npos);
  EXPECT_NE(map.find("stroke-dasharray"), std::string::npos);  // the planned track is dashed
  EXPECT_NE(map.find("Dashed circles: tolerance on the ground."), std::string::npos);
  EXPECT_EQ(Count(map, "executed</span>"), 1u);

  const std::string table = RenderTable(testing::SampleManifest());
  EXPECT_NE(table.find("<td class='num'>48213</td>"), std::string::npos);
  EXPECT_NE(table.find("<td>goal-b image</td>"), std::string::npos);
}

TEST(HtmlReport, MapKeepsEqualScaleNorthUp) {
  // A 1000 m east-west line and a point 500 m north: the point is drawn above the line's middle,
  // half as far above it as the line is long.
  MapFigure map;
  map.polylines.push_back({"line", "#000", false, 2, {{0, 0}, {1000, 0}}});
  map.markers.push_back({{500, 500}, "p", "", "", "#f00", 5, 0});
  const std::string html = RenderMap(map);
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0, cx = 0, cy = 0;
  const std::size_t line_at = html.find("<polyline points='");
  ASSERT_NE(line_at, std::string::npos);
  ASSERT_EQ(
      std::sscanf(html.c_str() + line_at, "<polyline points='%lf,%lf %lf,%lf'", &x0, &y0, &x1, &y1),
      4);
  const std::size_t marker_at = html.rfind("<circle", html.find("fill='#f00'"));
  ASSERT_NE(marker_at, std::string::npos);
  ASSERT_EQ(std::sscanf(html.c_str() + marker_at, "<circle cx='%lf' cy='%lf'", &cx, &cy), 2);
  EXPECT_DOUBLE_EQ(y0, y1);
  EXPECT_GT(x1, x0);
  EXPECT_NEAR(cx, 0.5 * (x0 + x1), 0.2);
  EXPECT_LT(cy, y0);                           // north is up
  EXPECT_NEAR(y0 - cy, 0.5 * (x1 - x0), 0.3);  // equal scale
}

}  // namespace
}  // namespace aeroasis
