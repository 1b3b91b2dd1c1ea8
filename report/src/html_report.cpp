// The self-contained HTML report: see html_report.hpp.
#include "aeroasis/report/html_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/utf8.hpp"

namespace aeroasis {
namespace {

// A number with a fixed count of decimals, locale-independent; never "-0.0".
std::string Num(double v, int decimals = 1) {
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.front() == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

bool IsFinite(double v) { return std::isfinite(v); }

// Tick positions with a 1-2-5 step, about `target` of them over [lo, hi].
struct Ticks {
  std::vector<double> values;
  double step = 1;
  int decimals = 0;
};

double NiceStep(double range, int target) {
  const double raw = range / std::max(target, 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / magnitude;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * magnitude;
}

Ticks MakeTicks(double lo, double hi, int target, double step = 0) {
  Ticks t;
  t.step = step > 0 ? step : NiceStep(hi - lo, target);
  t.decimals = std::max(0, static_cast<int>(-std::floor(std::log10(t.step) + 1e-9)));
  const double first = std::ceil(lo / t.step - 1e-9) * t.step;
  for (double v = first; v <= hi + t.step * 1e-9; v += t.step) {
    t.values.push_back(std::abs(v) < t.step * 1e-9 ? 0.0 : v);
    if (t.values.size() > 200) break;  // a degenerate range; never in practice
  }
  return t;
}

// Cuts a label to `max_chars` characters (UTF-8 aware), ending in an ellipsis when cut.
std::string Shorten(const std::string& s, std::size_t max_chars) {
  std::size_t chars = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if ((static_cast<unsigned char>(s[i]) & 0xC0) != 0x80 && chars++ == max_chars) {
      return s.substr(0, i) + "\xE2\x80\xA6";
    }
  }
  return s;
}

std::string Title(const std::string& text) {
  return text.empty() ? "" : "<title>" + EscapeHtml(text) + "</title>";
}

std::string DashAttribute(bool dashed, double width_px) {
  return dashed ? fmt::format(" stroke-dasharray='{} {}'", Num(3 * width_px), Num(2 * width_px))
                : "";
}

std::string SvgOpen(double width, double height, const std::string& label) {
  return fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{0}' height='{1}' viewBox='0 0 {0} {1}' "
      "role='img' aria-label='{2}'>",
      Num(width, 0), Num(height, 0), EscapeHtml(label));
}

// Legend swatches, as small inline SVGs before the text.
std::string LineSwatch(const std::string& colour, bool dashed, double width_px) {
  return fmt::format(
      "<svg width='28' height='10' viewBox='0 0 28 10'><line x1='1' y1='5' x2='27' y2='5' "
      "stroke='{}' stroke-width='{}'{}/></svg>",
      EscapeHtml(colour), Num(std::min(width_px, 4.0)), DashAttribute(dashed, 1.5));
}
std::string DotSwatch(const std::string& colour) {
  return fmt::format(
      "<svg width='12' height='12' viewBox='0 0 12 12'><circle cx='6' cy='6' r='5' fill='{}'/>"
      "</svg>",
      EscapeHtml(colour));
}
std::string BoxSwatch(const std::string& colour, double opacity = 1) {
  return fmt::format(
      "<svg width='16' height='12' viewBox='0 0 16 12'><rect x='0.5' y='0.5' width='15' "
      "height='11' fill='{}' fill-opacity='{}' stroke='{}'/></svg>",
      EscapeHtml(colour), Num(opacity, 2), EscapeHtml(colour));
}
std::string DiamondSwatch(const std::string& colour) {
  return fmt::format(
      "<svg width='12' height='12' viewBox='0 0 12 12'><path d='M6 0.5 L11.5 6 L6 11.5 L0.5 6 Z' "
      "fill='{}' stroke='#222' stroke-width='0.8'/></svg>",
      EscapeHtml(colour));
}

class Legend {
 public:
  void Add(const std::string& swatch, const std::string& text) {
    if (text.empty() || !seen_.insert(text).second) return;
    html_ += "<span>" + swatch + EscapeHtml(text) + "</span>";
  }
  std::string Html() const {
    return html_.empty() ? "" : "<div class='legend'>" + html_ + "</div>";
  }

 private:
  std::set<std::string> seen_;
  std::string html_;
};

std::string Figure(const std::string& body, const std::string& legend, const std::string& caption) {
  std::string html = "<figure class='fig'>" + body + legend;
  if (!caption.empty()) html += "<figcaption>" + EscapeHtml(caption) + "</figcaption>";
  return html + "</figure>";
}

std::string NoData(const std::string& caption, const std::string& what) {
  return Figure("<div class='nodata'>No data: " + EscapeHtml(what) + "</div>", "", caption);
}

// Splits a sequence of points into runs of finite ones: one SVG polyline each.
template <class Point, class ToPixel>
std::vector<std::string> PolylineRuns(const std::vector<Point>& points, ToPixel to_pixel) {
  std::vector<std::string> runs;
  std::string current;
  int count = 0;
  const auto flush = [&] {
    if (count >= 1) runs.push_back(current);
    current.clear();
    count = 0;
  };
  for (const Point& p : points) {
    const auto [px, py] = to_pixel(p);
    if (!IsFinite(px) || !IsFinite(py)) {
      flush();
      continue;
    }
    if (count++) current += ' ';
    current += Num(px) + "," + Num(py);
  }
  flush();
  return runs;
}

std::string MimeType(const std::vector<std::uint8_t>& bytes) {
  if (bytes.size() > 8 && bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' &&
      bytes[3] == 'G') {
    return "image/png";
  }
  if (bytes.size() > 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) {
    return "image/jpeg";
  }
  return "";
}

bool IsNumber(const std::string& s) {
  if (s.empty()) return false;
  double v = 0;
  const char* begin = s.data() + (s.front() == '+' ? 1 : 0);
  const auto [end, ec] = std::from_chars(begin, s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size();
}

std::string Lower(std::string_view s) {
  std::string out;
  for (char c : s) {
    out +=
        c == '_' || c == ' ' ? '-' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

constexpr const char* kStyle =
    "body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;color:#222;background:#fff;"
    "margin:0;line-height:1.35}"
    "header,main,footer{max-width:980px;margin:0 auto;padding:0 20px}"
    "h1{font-size:24px;font-weight:600;margin:24px 0 4px}"
    ".sub{color:#555;margin:0 0 10px}"
    "nav{font-size:13px;border-bottom:1px solid #ddd;padding:0 0 10px}"
    "nav a{color:#2c7bb6;text-decoration:none;margin-right:14px}"
    "section{margin:26px 0}"
    "h2{font-size:18px;font-weight:600;border-bottom:1px solid #e3e3e3;padding-bottom:4px}"
    "p{max-width:820px}"
    "figure.fig{margin:12px 0 22px}"
    "figcaption{font-size:13px;color:#555;margin-top:6px;max-width:820px}"
    "figure svg{display:block;max-width:100%;height:auto}"
    "svg text{font-family:inherit;font-size:11px;fill:#444}"
    "svg .lbl{paint-order:stroke;stroke:#fff;stroke-width:3px;stroke-linejoin:round;fill:#222;"
    "font-size:12px}"
    ".legend{font-size:12px;color:#333;margin:6px 0 0;display:flex;flex-wrap:wrap;gap:4px 16px}"
    ".legend span{display:inline-flex;align-items:center;gap:5px}"
    "figure .legend svg{display:inline-block}"
    ".nodata{border:1px dashed #bbb;background:#fafafa;color:#777;padding:28px;"
    "text-align:center;font-size:14px}"
    "table.data{border-collapse:collapse;font-size:13px}"
    "table.data th{background:#f2f2f2;text-align:left;font-weight:600}"
    "table.data td,table.data th{border:1px solid #ddd;padding:3px 8px;vertical-align:top}"
    "table.data tbody tr:nth-child(even) td{background:#fafafa}"
    "table.data td.num{text-align:right;font-variant-numeric:tabular-nums}"
    "dl.kv{display:grid;grid-template-columns:max-content auto;gap:3px 20px;font-size:14px;"
    "margin:8px 0}"
    "dl.kv dt{color:#555}dl.kv dd{margin:0;font-variant-numeric:tabular-nums}"
    "pre{background:#f6f6f6;border:1px solid #e3e3e3;padding:10px;font-size:12px;overflow:auto}"
    "footer{color:#888;font-size:12px;border-top:1px solid #ddd;padding-top:8px;"
    "margin-bottom:24px}";

}  // namespace

std::string StateColour(std::string_view name) {
  static const std::vector<std::pair<std::vector<std::string>, const char*>> kKnown = {
      {{"requested", "new"}, "#9e9e9e"},
      {{"pending", "waiting"}, "#e6ab02"},
      {{"committed", "scheduled", "planned"}, "#1f78b4"},
      {{"executing", "active", "in-progress"}, "#6a3d9a"},
      {{"executed", "achieved", "captured", "done", "succeeded", "complete"}, "#33a02c"},
      {{"failed", "missed", "fault"}, "#e31a1c"},
      {{"rescinded", "dropped", "shed", "cancelled", "canceled", "abandoned"}, "#8c564b"},
      {{"tracked"}, "#1a9850"},
      {{"coasting"}, "#f08c00"},
      {{"lost"}, "#d7191c"},
      {{"traverse"}, "#9ecae1"},
      {{"image", "imaging"}, "#fdae61"},
      {{"survey"}, "#80cdc1"},
      {{"sonde"}, "#f1b6da"},
      {{"station-keep", "stationkeep", "hold"}, "#dfc27d"},
      {{"downlink"}, "#b2abd2"},
      {{"idle"}, "#e0e0e0"},
  };
  static const char* const kPalette[] = {"#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
                                         "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"};
  const std::string key = Lower(name);
  for (const auto& [names, colour] : kKnown) {
    if (std::find(names.begin(), names.end(), key) != names.end()) return colour;
  }
  std::uint32_t hash = 2166136261u;  // FNV-1a: the same name, the same colour, everywhere
  for (char c : key) hash = (hash ^ static_cast<unsigned char>(c)) * 16777619u;
  return kPalette[hash % std::size(kPalette)];
}

std::string EscapeHtml(std::string_view raw) {
  const std::string text = EscapeInvalidUtf8(raw);  // a page is UTF-8 whatever the names were
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Base64Encode(const std::vector<std::uint8_t>& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = (bytes[i] << 16) | (bytes[i + 1] << 8) | bytes[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const std::uint32_t v = bytes[i] << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const std::uint32_t v = (bytes[i] << 16) | (bytes[i + 1] << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

Result<std::vector<std::uint8_t>> EncodeRaster(int width, int height, int channels,
                                               const std::uint8_t* pixels, int max_side_px,
                                               int jpeg_quality) {
  if (width <= 0 || height <= 0 || pixels == nullptr) {
    return Fail(
        fmt::format("report raster: size: expected a non-empty image, got {}x{}", width, height));
  }
  if (channels != 1 && channels != 3) {
    return Fail(fmt::format("report raster: channels: expected 1 or 3, got {}", channels));
  }
  if (jpeg_quality < 0 || jpeg_quality > 100) {
    return Fail(fmt::format("report raster: jpeg_quality: expected 0..100, got {}", jpeg_quality));
  }
  const cv::Mat image(height, width, channels == 1 ? CV_8UC1 : CV_8UC3,
                      const_cast<std::uint8_t*>(pixels));
  cv::Mat shown = image;
  if (max_side_px > 0 && std::max(width, height) > max_side_px) {
    const double f = static_cast<double>(max_side_px) / std::max(width, height);
    cv::resize(image, shown,
               cv::Size(std::max(1, static_cast<int>(std::lround(width * f))),
                        std::max(1, static_cast<int>(std::lround(height * f)))),
               0, 0, cv::INTER_AREA);
  }
  std::vector<std::uint8_t> bytes;
  const bool ok = jpeg_quality > 0
                      ? cv::imencode(".jpg", shown, bytes, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality})
                      : cv::imencode(".png", shown, bytes, {cv::IMWRITE_PNG_COMPRESSION, 6});
  if (!ok) return Fail("report raster: the encoder refused the image");
  return bytes;
}

// --- Map ------------------------------------------------------------------------------------

std::string RenderMap(const MapFigure& figure) {
  double min_e = std::numeric_limits<double>::infinity();
  double max_e = -min_e;
  double min_n = min_e;
  double max_n = -min_e;
  const auto extend = [&](double e, double n, double r) {
    if (!IsFinite(e) || !IsFinite(n)) return;
    min_e = std::min(min_e, e - r);
    max_e = std::max(max_e, e + r);
    min_n = std::min(min_n, n - r);
    max_n = std::max(max_n, n + r);
  };
  std::string mime;
  if (figure.background) {
    const MapBackground& b = *figure.background;
    mime = MimeType(b.encoded);
    if (!mime.empty() && b.east_m > b.west_m && b.north_m > b.south_m) {
      extend(b.west_m, b.south_m, 0);
      extend(b.east_m, b.north_m, 0);
    } else {
      mime.clear();
    }
  }
  for (const MapPolyline& line : figure.polylines) {
    for (const EnPoint& p : line.points) extend(p.east_m, p.north_m, 0);
  }
  for (const MapMarker& m : figure.markers) {
    extend(m.position.east_m, m.position.north_m, std::max(0.0, m.tolerance_m));
  }
  if (!(max_e >= min_e)) return NoData(figure.caption, "no tracks, points or background to map");

  // Layout: the plot area fills the width; the extent grows evenly to the area's aspect.
  constexpr double kLeft = 58;
  constexpr double kRight = 12;
  constexpr double kTop = 10;
  constexpr double kBottom = 30;
  const double plot_w = std::max(200.0, figure.width_px - kLeft - kRight);
  const double max_plot_h = std::max(200.0, figure.width_px - kTop - kBottom);
  constexpr double kMinSpanM = 20;
  const double pad = 0.04 * std::max({max_e - min_e, max_n - min_n, kMinSpanM});
  const double span_e = std::max(max_e - min_e, kMinSpanM) + 2 * pad;
  const double span_n = std::max(max_n - min_n, kMinSpanM) + 2 * pad;
  const double scale = std::min(plot_w / span_e, max_plot_h / span_n);  // px per metre
  const double plot_h = std::max(240.0, span_n * scale);
  const double centre_e = 0.5 * (min_e + max_e);
  const double centre_n = 0.5 * (min_n + max_n);
  const double e0 = centre_e - 0.5 * plot_w / scale;
  const double e1 = centre_e + 0.5 * plot_w / scale;
  const double n0 = centre_n - 0.5 * plot_h / scale;
  const double n1 = centre_n + 0.5 * plot_h / scale;
  const auto px = [&](double e) { return (e - e0) * scale; };
  const auto py = [&](double n) { return (n1 - n) * scale; };
  const double width = kLeft + plot_w + kRight;
  const double height = kTop + plot_h + kBottom;

  std::string svg = SvgOpen(width, height, figure.caption.empty() ? "map" : figure.caption);
  // Grid labels outside the plot area; one step for both axes, so the grid is square.
  const Ticks east_ticks = MakeTicks(e0, e1, 6);
  const Ticks north_ticks = MakeTicks(n0, n1, 6, east_ticks.step);
  for (double e : east_ticks.values) {
    svg += fmt::format("<text x='{}' y='{}' text-anchor='middle'>{}</text>", Num(kLeft + px(e)),
                       Num(kTop + plot_h + 15), Num(e, east_ticks.decimals));
  }
  for (double n : north_ticks.values) {
    svg += fmt::format("<text x='{}' y='{}' text-anchor='end'>{}</text>", Num(kLeft - 5),
                       Num(kTop + py(n) + 4), Num(n, north_ticks.decimals));
  }
  svg += fmt::format("<text x='{}' y='{}' text-anchor='middle'>east (m)</text>",
                     Num(kLeft + plot_w / 2), Num(height - 2));
  svg += fmt::format(
      "<text x='12' y='{0}' text-anchor='middle' transform='rotate(-90 12 {0})'>north (m)</text>",
      Num(kTop + plot_h / 2));

  // The plot area is a nested viewport: it clips what lies outside without a clipPath id.
  svg += fmt::format("<svg x='{}' y='{}' width='{}' height='{}' viewBox='0 0 {} {}'>", Num(kLeft),
                     Num(kTop), Num(plot_w), Num(plot_h), Num(plot_w), Num(plot_h));
  svg += "<rect width='100%' height='100%' fill='#f7f7f4'/>";
  if (!mime.empty()) {
    const MapBackground& b = *figure.background;
    svg += fmt::format(
        "<image x='{}' y='{}' width='{}' height='{}' preserveAspectRatio='none' "
        "href='data:{};base64,{}'/>",
        Num(px(b.west_m)), Num(py(b.north_m)), Num((b.east_m - b.west_m) * scale),
        Num((b.north_m - b.south_m) * scale), mime, Base64Encode(b.encoded));
  }
  const std::string grid_colour = mime.empty() ? "#000" : "#fff";
  const double grid_opacity = mime.empty() ? 0.09 : 0.35;
  for (double e : east_ticks.values) {
    svg +=
        fmt::format("<line x1='{0}' y1='0' x2='{0}' y2='{1}' stroke='{2}' stroke-opacity='{3}'/>",
                    Num(px(e)), Num(plot_h), grid_colour, Num(grid_opacity, 2));
  }
  for (double n : north_ticks.values) {
    svg +=
        fmt::format("<line x1='0' y1='{0}' x2='{1}' y2='{0}' stroke='{2}' stroke-opacity='{3}'/>",
                    Num(py(n)), Num(plot_w), grid_colour, Num(grid_opacity, 2));
  }

  // Every halo goes down before any line: a halo drawn after a line would whiten it out where two
  // tracks run together over imagery (estimated and GPS tracks often do).
  std::vector<std::vector<std::string>> runs_of(figure.polylines.size());
  for (std::size_t i = 0; i < figure.polylines.size(); ++i) {
    runs_of[i] = PolylineRuns(figure.polylines[i].points, [&](const EnPoint& p) {
      return std::pair{px(p.east_m), py(p.north_m)};
    });
  }
  if (!mime.empty()) {  // a light halo keeps the lines readable over imagery
    for (std::size_t i = 0; i < figure.polylines.size(); ++i) {
      for (const std::string& points : runs_of[i]) {
        svg += fmt::format(
            "<polyline points='{}' fill='none' stroke='#fff' stroke-opacity='0.7' "
            "stroke-width='{}' stroke-linejoin='round' stroke-linecap='round'/>",
            points, Num(figure.polylines[i].width_px + 2.5));
      }
    }
  }
  Legend legend;
  for (std::size_t i = 0; i < figure.polylines.size(); ++i) {
    const MapPolyline& line = figure.polylines[i];
    for (const std::string& points : runs_of[i]) {
      svg += fmt::format(
          "<polyline points='{}' fill='none' stroke='{}' stroke-width='{}' "
          "stroke-linejoin='round' stroke-linecap='round'{}>{}</polyline>",
          points, EscapeHtml(line.colour), Num(line.width_px),
          DashAttribute(line.dashed, line.width_px), Title(line.name));
    }
    if (!runs_of[i].empty()) {
      legend.Add(LineSwatch(line.colour, line.dashed, line.width_px), line.name);
    }
  }
  bool any_tolerance = false;
  for (const MapMarker& m : figure.markers) {
    if (!IsFinite(m.position.east_m) || !IsFinite(m.position.north_m)) continue;
    const std::string colour = m.colour.empty() ? StateColour(m.legend) : m.colour;
    const double x = px(m.position.east_m);
    const double y = py(m.position.north_m);
    if (m.tolerance_m > 0) {
      any_tolerance = true;
      svg += fmt::format(
          "<circle cx='{}' cy='{}' r='{}' fill='{}' fill-opacity='0.12' stroke='{}' "
          "stroke-width='1.2' stroke-dasharray='4 3'/>",
          Num(x), Num(y), Num(m.tolerance_m * scale), EscapeHtml(colour), EscapeHtml(colour));
    }
    svg += fmt::format(
        "<circle cx='{}' cy='{}' r='{}' fill='{}' stroke='#fff' stroke-width='{}'>{}"
        "</circle>",
        Num(x), Num(y), Num(m.radius_px), EscapeHtml(colour), m.radius_px > 4 ? "1.5" : "0.6",
        Title(m.tooltip.empty() ? m.label : m.tooltip));
    if (!m.label.empty()) {
      svg += fmt::format("<text class='lbl' x='{}' y='{}'>{}</text>", Num(x + m.radius_px + 4),
                         Num(y + 4), EscapeHtml(m.label));
    }
    legend.Add(DotSwatch(colour), m.legend);
  }

  // Scale bar (bottom left) and north arrow (top right).
  const double bar_m = NiceStep(plot_w / scale, 5);
  const double bar_px = bar_m * scale;
  svg += fmt::format(
      "<rect x='8' y='{}' width='{}' height='26' fill='#fff' fill-opacity='0.8' rx='3'/>"
      "<line x1='14' y1='{}' x2='{}' y2='{}' stroke='#222' stroke-width='3'/>"
      "<text x='14' y='{}' fill='#222'>{} m</text>",
      Num(plot_h - 34), Num(std::max(bar_px, 44.0) + 12), Num(plot_h - 14), Num(14 + bar_px),
      Num(plot_h - 14), Num(plot_h - 18),
      Num(bar_m, std::max(0, -static_cast<int>(std::floor(std::log10(bar_m) + 1e-9)))));
  svg += fmt::format(
      "<g transform='translate({} 10)'><rect x='-11' y='-2' width='22' height='34' fill='#fff' "
      "fill-opacity='0.8' rx='3'/><path d='M0 2 L6 16 L0 12 L-6 16 Z' fill='#222'/>"
      "<text x='0' y='29' text-anchor='middle' fill='#222'>N</text></g>",
      Num(plot_w - 18));
  svg += "<rect width='100%' height='100%' fill='none' stroke='#bbb'/></svg></svg>";

  std::string caption = figure.caption;
  if (!caption.empty() && caption.back() != '.') caption += '.';
  caption += std::string(caption.empty() ? "" : " ") +
             "North up, equal scale; axes in metres east and north of the local origin.";
  if (any_tolerance) caption += " Dashed circles: tolerance on the ground.";
  if (!mime.empty() && !figure.background->attribution.empty()) {
    caption += " Background: " + figure.background->attribution + ".";
  } else if (figure.background && mime.empty()) {
    caption += " (The background could not be shown: not a PNG or JPEG, or an empty extent.)";
  }
  return Figure(svg, legend.Html(), caption);
}

// --- Gantt chart ----------------------------------------------------------------------------

std::string RenderGantt(const GanttChart& chart) {
  double t0 = std::numeric_limits<double>::infinity();
  double t1 = -t0;
  for (const GanttRow& row : chart.rows) {
    for (const GanttSpan& s : row.spans) {
      if (IsFinite(s.start_s) && IsFinite(s.end_s)) {
        t0 = std::min({t0, s.start_s, s.end_s});
        t1 = std::max({t1, s.start_s, s.end_s});
      }
    }
    for (const GanttInstant& m : row.instants) {
      if (IsFinite(m.t_s)) {
        t0 = std::min(t0, m.t_s);
        t1 = std::max(t1, m.t_s);
      }
    }
  }
  if (!(t1 >= t0) || chart.rows.empty()) {
    return NoData(chart.caption, "no activities or observations to chart");
  }
  if (chart.start_s) t0 = *chart.start_s;
  if (chart.end_s) t1 = *chart.end_s;
  if (!(t1 > t0)) t1 = t0 + 1;
  const bool minutes = t1 - t0 > 1200;
  const double unit_s = minutes ? 60 : 1;

  constexpr double kLabelW = 170;
  constexpr double kRight = 14;
  constexpr double kTop = 6;
  constexpr double kRowH = 22;
  constexpr double kBar = 14;
  constexpr double kAxisH = 34;
  const double width = std::max(400.0, chart.width_px);
  const double plot_w = width - kLabelW - kRight;
  const double plot_h = kRowH * static_cast<double>(chart.rows.size());
  const double height = kTop + plot_h + kAxisH;
  const auto px = [&](double t) { return kLabelW + (t - t0) / (t1 - t0) * plot_w; };
  const auto clamp_x = [&](double t) { return std::clamp(px(t), kLabelW, kLabelW + plot_w); };

  std::string svg = SvgOpen(width, height, chart.caption.empty() ? "timeline" : chart.caption);
  for (std::size_t r = 0; r < chart.rows.size(); ++r) {
    if (r % 2 == 1) {
      svg += fmt::format("<rect x='0' y='{}' width='{}' height='{}' fill='#f6f6f6'/>",
                         Num(kTop + kRowH * r), Num(kLabelW + plot_w), Num(kRowH));
    }
  }
  const Ticks ticks = MakeTicks(t0 / unit_s, t1 / unit_s, 8);
  for (double v : ticks.values) {
    const double x = px(v * unit_s);
    svg += fmt::format(
        "<line x1='{0}' y1='{1}' x2='{0}' y2='{2}' stroke='#000' stroke-opacity='0.1'/>"
        "<text x='{0}' y='{3}' text-anchor='middle'>{4}</text>",
        Num(x), Num(kTop), Num(kTop + plot_h + 4), Num(kTop + plot_h + 16), Num(v, ticks.decimals));
  }
  svg += fmt::format("<text x='{}' y='{}' text-anchor='middle'>mission time ({})</text>",
                     Num(kLabelW + plot_w / 2), Num(height - 3), minutes ? "min" : "s");
  svg += fmt::format("<line x1='{0}' y1='{1}' x2='{0}' y2='{2}' stroke='#999'/>", Num(kLabelW),
                     Num(kTop), Num(kTop + plot_h));

  std::vector<std::pair<std::string, std::string>> categories = chart.category_colours;
  const auto colour_of = [&](const std::string& category) {
    for (const auto& [name, colour] : categories) {
      if (name == category) return colour;
    }
    categories.emplace_back(category, StateColour(category));
    return categories.back().second;
  };
  std::vector<std::pair<std::string, std::string>> instant_kinds;
  const auto time_text = [&](double t) { return Num(t / unit_s, minutes ? 1 : 0); };
  const char* unit = minutes ? " min" : " s";
  std::set<std::string> used_categories;
  for (std::size_t r = 0; r < chart.rows.size(); ++r) {
    const GanttRow& row = chart.rows[r];
    const double y_mid = kTop + kRowH * r + kRowH / 2;
    svg += fmt::format("<text x='{}' y='{}' text-anchor='end' fill='#222'>{}{}</text>",
                       Num(kLabelW - 8), Num(y_mid + 4), EscapeHtml(Shorten(row.label, 26)),
                       Title(row.label));
    for (const GanttSpan& s : row.spans) {
      if (!IsFinite(s.start_s) || !IsFinite(s.end_s)) continue;
      const double a = clamp_x(std::min(s.start_s, s.end_s));
      const double b = clamp_x(std::max(s.start_s, s.end_s));
      const std::string colour = colour_of(s.category);
      used_categories.insert(s.category);
      const std::string tooltip = !s.tooltip.empty()
                                      ? s.tooltip
                                      : fmt::format("{}: {} {}-{}{}", row.label, s.category,
                                                    time_text(s.start_s), time_text(s.end_s), unit);
      svg += fmt::format(
          "<rect x='{}' y='{}' width='{}' height='{}' fill='{}' stroke='#000' "
          "stroke-opacity='0.25' stroke-width='0.6'>{}</rect>",
          Num(a), Num(y_mid - kBar / 2), Num(std::max(b - a, 1.5)), Num(kBar), EscapeHtml(colour),
          Title(tooltip));
    }
    for (const GanttInstant& m : row.instants) {
      if (!IsFinite(m.t_s) || m.t_s < t0 || m.t_s > t1) continue;
      const std::string colour = m.colour.empty() ? StateColour(m.label) : m.colour;
      if (std::none_of(instant_kinds.begin(), instant_kinds.end(),
                       [&](const auto& k) { return k.first == m.label; })) {
        instant_kinds.emplace_back(m.label, colour);
      }
      const std::string tooltip = !m.tooltip.empty() ? m.tooltip
                                                     : fmt::format("{}: {} at {}{}", row.label,
                                                                   m.label, time_text(m.t_s), unit);
      const double x = px(m.t_s);
      svg += fmt::format(
          "<path d='M{0} {1} L{2} {3} L{0} {4} L{5} {3} Z' fill='{6}' stroke='#222' "
          "stroke-width='0.8'>{7}</path>",
          Num(x), Num(y_mid - 7), Num(x + 6), Num(y_mid), Num(y_mid + 7), Num(x - 6),
          EscapeHtml(colour), Title(tooltip));
    }
  }
  svg += fmt::format("<rect x='{}' y='{}' width='{}' height='{}' fill='none' stroke='#bbb'/>",
                     Num(kLabelW), Num(kTop), Num(plot_w), Num(plot_h));
  svg += "</svg>";

  Legend legend;
  for (const auto& [name, colour] : categories) {
    if (used_categories.count(name)) legend.Add(BoxSwatch(colour), name);
  }
  for (const auto& [name, colour] : instant_kinds) legend.Add(DiamondSwatch(colour), name);
  std::string caption = chart.caption;
  if (!caption.empty() && caption.back() != '.') caption += '.';
  caption += fmt::format("{}Time in mission {}; hover a bar or a marker for details.",
                         caption.empty() ? "" : " ", minutes ? "minutes" : "seconds");
  return Figure(svg, legend.Html(), caption);
}

// --- Line plot ------------------------------------------------------------------------------

std::string RenderPlot(const LinePlot& plot) {
  double x0 = std::numeric_limits<double>::infinity();
  double x1 = -x0;
  double y0 = x0;
  double y1 = -x0;
  bool any = false;
  for (const PlotSeries& s : plot.series) {
    assert(s.x.size() == s.y.size() && "a series needs one y per x");
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!IsFinite(s.x[i]) || !IsFinite(s.y[i])) continue;
      any = true;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (!any) return NoData(plot.caption, "no values to plot");
  for (const PlotInterval& iv : plot.intervals) {
    if (IsFinite(iv.x_start) && IsFinite(iv.x_end)) {
      x0 = std::min({x0, iv.x_start, iv.x_end});
      x1 = std::max({x1, iv.x_start, iv.x_end});
    }
  }
  for (const PlotReference& r : plot.references) {
    if (IsFinite(r.y)) {
      y0 = std::min(y0, r.y);
      y1 = std::max(y1, r.y);
    }
  }
  if (plot.y_from_zero) {
    y0 = std::min(y0, 0.0);
    y1 = std::max(y1, 0.0);
  }
  if (plot.y_min) y0 = *plot.y_min;
  if (plot.y_max) y1 = *plot.y_max;
  if (!(x1 > x0)) {
    x0 -= 1;
    x1 += 1;
  }
  if (!(y1 > y0)) {
    const double d = std::max(1.0, std::abs(y0) * 0.1);
    y0 -= d;
    y1 += d;
  }
  const Ticks y_ticks = MakeTicks(y0, y1, 5);
  if (!plot.y_min) y0 = std::floor(y0 / y_ticks.step + 1e-9) * y_ticks.step;
  if (!plot.y_max) y1 = std::ceil(y1 / y_ticks.step - 1e-9) * y_ticks.step;
  const Ticks y_axis = MakeTicks(y0, y1, 5, y_ticks.step);
  const Ticks x_axis = MakeTicks(x0, x1, 8);

  constexpr double kLeft = 66;
  constexpr double kRight = 16;
  constexpr double kTop = 12;
  constexpr double kBottom = 44;
  const double width = std::max(300.0, plot.width_px);
  const double height = std::max(160.0, plot.height_px);
  const double plot_w = width - kLeft - kRight;
  const double plot_h = height - kTop - kBottom;
  const auto px = [&](double x) { return kLeft + (x - x0) / (x1 - x0) * plot_w; };
  const auto py = [&](double y) { return kTop + (y1 - y) / (y1 - y0) * plot_h; };
  const auto axis_title = [](const std::string& label, const std::string& unit) {
    return EscapeHtml(unit.empty() ? label : label + " (" + unit + ")");
  };

  std::string svg = SvgOpen(width, height, plot.caption.empty() ? "plot" : plot.caption);
  Legend legend;
  for (const PlotInterval& iv : plot.intervals) {
    if (!IsFinite(iv.x_start) || !IsFinite(iv.x_end)) continue;
    const double a = px(std::min(iv.x_start, iv.x_end));
    const double b = px(std::max(iv.x_start, iv.x_end));
    svg += fmt::format(
        "<rect x='{}' y='{}' width='{}' height='{}' fill='{}' fill-opacity='0.16'>{}</rect>",
        Num(a), Num(kTop), Num(std::max(b - a, 1.0)), Num(plot_h), EscapeHtml(iv.colour),
        Title(fmt::format("{}: {}-{} {}", iv.label, Num(iv.x_start, 1), Num(iv.x_end, 1),
                          plot.x_unit)));
    legend.Add(BoxSwatch(iv.colour, 0.3), iv.label);
  }
  for (double v : y_axis.values) {
    svg += fmt::format(
        "<line x1='{0}' y1='{1}' x2='{2}' y2='{1}' stroke='#000' stroke-opacity='0.09'/>"
        "<text x='{3}' y='{4}' text-anchor='end'>{5}</text>",
        Num(kLeft), Num(py(v)), Num(kLeft + plot_w), Num(kLeft - 6), Num(py(v) + 4),
        Num(v, y_axis.decimals));
  }
  for (double v : x_axis.values) {
    svg += fmt::format(
        "<line x1='{0}' y1='{1}' x2='{0}' y2='{2}' stroke='#000' stroke-opacity='0.09'/>"
        "<text x='{0}' y='{3}' text-anchor='middle'>{4}</text>",
        Num(px(v)), Num(kTop), Num(kTop + plot_h), Num(kTop + plot_h + 15),
        Num(v, x_axis.decimals));
  }
  svg += fmt::format("<text x='{}' y='{}' text-anchor='middle'>{}</text>", Num(kLeft + plot_w / 2),
                     Num(height - 8), axis_title(plot.x_label, plot.x_unit));
  svg += fmt::format(
      "<text x='14' y='{0}' text-anchor='middle' transform='rotate(-90 14 {0})'>{1}</text>",
      Num(kTop + plot_h / 2), axis_title(plot.y_label, plot.y_unit));
  // Data in a nested viewport over the plot area, so a fixed y range clips instead of spilling.
  svg += fmt::format("<svg x='{0}' y='{1}' width='{2}' height='{3}' viewBox='{0} {1} {2} {3}'>",
                     Num(kLeft), Num(kTop), Num(plot_w), Num(plot_h));
  for (const PlotReference& r : plot.references) {
    if (!IsFinite(r.y)) continue;
    svg += fmt::format(
        "<line x1='{0}' y1='{1}' x2='{2}' y2='{1}' stroke='{3}' stroke-width='1.5' "
        "stroke-dasharray='6 4'>{4}</line>",
        Num(kLeft), Num(py(r.y)), Num(kLeft + plot_w), EscapeHtml(r.colour),
        Title(r.label + ": " + Num(r.y, y_axis.decimals + 1) + " " + plot.y_unit));
    svg += fmt::format("<text class='lbl' x='{}' y='{}' text-anchor='end'>{}</text>",
                       Num(kLeft + plot_w - 6), Num(py(r.y) - 5), EscapeHtml(r.label));
  }
  for (const PlotSeries& s : plot.series) {
    std::vector<std::pair<double, double>> points;
    const std::size_t n = std::min(s.x.size(), s.y.size());
    for (std::size_t i = 0; i < n; ++i) {
      if (s.step && i > 0 && IsFinite(s.y[i - 1]) && IsFinite(s.y[i])) {
        points.emplace_back(s.x[i], s.y[i - 1]);
      }
      points.emplace_back(s.x[i], s.y[i]);
    }
    const auto runs = PolylineRuns(points, [&](const std::pair<double, double>& p) {
      return std::pair{IsFinite(p.first) ? px(p.first) : p.first,
                       IsFinite(p.second) ? py(p.second) : p.second};
    });
    for (const std::string& run : runs) {
      svg += fmt::format(
          "<polyline points='{}' fill='none' stroke='{}' stroke-width='1.8' "
          "stroke-linejoin='round'{}>{}</polyline>",
          run, EscapeHtml(s.colour), DashAttribute(s.dashed, 1.5), Title(s.name));
    }
    if (s.markers || n == 1) {
      for (std::size_t i = 0; i < n; ++i) {
        if (!IsFinite(s.x[i]) || !IsFinite(s.y[i])) continue;
        svg += fmt::format("<circle cx='{}' cy='{}' r='2.6' fill='{}'/>", Num(px(s.x[i])),
                           Num(py(s.y[i])), EscapeHtml(s.colour));
      }
    }
    if (!runs.empty()) legend.Add(LineSwatch(s.colour, s.dashed, 1.8), s.name);
  }
  svg += "</svg>";
  for (const PlotReference& r : plot.references)
    legend.Add(LineSwatch(r.colour, true, 1.5), r.label);
  svg += fmt::format("<rect x='{}' y='{}' width='{}' height='{}' fill='none' stroke='#bbb'/>",
                     Num(kLeft), Num(kTop), Num(plot_w), Num(plot_h));
  svg += "</svg>";
  return Figure(svg, legend.Html(), plot.caption);
}

// --- Table and summary ----------------------------------------------------------------------

std::string RenderTable(const Table& table) {
  if (table.rows.empty()) return NoData(table.caption, "the table has no rows");
  std::string html = "<table class='data'>";
  if (!table.header.empty()) {
    html += "<thead><tr>";
    for (const std::string& h : table.header) html += "<th>" + EscapeHtml(h) + "</th>";
    html += "</tr></thead>";
  }
  html += "<tbody>";
  for (const auto& row : table.rows) {
    html += "<tr>";
    for (const std::string& cell : row) {
      html += (IsNumber(cell) ? "<td class='num'>" : "<td>") + EscapeHtml(cell) + "</td>";
    }
    html += "</tr>";
  }
  html += "</tbody></table>";
  return Figure(html, "", table.caption);
}

std::string RenderKeyValues(const KeyValues& values) {
  if (values.empty()) return "<div class='nodata'>No data: nothing to summarize</div>";
  std::string html = "<dl class='kv'>";
  for (const auto& [key, value] : values) {
    html += "<dt>" + EscapeHtml(key) + "</dt><dd>" + EscapeHtml(value) + "</dd>";
  }
  return html + "</dl>";
}

// --- The page -------------------------------------------------------------------------------

ReportSection::ReportSection(std::string id, std::string heading)
    : id_(std::move(id)), heading_(std::move(heading)) {}

ReportSection& ReportSection::Paragraph(std::string_view text) {
  body_ += "<p>" + EscapeHtml(text) + "</p>";
  return *this;
}
ReportSection& ReportSection::Summary(const KeyValues& values) {
  body_ += RenderKeyValues(values);
  return *this;
}
ReportSection& ReportSection::Map(const MapFigure& figure) {
  body_ += RenderMap(figure);
  return *this;
}
ReportSection& ReportSection::Gantt(const GanttChart& chart) {
  body_ += RenderGantt(chart);
  return *this;
}
ReportSection& ReportSection::Plot(const LinePlot& plot) {
  body_ += RenderPlot(plot);
  return *this;
}
ReportSection& ReportSection::AddTable(const Table& table) {
  body_ += RenderTable(table);
  return *this;
}
ReportSection& ReportSection::BulletList(const std::vector<std::string>& items) {
  body_ += "<ul>";
  for (const std::string& item : items) body_ += "<li>" + EscapeHtml(item) + "</li>";
  body_ += "</ul>";
  return *this;
}
ReportSection& ReportSection::Preformatted(std::string_view text) {
  body_ += "<pre>" + EscapeHtml(text) + "</pre>";
  return *this;
}

HtmlReport::HtmlReport(std::string title, std::string subtitle)
    : title_(std::move(title)), subtitle_(std::move(subtitle)) {}

ReportSection& HtmlReport::AddSection(std::string id, std::string heading) {
  assert(!id.empty() &&
         id.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_-") == std::string::npos &&
         "section ids are [a-z0-9_-]");
  assert(std::none_of(sections_.begin(), sections_.end(),
                      [&](const ReportSection& s) { return s.id() == id; }) &&
         "section ids are unique");
  return sections_.emplace_back(std::move(id), std::move(heading));
}

std::string HtmlReport::Render() const {
  std::string html =
      "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
      "<meta name='viewport' content='width=device-width, initial-scale=1'><title>" +
      EscapeHtml(title_) + "</title><style>" + kStyle + "</style></head>\n<body><header><h1>" +
      EscapeHtml(title_) + "</h1>";
  if (!subtitle_.empty()) html += "<p class='sub'>" + EscapeHtml(subtitle_) + "</p>";
  if (!sections_.empty()) {
    html += "<nav>";
    for (const ReportSection& s : sections_) {
      html += "<a href=\"#" + s.id() + "\">" + EscapeHtml(s.heading()) + "</a>";
    }
    html += "</nav>";
  }
  html += "</header>\n<main>\n";
  for (const ReportSection& s : sections_) {
    html += "<section id=\"" + s.id() + "\"><h2>" + EscapeHtml(s.heading()) + "</h2>" + s.body() +
            "</section>\n";
  }
  html +=
      "</main>\n<footer>Written by aeroasis. Self-contained: no scripts, no external "
      "resources.</footer>\n</body></html>\n";
  return html;
}

Status HtmlReport::Write(const std::string& path) const {
  const std::string html = Render();
  return WriteFileAtomically(path, html.data(), html.size());
}

}  // namespace aeroasis
