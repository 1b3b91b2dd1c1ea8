#pragma once
// A mission-like report with every kind of figure, made from numbers the tests choose: a map over
// a raster background with planned and flown tracks and goals, a Gantt chart of observation
// lifecycles and one of activities, energy and storage timelines, the downlink manifest, a
// summary and text.
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "aeroasis/report/html_report.hpp"

namespace aeroasis::testing {

// The background's colour: a sandy terrain, easy to find in a screenshot (BGR).
inline constexpr std::uint8_t kSandB = 90;
inline constexpr std::uint8_t kSandG = 160;
inline constexpr std::uint8_t kSandR = 200;

// A width x height BGR raster: sand with a gentle diagonal shading and a dark ridge, deterministic.
inline std::vector<std::uint8_t> SandRaster(int width, int height) {
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(width) * height * 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double shade = 0.9 + 0.1 * std::sin(0.05 * (x + y));
      const bool ridge = std::abs(x - 2 * y) < 3;
      const double f = ridge ? 0.55 : shade;
      std::uint8_t* p = &pixels[(static_cast<std::size_t>(y) * width + x) * 3];
      p[0] = static_cast<std::uint8_t>(kSandB * f);
      p[1] = static_cast<std::uint8_t>(kSandG * f);
      p[2] = static_cast<std::uint8_t>(kSandR * f);
    }
  }
  return pixels;
}

inline MapFigure SampleMap(bool with_background = true) {
  MapFigure map;
  map.caption = "Planned and flown tracks over the terrain, goals coloured by state";
  if (with_background) {
    const std::vector<std::uint8_t> raster = SandRaster(240, 180);
    auto png = EncodeRaster(240, 180, 3, raster.data());
    if (png) map.background = MapBackground{*png, -600, 1800, -400, 1400, "simulated terrain"};
  }
  MapPolyline planned{"planned track", report_colour::kPlanned, true, 2, {}};
  MapPolyline flown{"flown track (estimate)", report_colour::kFlown, false, 2.5, {}};
  for (int i = 0; i <= 40; ++i) {
    const double s = i / 40.0;
    planned.points.push_back({1500 * s, 900 * s * s});
    flown.points.push_back({1500 * s + 40 * std::sin(6 * s), 900 * s * s + 30 * std::cos(5 * s)});
  }
  map.polylines = {planned, flown};
  map.markers.push_back({{600, 150}, "goal-a <early> & \"tail\"", "", "executed", "", 7, 60});
  map.markers.push_back({{1500, 900}, "goal-b", "upwind goal", "executed", "", 7, 60});
  map.markers.push_back({{1100, 1200}, "opp-1", "onboard request", "pending", "", 7, 80});
  map.markers.push_back({{-300, 1000}, "goal-c", "shed for energy", "rescinded", "", 7, 60});
  return map;
}

inline GanttChart SampleLifecycles() {
  GanttChart chart;
  chart.caption = "Each observation's lifecycle";
  chart.rows.push_back({"goal-a",
                        {{0, 60, "requested", ""},
                         {60, 300, "committed", ""},
                         {300, 420, "executing", ""},
                         {420, 3600, "executed", ""}},
                        {{410, "captured", "goal-a captured 12 m from the target"}}});
  chart.rows.push_back({"goal-b",
                        {{0, 60, "requested", ""},
                         {60, 1500, "committed", ""},
                         {1500, 1700, "executing", ""},
                         {1700, 3600, "executed", ""}},
                        {{1690, "captured", ""}}});
  chart.rows.push_back(
      {"opp-1 (onboard)",
       {{1200, 1260, "pending", ""}, {1260, 2200, "committed", ""}, {2200, 3600, "executed", ""}},
       {{1200, "opportunistic request", ""}}});
  chart.rows.push_back({"goal-c <shed>",
                        {{0, 60, "requested", ""}, {60, 900, "committed", ""}},
                        {{900, "rescinded", "energy below prediction"}}});
  return chart;
}

inline GanttChart SampleActivities() {
  GanttChart chart;
  chart.caption = "The plan's activities";
  chart.rows.push_back({"traverse", {{0, 400, "traverse", ""}, {430, 1680, "traverse", ""}}, {}});
  chart.rows.push_back({"image", {{400, 430, "image", ""}, {1680, 1710, "image", ""}}, {}});
  chart.rows.push_back({"survey", {{1710, 2100, "survey", ""}}, {}});
  chart.rows.push_back({"station-keep", {{2100, 2400, "station-keep", ""}}, {}});
  chart.rows.push_back(
      {"downlink", {{1000, 1300, "downlink", ""}, {3000, 3300, "downlink", ""}}, {}});
  return chart;
}

// A timeline over the mission, in minutes.
inline LinePlot MissionTimePlot(std::string caption, std::string y_label, std::string y_unit) {
  LinePlot plot;
  plot.caption = std::move(caption);
  plot.x_label = "mission time";
  plot.x_unit = "min";
  plot.y_label = std::move(y_label);
  plot.y_unit = std::move(y_unit);
  return plot;
}

inline LinePlot SampleEnergy() {
  LinePlot plot =
      MissionTimePlot("Battery energy over the mission, with the reserve and the downlink windows",
                      "battery energy", "Wh");
  PlotSeries predicted{"predicted", report_colour::kPlanned, true, false, false, {}, {}};
  PlotSeries measured{"measured", report_colour::kGps, false, false, false, {}, {}};
  for (int m = 0; m <= 60; ++m) {
    predicted.x.push_back(m);
    predicted.y.push_back(800 - 9.0 * m);
    measured.x.push_back(m);
    measured.y.push_back(800 - 9.5 * m - 20 * std::sin(m / 7.0));
  }
  plot.series = {predicted, measured};
  plot.references = {{150, "reserve", report_colour::kReference}};
  plot.intervals = {{16.7, 21.7, "downlink window", report_colour::kShade},
                    {50, 55, "downlink window", report_colour::kShade}};
  return plot;
}

inline LinePlot SampleStorage() {
  LinePlot plot = MissionTimePlot("Onboard storage used", "storage", "MB");
  PlotSeries used;
  used.name = "stored products";
  used.colour = "#6a3d9a";
  used.step = true;
  used.markers = true;
  used.x = {0, 7, 20, 28, 35, 52, 60};
  used.y = {0, 12, 5, 19, 26, 3, 3};
  plot.series = {used};
  return plot;
}

inline Table SampleManifest() {
  return {"Downlink manifest, by pass: product, value and size in bytes",
          {"pass", "product", "value", "bytes"},
          {{"1", "goal-a image <JPEG>", "0.90", "48213"},
           {"1", "signature \"lake\" & map", "0.75", "2048"},
           {"2", "goal-b image", "0.85", "51002"}}};
}

inline HtmlReport SampleMissionReport() {
  HtmlReport report("aeroasis fly: sample <mission>", "A report with every kind of figure.");
  report.AddSection("summary", "Summary")
      .Summary({{"scenario", "field-demo"}, {"goals achieved", "3 of 4"}, {"science value", "2.5"}})
      .Paragraph("Early arrival at goal-a: captured 12 m from the target (tolerance 60 m).");
  report.AddSection("map", "Map").Map(SampleMap());
  report.AddSection("plan", "Plan and observations")
      .Gantt(SampleActivities())
      .Gantt(SampleLifecycles());
  report.AddSection("energy", "Energy").Plot(SampleEnergy());
  report.AddSection("storage", "Storage").Plot(SampleStorage());
  report.AddSection("downlink", "Downlink manifest").AddTable(SampleManifest());
  return report;
}

}  // namespace aeroasis::testing
