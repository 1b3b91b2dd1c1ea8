#include "mission_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>

#include "aeroasis/report/html_report.hpp"

namespace aeroasis {
namespace {

std::vector<EnPoint> Points(const std::vector<TrackSample>& track) {
  std::vector<EnPoint> out;
  out.reserve(track.size());
  for (const TrackSample& s : track) out.push_back({s.en_m.x(), s.en_m.y()});
  return out;
}

// Each observation's lifecycle as spans between its observation_state events, plus instants
// for its capture and any rescind.
GanttChart LifecycleChart(const std::vector<nlohmann::json>& events, double end_s) {
  GanttChart chart;
  chart.caption =
      "Each observation's lifecycle (requested, pending, committed, executed or failed) over "
      "mission time; dots mark captures and rescinds";
  chart.start_s = 0;
  chart.end_s = end_s;
  std::map<std::string, std::size_t> row_of;
  std::map<std::string, std::pair<double, std::string>> open;  // id -> (since, state)
  auto row = [&](const std::string& id) -> GanttRow& {
    auto [it, added] = row_of.try_emplace(id, chart.rows.size());
    if (added) chart.rows.push_back(GanttRow{id, {}, {}});
    return chart.rows[it->second];
  };
  for (const nlohmann::json& e : events) {
    const std::string type = e.value("type", "");
    const double t = e.value("t", 0.0);
    if (type == "observation_state") {
      const std::string id = e.value("id", "");
      GanttRow& r = row(id);
      if (auto it = open.find(id); it != open.end() && t > it->second.first) {
        r.spans.push_back({it->second.first, t, it->second.second, ""});
      }
      open[id] = {t, e.value("to", "")};
    } else if (type == "capture") {
      row(e.value("id", ""))
          .instants.push_back({t, "captured",
                               fmt::format("captured at t={:.0f} s, {:.1f} m from the target", t,
                                           e.value("miss_distance_m", 0.0)),
                               ""});
    } else if (type == "rescind") {
      row(e.value("id", ""))
          .instants.push_back({t, "rescinded",
                               fmt::format("rescind at t={:.0f} s: {}", t, e.value("reason", "")),
                               ""});
    }
  }
  for (const auto& [id, since] : open) {
    if (end_s > since.first) row(id).spans.push_back({since.first, end_s, since.second, ""});
  }
  return chart;
}

// What the executive did: one row per activity kind.
GanttChart ActivityChart(const std::vector<nlohmann::json>& events, double end_s) {
  GanttChart chart;
  chart.caption = "Activities the executive ran, from start to completion or failure";
  chart.start_s = 0;
  chart.end_s = end_s;
  std::map<std::string, std::string> kind_of;
  std::map<std::string, double> started;
  std::map<std::string, std::size_t> row_of;
  for (const nlohmann::json& e : events) {
    const std::string type = e.value("type", "");
    const std::string id = e.value("id", "");
    const double t = e.value("t", 0.0);
    if (type == "commit") kind_of[id] = e.value("kind", "activity");
    if (type == "downlink") {
      auto [it, added] = row_of.try_emplace("downlink", chart.rows.size());
      if (added) chart.rows.push_back(GanttRow{"downlink", {}, {}});
      const std::string what = fmt::format(
          "pass {}: {} products, {} bytes (the plan expected {:.0f})", e.value("pass", 0),
          e.value("products", 0), e.value("bytes", 0), e.value("planned_bytes", 0.0));
      chart.rows[it->second].spans.push_back(
          {t, std::max(t + 1, e.value("end_s", t + 1)), "downlink", what});
    }
    if (type != "activity_status") continue;
    const std::string state = e.value("state", "");
    if (state == "started") {
      started[id] = t;
      continue;
    }
    const auto s = started.find(id);
    if (s == started.end()) continue;
    const std::string kind = kind_of.count(id) ? kind_of[id] : "activity";
    auto [it, added] = row_of.try_emplace(kind, chart.rows.size());
    if (added) chart.rows.push_back(GanttRow{kind, {}, {}});
    chart.rows[it->second].spans.push_back(
        {s->second, std::max(t, s->second + 1), state == "completed" ? kind : "failed",
         fmt::format("{} ({}): {:.0f}-{:.0f} s, {}", id, kind, s->second, t, state)});
    started.erase(s);
  }
  return chart;
}

PlotSeries Series(const std::vector<std::pair<double, double>>& samples, std::string name,
                  const char* colour, bool dashed) {
  PlotSeries s;
  s.name = std::move(name);
  s.colour = colour;
  s.dashed = dashed;
  for (const auto& [t, v] : samples) {
    s.x.push_back(t / 60.0);
    s.y.push_back(v);
  }
  return s;
}

LinePlot Timeline(const std::string& caption, const std::string& unit, const ReportSeries& series,
                  const PlotReference& limit, const std::vector<DownlinkWindow>& windows) {
  LinePlot plot;
  plot.caption = caption;
  plot.x_label = "mission time";
  plot.x_unit = "min";
  plot.y_label = caption;
  plot.y_unit = unit;
  plot.series.push_back(Series(series.past, "measured", report_colour::kFlown, false));
  plot.series.push_back(
      Series(series.projected, "projected by the last plan", report_colour::kPlanned, true));
  plot.references.push_back(limit);
  for (const DownlinkWindow& w : windows) {
    plot.intervals.push_back(
        {w.start_s / 60.0, w.end_s / 60.0, "downlink window", report_colour::kShade});
  }
  return plot;
}

}  // namespace

Status WriteMissionReport(const std::string& path, const MissionReportData& data,
                          const std::vector<nlohmann::json>& events) {
  HtmlReport report(
      fmt::format("aeroasis fly: {}", data.scenario),
      fmt::format("{} -- seed {}, {} planning", data.description, data.seed, data.policy));
  report.AddSection("summary", "Summary").Summary(data.summary);

  MapFigure map;
  map.caption =
      "The terrain flown over, the flown (true) and estimated tracks, the first and last plans, "
      "and the goals with their tolerance circles, coloured by final state";
  if (!data.background.empty()) {
    map.background = MapBackground{data.background, data.west_m,  data.east_m,
                                   data.south_m,    data.north_m, "generated terrain (albedo)"};
  }
  map.polylines.push_back(
      {"first plan", report_colour::kPlanned, true, 1.5, Points(data.first_plan)});
  map.polylines.push_back({"last plan", "#984ea3", true, 1.5, Points(data.last_plan)});
  map.polylines.push_back(
      {"flown (truth)", report_colour::kFlown, false, 2.5, Points(data.true_track)});
  map.polylines.push_back(
      {"estimated (EKF)", report_colour::kEstimate, false, 1.2, Points(data.estimated_track)});
  for (const ReportGoal& g : data.goals) {
    MapMarker m;
    m.position = {g.en_m.x(), g.en_m.y()};
    m.label = g.id;
    m.tooltip = fmt::format("{} ({}, priority {:.1f}): {}", g.id, g.origin, g.priority, g.state);
    m.legend = g.state;
    m.tolerance_m = g.tolerance_m;
    map.markers.push_back(std::move(m));
  }
  report.AddSection("map", "Map").Map(map);

  report.AddSection("plan", "Plan")
      .Gantt(LifecycleChart(events, data.mission_s))
      .Gantt(ActivityChart(events, data.mission_s));

  report.AddSection("energy", "Energy")
      .Plot(Timeline(
          "battery energy", "Wh", data.energy_wh,
          {data.energy_reserve_wh, "reserve (never crossed by a plan)", report_colour::kReference},
          data.downlink_windows));
  report.AddSection("storage", "Storage")
      .Plot(Timeline("data storage used", "MB", data.storage_mb,
                     {data.storage_capacity_mb, "capacity", report_colour::kReference},
                     data.downlink_windows));

  ReportSection& downlink = report.AddSection("downlink", "Downlink");
  if (data.manifests.empty()) downlink.Paragraph("No downlink pass took place.");
  for (const nlohmann::json& m : data.manifests) {
    Table table;
    table.caption = fmt::format("Pass {}: {} of {} bytes, {} products deferred", m.value("pass", 0),
                                m.value("total_bytes", 0), m.value("budget_bytes", 0),
                                m.value("deferred_count", 0));
    table.header = {"#", "product", "kind", "bytes", "value"};
    int n = 0;
    for (const nlohmann::json& item : m.value("selected", nlohmann::json::array())) {
      table.rows.push_back({std::to_string(++n), item.value("id", ""), item.value("kind", ""),
                            std::to_string(item.value("bytes", 0)),
                            fmt::format("{:.3f}", item.value("value", 0.0))});
    }
    downlink.AddTable(table);
  }

  std::vector<std::string> faults;
  for (const nlohmann::json& e : events) {
    if (e.value("type", "") == "fault") {
      faults.push_back(fmt::format("t={:.0f} s: {} {}", e.value("t", 0.0), e.value("what", ""),
                                   e.value("reason", "")));
    }
  }
  ReportSection& fault_section = report.AddSection("faults", "Faults");
  if (faults.empty()) {
    fault_section.Paragraph("None.");
  } else {
    fault_section.BulletList(faults);
  }
  return report.Write(path);
}

}  // namespace aeroasis
