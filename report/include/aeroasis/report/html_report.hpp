#pragma once
// A self-contained HTML report: one file that opens offline in any browser, with no scripts and
// no external resources. Figures are inline SVG; a raster (a mosaic, a terrain rendering) is
// embedded as a base64 data URI. Used by `aeroasis replay` and `aeroasis fly`.
//
// Every figure takes plain data (numbers and strings), so any command can use it without this
// header knowing a module's types. Output is deterministic: the same input gives the same bytes
// (no timestamps, fixed number formatting, input order kept).
//
//   HtmlReport report("aeroasis fly: field-demo");
//   report.AddSection("map", "Map").Map(map_figure);
//   report.AddSection("plan", "Plan").Gantt(gantt);
//   if (auto s = report.Write(out / "report.html"); !s) ...
//
// Colours are CSS colours ("#2c7bb6"). StateColour() gives one fixed colour per state/category
// name, so "executed" or "coasting" looks the same in every figure of every report.
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

// The report's palette for things that are not states.
namespace report_colour {
inline constexpr const char* kGps = "#2c7bb6";        // recorded GPS track
inline constexpr const char* kEstimate = "#303030";   // estimated (onboard) track
inline constexpr const char* kPlanned = "#7f7f7f";    // planned track (draw dashed)
inline constexpr const char* kFlown = "#d95f02";      // flown track
inline constexpr const char* kReference = "#b2182b";  // reference lines (energy reserve)
inline constexpr const char* kShade = "#4daf4a";      // shaded intervals (downlink windows)
}  // namespace report_colour

// A fixed colour for a state or category name (case-insensitive). Known names: observation states
// requested, pending, committed, executing, executed/achieved/captured, failed, rescinded/dropped/
// shed; navigation status tracked, coasting, lost; activities traverse, image, survey, sonde,
// station-keep, downlink, idle. Any other name gets a colour from a fixed palette chosen by a hash
// of the name: the same name always has the same colour.
std::string StateColour(std::string_view name);

// Escapes text for HTML content and attribute values (& < > " ').
std::string EscapeHtml(std::string_view text);

// RFC 4648 base64 (standard alphabet, '=' padding).
std::string Base64Encode(const std::vector<std::uint8_t>& bytes);

// Encodes 8-bit pixels as PNG (or JPEG when jpeg_quality > 0), for a MapBackground. Pixels are
// row-major interleaved, 1 channel (grey) or 3 channels in BGR order (OpenCV's, and
// aeroasis::Image's). When max_side_px > 0 the image is first shrunk (area averaging) so its
// longer side is at most that, keeping a report of a large mosaic small.
// Errors: empty or inconsistent sizes, an unsupported channel count.
Result<std::vector<std::uint8_t>> EncodeRaster(int width, int height, int channels,
                                               const std::uint8_t* pixels, int max_side_px = 0,
                                               int jpeg_quality = 0);

// --- Map --------------------------------------------------------------------------------------
// Coordinates are metres east and north of a local origin (the mission's ENU frame, e.g.
// core/geodesy.hpp's LocalFrame::ToEnu). The map is drawn north up at equal scale.

struct EnPoint {
  double east_m = 0;
  double north_m = 0;
};

// A raster under the map: the encoded file bytes (PNG or JPEG, detected from the bytes; e.g. a
// mosaic.png read from disk, or EncodeRaster's output) and the ENU rectangle its outer pixel
// edges cover. A lon/lat extent is converted by the caller (LocalFrame::ToEnu of the corners);
// the raster is taken as axis-aligned in ENU, which holds for the few-km extents here.
struct MapBackground {
  std::vector<std::uint8_t> encoded;
  double west_m = 0;
  double east_m = 0;
  double south_m = 0;
  double north_m = 0;
  std::string attribution;  // shown in the caption, e.g. "mosaic of 120 frames"
};

struct MapPolyline {
  std::string name;  // legend entry
  std::string colour = report_colour::kEstimate;
  bool dashed = false;
  double width_px = 2;
  std::vector<EnPoint> points;  // non-finite points break the line
};

// A point on the map: a goal (label, tolerance circle, colour by state) or a small dot (one per
// frame, colour by navigation status). Markers with the same legend text share a legend entry.
struct MapMarker {
  EnPoint position;
  std::string label;       // drawn beside the marker; empty: none
  std::string tooltip;     // shown on hover (<title>); empty: the label
  std::string legend;      // legend entry (e.g. the state); empty: not in the legend
  std::string colour;      // empty: StateColour(legend)
  double radius_px = 6;    // the marker itself, screen pixels
  double tolerance_m = 0;  // > 0: a circle of this radius on the ground
};

struct MapFigure {
  std::string caption;  // what it shows; the scale and the frame are added
  std::optional<MapBackground> background;
  std::vector<MapPolyline> polylines;  // drawn in order, over the background
  std::vector<MapMarker> markers;      // drawn over the polylines
  double width_px = 760;               // the height follows the extent (at most width_px)
};

// --- Gantt chart ----------------------------------------------------------------------------
// Time in mission seconds; the axis shows seconds, or minutes when the chart spans more than
// 20 minutes.

struct GanttSpan {
  double start_s = 0;
  double end_s = 0;
  std::string category;  // colour (StateColour unless the chart overrides it) and legend
  std::string tooltip;   // empty: "<row>: <category> <start>-<end>"
};

struct GanttInstant {
  double t_s = 0;
  std::string label;    // legend entry and default colour (e.g. "captured", "rescinded")
  std::string tooltip;  // empty: "<row>: <label> at <t>"
  std::string colour;   // empty: StateColour(label)
};

struct GanttRow {
  std::string label;  // e.g. an observation id or an activity kind
  std::vector<GanttSpan> spans;
  std::vector<GanttInstant> instants;
};

struct GanttChart {
  std::string caption;
  std::vector<GanttRow> rows;
  // Category colours overriding StateColour, and the legend's order (categories not named here
  // follow in first-seen order).
  std::vector<std::pair<std::string, std::string>> category_colours;
  std::optional<double> start_s;  // the axis range; default: the data's
  std::optional<double> end_s;
  double width_px = 760;
};

// --- Line plot -------------------------------------------------------------------------------

struct PlotSeries {
  std::string name;  // legend entry
  std::string colour = report_colour::kGps;
  bool dashed = false;
  bool step = false;     // hold each value until the next x (storage, a state of charge)
  bool markers = false;  // a dot at each point
  std::vector<double> x;
  std::vector<double> y;  // same size as x; non-finite values break the line
};

struct PlotReference {  // a horizontal line, e.g. the energy reserve
  double y = 0;
  std::string label;
  std::string colour = report_colour::kReference;
};

struct PlotInterval {  // a shaded x interval, e.g. a downlink window
  double x_start = 0;
  double x_end = 0;
  std::string label;  // legend entry (intervals with one label share it) and tooltip
  std::string colour = report_colour::kShade;
};

struct LinePlot {
  std::string caption;
  std::string x_label;  // e.g. "mission time"
  std::string x_unit;   // e.g. "min"; shown as "x_label (x_unit)"
  std::string y_label;
  std::string y_unit;
  std::vector<PlotSeries> series;
  std::vector<PlotReference> references;
  std::vector<PlotInterval> intervals;
  bool y_from_zero = true;  // include 0 in the y range
  std::optional<double> y_min;
  std::optional<double> y_max;
  double width_px = 760;
  double height_px = 300;
};

// --- Table and summary -------------------------------------------------------------------------

struct Table {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // cells are text (escaped); numbers right-aligned
};

using KeyValues = std::vector<std::pair<std::string, std::string>>;

// Each figure as an HTML fragment (<figure>...</figure>): what the sections below hold. A figure
// with nothing to draw renders a visible "No data" note instead of an empty plot.
std::string RenderMap(const MapFigure& figure);
std::string RenderGantt(const GanttChart& chart);
std::string RenderPlot(const LinePlot& plot);
std::string RenderTable(const Table& table);
std::string RenderKeyValues(const KeyValues& values);

// --- The page ----------------------------------------------------------------------------------

// One <section id="..."> with an <h2> heading; blocks appear in the order they are added.
class ReportSection {
 public:
  ReportSection(std::string id, std::string heading);

  ReportSection& Paragraph(std::string_view text);  // escaped
  ReportSection& Summary(const KeyValues& values);
  ReportSection& Map(const MapFigure& figure);
  ReportSection& Gantt(const GanttChart& chart);
  ReportSection& Plot(const LinePlot& plot);
  ReportSection& AddTable(const Table& table);
  ReportSection& BulletList(const std::vector<std::string>& items);  // escaped
  ReportSection& Preformatted(std::string_view text);  // escaped, monospace (e.g. JSON)

  const std::string& id() const { return id_; }
  const std::string& heading() const { return heading_; }
  const std::string& body() const { return body_; }

 private:
  std::string id_;
  std::string heading_;
  std::string body_;
};

class HtmlReport {
 public:
  explicit HtmlReport(std::string title, std::string subtitle = "");

  // Appends a section. The id must be unique in the report and made of [a-z0-9_-] (asserted):
  // it is the anchor of the contents list and what a test looks for. The reference stays valid
  // while the report lives, so a section can be filled after later ones are added.
  ReportSection& AddSection(std::string id, std::string heading);

  std::string Render() const;
  Status Write(const std::string& path) const;  // atomically (core/atomic_file.hpp)

 private:
  std::string title_;
  std::string subtitle_;
  std::deque<ReportSection> sections_;
};

}  // namespace aeroasis
