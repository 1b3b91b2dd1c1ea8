#include "aeroasis/vehicle/recorded_flight.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <exiv2/exiv2.hpp>
#include <filesystem>
#include <map>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include "aeroasis/core/atomic_file.hpp"
#include "aeroasis/core/csv.hpp"
#include "aeroasis/core/read_file.hpp"
#include "aeroasis/core/time_format.hpp"
#include "aeroasis/core/utf8.hpp"
#include "aeroasis/vehicle/image_io.hpp"
#include "camera_database.hpp"

namespace aeroasis {
namespace {

namespace fs = std::filesystem;

constexpr const char* kPosesFile = "poses.csv";
constexpr const char* kTruthFile = "truth.csv";
constexpr const char* kCameraFile = "camera.yaml";
constexpr int kJpegQuality = 92;
// Larger than any camera we fly; a bigger value in a file is a typo or corruption.
constexpr int kMaxImageSidePx = 100000;

constexpr const char* kPosesHeader =
    "filename,lat,lon,alt,timestamp,yaw,height_agl_m,pitch_deg,roll_deg,groundspeed_mps,"
    "airspeed_mps,w,h";
constexpr const char* kTruthHeader =
    "filename,t_s,lat,lon,alt,east_m,north_m,up_m,vel_east_mps,vel_north_mps,vel_up_mps,yaw_deg,"
    "pitch_deg,roll_deg,airspeed_mps,height_agl_m,wind_east_mps,wind_north_mps,wind_up_mps,"
    "battery_soc";

// ---------------------------------------------------------------------------------------------
// Text helpers

std::string ToLower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

// The whole cell must be a finite number: from_chars alone would accept "12abc" as 12 and
// "nan" as NaN, both of which must be reported instead.
std::optional<double> ParseFiniteDouble(std::string_view text) {
  text = TrimWhitespace(text);
  if (text.empty()) return std::nullopt;
  if (text.front() == '+') text.remove_prefix(1);
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

std::optional<int> ParseInt(std::string_view text) {
  text = TrimWhitespace(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  int value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

// "YYYY:MM:DD" (EXIF's date separator) as ISO "YYYY-MM-DD", or nullopt when malformed.
std::optional<std::string> ExifDateToIso(std::string_view text) {
  text = TrimWhitespace(text);
  if (text.size() < 10 || text[4] != ':' || text[7] != ':') return std::nullopt;
  std::string iso(text);
  iso[4] = '-';
  iso[7] = '-';
  return iso;
}

// Lines with their 1-based numbers, CR of CRLF files and a UTF-8 byte-order mark removed.
std::vector<std::pair<int, std::string>> SplitLines(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<std::pair<int, std::string>> lines;
  int number = 0;
  while (!text.empty()) {
    const std::size_t newline = text.find('\n');
    std::string_view line = text.substr(0, newline);
    text.remove_prefix(newline == std::string_view::npos ? text.size() : newline + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.emplace_back(++number, std::string(line));
  }
  return lines;
}

// ---------------------------------------------------------------------------------------------
// poses.csv

struct NumberRule {
  const char* what;
  double min;
  double max;
};

// Bounds wide enough for any real flight on Earth (or a generated world), tight enough to catch a
// swapped column or a unit mix-up.
constexpr NumberRule kLatitude{"a latitude", -90, 90};
constexpr NumberRule kLongitude{"a longitude", -180, 180};
constexpr NumberRule kAltitude{"an altitude in metres", -10000, 100000};
constexpr NumberRule kYaw{"a yaw in degrees", -360, 360};
constexpr NumberRule kHeightAgl{"a height above ground in metres", -1000, 100000};
constexpr NumberRule kPitch{"a pitch in degrees", -90, 90};
constexpr NumberRule kRoll{"a roll in degrees", -180, 180};
constexpr NumberRule kSpeed{"a speed in m/s", 0, 1000};

class CsvRow {
 public:
  CsvRow(const std::string& path, int line, const std::vector<std::string>& header,
         const std::vector<std::string>& cells)
      : path_(path), line_(line), header_(header), cells_(cells) {}

  Result<double> Required(std::size_t column, const NumberRule& rule) const {
    auto value = Optional(column, rule);
    if (!value) return tl::unexpected(value.error());
    if (!*value) return Fail(Expected(column, rule));
    return **value;
  }

  // An absent column or an empty cell both mean "not recorded".
  Result<std::optional<double>> Optional(std::optional<std::size_t> column,
                                         const NumberRule& rule) const {
    if (!column || cells_[*column].empty()) return std::optional<double>();
    const auto value = ParseFiniteDouble(cells_[*column]);
    if (!value || *value < rule.min || *value > rule.max) return Fail(Expected(*column, rule));
    return value;
  }

  Result<int> ImageSide(std::optional<std::size_t> column) const {
    if (!column || cells_[*column].empty()) return 0;
    const auto value = ParseInt(cells_[*column]);
    if (!value || *value < 1 || *value > kMaxImageSidePx) {
      return Fail(
          fmt::format("{}, column '{}': expected an image size in pixels in [1, {}], got '{}'",
                      Where(), header_[*column], kMaxImageSidePx, cells_[*column]));
    }
    return *value;
  }

  const std::string& Cell(std::size_t column) const { return cells_[column]; }
  std::string Where() const { return fmt::format("{}: line {}", path_, line_); }
  std::string WhereColumn(std::size_t column) const {
    return fmt::format("{}, column '{}'", Where(), header_[column]);
  }

 private:
  std::string Expected(std::size_t column, const NumberRule& rule) const {
    return fmt::format("{}: expected {} in [{}, {}], got '{}'", WhereColumn(column), rule.what,
                       rule.min, rule.max, cells_[column]);
  }

  const std::string& path_;
  int line_;
  const std::vector<std::string>& header_;
  const std::vector<std::string>& cells_;
};

struct PoseColumns {
  std::size_t filename = 0, lat = 0, lon = 0, alt = 0, timestamp = 0, yaw = 0;
  std::optional<std::size_t> height_agl, pitch, roll, groundspeed, airspeed, width, height;
  std::optional<std::size_t> camera_time, original_width;
};

Result<PoseColumns> FindPoseColumns(const std::string& path,
                                    const std::vector<std::string>& header) {
  std::map<std::string, std::size_t, std::less<>> index;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i].empty()) {
      return Fail(fmt::format("{}: line 1: header cell {} is empty", path, i + 1));
    }
    if (!index.emplace(header[i], i).second) {
      return Fail(fmt::format("{}: line 1: column '{}' appears twice", path, header[i]));
    }
  }
  const auto find = [&](std::string_view name) -> std::optional<std::size_t> {
    const auto it = index.find(name);
    if (it == index.end()) return std::nullopt;
    return it->second;
  };
  // A flight folder may come from different autopilots, which name the same quantity
  // differently; the first name present wins for the whole file so one flight never mixes
  // semantics (e.g. AGL on some rows, above-take-off on others).
  const auto find_first = [&](std::string_view a, std::string_view b) {
    const auto first = find(a);
    return first ? first : find(b);
  };

  PoseColumns columns;
  const std::array<std::pair<const char*, std::size_t*>, 6> required = {{
      {"filename", &columns.filename},
      {"lat", &columns.lat},
      {"lon", &columns.lon},
      {"alt", &columns.alt},
      {"timestamp", &columns.timestamp},
      {"yaw", &columns.yaw},
  }};
  for (const auto& [name, slot] : required) {
    const auto column = find(name);
    if (!column) {
      return Fail(
          fmt::format("{}: missing column '{}' (the header must start with "
                      "filename,lat,lon,alt,timestamp,yaw)",
                      path, name));
    }
    *slot = *column;
  }
  columns.height_agl = find_first("height_agl_m", "rel_alt_m");
  columns.pitch = find_first("pitch_deg", "flight_pitch_deg");
  columns.roll = find_first("roll_deg", "flight_roll_deg");
  columns.groundspeed = find("groundspeed_mps");
  columns.airspeed = find("airspeed_mps");
  columns.camera_time = find("camera_time_local");
  columns.width = find("w");
  columns.height = find("h");
  columns.original_width = find("orig_w");
  return columns;
}

bool IsPlainFilename(std::string_view name) {
  return !name.empty() && name != "." && name != ".." &&
         name.find_first_of("/\\,\"\r\n") == std::string_view::npos;
}

struct PosesTable {
  std::vector<RecordedFrame> frames;
  bool timestamps_utc = false;
};

Result<PosesTable> ReadPosesCsv(const fs::path& directory) {
  const fs::path csv_path = directory / kPosesFile;
  const std::string path = csv_path.string();
  const auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  const auto lines = SplitLines(*text);
  if (lines.empty() || TrimWhitespace(lines.front().second).empty()) {
    return Fail(
        fmt::format("{}: line 1: expected a header row (filename,lat,lon,alt,timestamp,yaw"
                    ",...), got an empty line",
                    path));
  }
  const auto header = SplitCsvLine(lines.front().second);
  if (!header) return Fail(fmt::format("{}: line 1: {}", path, header.error().message));
  const auto columns = FindPoseColumns(path, *header);
  if (!columns) return tl::unexpected(columns.error());
  const PoseColumns& col = *columns;

  PosesTable table;
  std::optional<std::pair<int, bool>> first_clock;  // line and is_utc of the first timestamp
  std::map<std::string, int, std::less<>> line_of_file;
  for (std::size_t l = 1; l < lines.size(); ++l) {
    const auto& [line_number, line] = lines[l];
    // A trailing newline (or a blank separator line) is not a row.
    if (TrimWhitespace(line).empty()) continue;
    const auto cells = SplitCsvLine(line);
    if (!cells)
      return Fail(fmt::format("{}: line {}: {}", path, line_number, cells.error().message));
    if (cells->size() != header->size()) {
      return Fail(fmt::format("{}: line {}: expected {} cells as in the header, got {}{}", path,
                              line_number, header->size(), cells->size(),
                              cells->size() < header->size() ? " (truncated row?)" : ""));
    }
    const CsvRow row(path, line_number, *header, *cells);

    RecordedFrame frame;
    frame.filename = row.Cell(col.filename);
    if (!IsPlainFilename(frame.filename)) {
      return Fail(fmt::format("{}: expected an image file name in this folder, got '{}'",
                              row.WhereColumn(col.filename), frame.filename));
    }
    if (const auto [it, inserted] = line_of_file.emplace(frame.filename, line_number); !inserted) {
      return Fail(fmt::format("{}: image '{}' is already listed on line {}",
                              row.WhereColumn(col.filename), frame.filename, it->second));
    }
    std::error_code ec;
    const fs::path image_path = directory / frame.filename;
    if (!fs::is_regular_file(image_path, ec)) {
      return Fail(fmt::format("{}: image file {} does not exist", row.WhereColumn(col.filename),
                              image_path.string()));
    }

    const auto lat = row.Required(col.lat, kLatitude);
    if (!lat) return tl::unexpected(lat.error());
    const auto lon = row.Required(col.lon, kLongitude);
    if (!lon) return tl::unexpected(lon.error());
    const auto alt = row.Required(col.alt, kAltitude);
    if (!alt) return tl::unexpected(alt.error());
    frame.position = GeoPoint{*lat, *lon, *alt};

    const auto timestamp = ParseIso8601(row.Cell(col.timestamp));
    if (!timestamp) {
      return Fail(fmt::format("{}: {}", row.WhereColumn(col.timestamp), timestamp.error().message));
    }
    if (!first_clock) {
      first_clock = std::make_pair(line_number, timestamp->is_utc);
    } else if (first_clock->second != timestamp->is_utc) {
      // Differences between a UTC time and a zone-less camera time are off by the unknown zone.
      return Fail(fmt::format("{}: '{}' is {} but line {} is {}; one flight needs one clock",
                              row.WhereColumn(col.timestamp), row.Cell(col.timestamp),
                              timestamp->is_utc ? "UTC" : "local time", first_clock->first,
                              first_clock->second ? "UTC" : "local time"));
    }
    frame.timestamp_s = timestamp->seconds;
    if (col.camera_time && !row.Cell(*col.camera_time).empty()) {
      const std::string& cell = row.Cell(*col.camera_time);
      const auto iso = ExifDateToIso(cell);
      const auto exposure =
          iso ? ParseIso8601(*iso) : Result<Timestamp>(Fail("expected YYYY:MM:DD HH:MM:SS"));
      if (!exposure) {
        return Fail(fmt::format("{}: '{}': {}", row.WhereColumn(*col.camera_time), cell,
                                exposure.error().message));
      }
      frame.exposure_time_s = exposure->seconds;
    }

    const std::array<
        std::tuple<std::optional<std::size_t>, const NumberRule*, std::optional<double>*>, 6>
        optional_numbers = {{
            {col.yaw, &kYaw, &frame.yaw_deg},
            {col.height_agl, &kHeightAgl, &frame.height_agl_m},
            {col.pitch, &kPitch, &frame.pitch_deg},
            {col.roll, &kRoll, &frame.roll_deg},
            {col.groundspeed, &kSpeed, &frame.groundspeed_mps},
            {col.airspeed, &kSpeed, &frame.airspeed_mps},
        }};
    for (const auto& [column, rule, slot] : optional_numbers) {
      auto value = row.Optional(column, *rule);
      if (!value) return tl::unexpected(value.error());
      *slot = *value;
    }
    const auto width = row.ImageSide(col.width);
    if (!width) return tl::unexpected(width.error());
    const auto height = row.ImageSide(col.height);
    if (!height) return tl::unexpected(height.error());
    const auto original_width = row.ImageSide(col.original_width);
    if (!original_width) return tl::unexpected(original_width.error());
    frame.width_px = *width;
    frame.height_px = *height;
    frame.original_width_px = *original_width;
    table.frames.push_back(std::move(frame));
  }
  if (table.frames.empty()) {
    return Fail(fmt::format("{}: no frames (expected one row per image after the header)", path));
  }
  table.timestamps_utc = first_clock->second;
  return table;
}

// ---------------------------------------------------------------------------------------------
// EXIF

struct ExifInfo {
  std::optional<GeoPoint> position;
  std::optional<Timestamp> time;
  std::optional<double> exposure_s;  // DateTimeOriginal + SubSecTimeOriginal
  std::optional<double> focal_length_35mm;
  // For the focal length in pixels when there is no 35 mm equivalent (ResolveIntrinsics).
  std::optional<double> focal_length_mm;
  std::optional<double> focal_plane_x_resolution;  // pixels per FocalPlaneResolutionUnit
  std::optional<long> focal_plane_resolution_unit;
  int pixel_x_dimension = 0;  // EXIF PixelXDimension: the width the camera wrote; 0: none
  std::string make;
  std::string model;
  int width_px = 0;  // from the JPEG frame header, not the (often stale) EXIF PixelXDimension
  int height_px = 0;
};

const Exiv2::Exifdatum* FindTag(const Exiv2::ExifData& exif, const char* key) {
  const auto it = exif.findKey(Exiv2::ExifKey(key));
  return it == exif.end() ? nullptr : &*it;
}

std::optional<double> RationalAt(const Exiv2::Exifdatum& datum, long n) {
  if (datum.count() <= n) return std::nullopt;
  const Exiv2::Value& value = datum.value();
  double numerator = 0;
  double denominator = 0;
  // toRational() would squeeze unsigned 32-bit parts into signed ones.
  if (const auto* unsigned_value = dynamic_cast<const Exiv2::URationalValue*>(&value)) {
    numerator = unsigned_value->value_.at(n).first;
    denominator = unsigned_value->value_.at(n).second;
  } else if (datum.typeId() == Exiv2::signedRational) {
    const Exiv2::Rational r = value.toRational(n);
    numerator = r.first;
    denominator = r.second;
  } else {
    const long integer = value.toLong(n);
    if (!value.ok()) return std::nullopt;
    numerator = static_cast<double>(integer);
    denominator = 1;
  }
  if (denominator == 0) return std::nullopt;
  return numerator / denominator;
}

// Degrees from an EXIF degrees/minutes/seconds triple and its N/S or E/W reference.
Result<double> GpsAngle(const Exiv2::ExifData& exif, const char* key, const char* ref_key,
                        char negative_ref, const std::string& file) {
  const auto* angle = FindTag(exif, key);
  const auto* ref = FindTag(exif, ref_key);
  if (angle == nullptr || ref == nullptr) {
    return Fail(fmt::format("{}: no EXIF {} / {}", file, key, ref_key));
  }
  double degrees = 0;
  double scale = 1;
  for (long i = 0; i < 3; ++i, scale /= 60) {
    const auto part = RationalAt(*angle, i);
    if (!part || *part < 0) {
      return Fail(
          fmt::format("{}: EXIF {}: expected three non-negative rationals (deg, min, sec), "
                      "got '{}'",
                      file, key, angle->toString()));
    }
    degrees += *part * scale;
  }
  const std::string ref_text(TrimWhitespace(ref->toString()));
  if (ref_text.size() != 1) {
    return Fail(fmt::format("{}: EXIF {}: expected one letter, got '{}'", file, ref_key, ref_text));
  }
  const char r = static_cast<char>(std::toupper(static_cast<unsigned char>(ref_text[0])));
  return r == negative_ref ? -degrees : degrees;
}

Result<std::optional<GeoPoint>> ExifPosition(const Exiv2::ExifData& exif, const std::string& file) {
  if (FindTag(exif, "Exif.GPSInfo.GPSLatitude") == nullptr &&
      FindTag(exif, "Exif.GPSInfo.GPSLongitude") == nullptr) {
    return std::optional<GeoPoint>();
  }
  const auto lat =
      GpsAngle(exif, "Exif.GPSInfo.GPSLatitude", "Exif.GPSInfo.GPSLatitudeRef", 'S', file);
  if (!lat) return tl::unexpected(lat.error());
  const auto lon =
      GpsAngle(exif, "Exif.GPSInfo.GPSLongitude", "Exif.GPSInfo.GPSLongitudeRef", 'W', file);
  if (!lon) return tl::unexpected(lon.error());
  if (!IsValidLatLon(*lat, *lon)) {
    return Fail(fmt::format("{}: EXIF GPS position ({}, {}) is not a valid latitude/longitude",
                            file, *lat, *lon));
  }
  const auto* altitude = FindTag(exif, "Exif.GPSInfo.GPSAltitude");
  const auto alt = altitude != nullptr ? RationalAt(*altitude, 0) : std::nullopt;
  if (!alt) {
    return Fail(fmt::format(
        "{}: EXIF Exif.GPSInfo.GPSAltitude: expected a rational in metres, "
        "got {}",
        file, altitude != nullptr ? "'" + altitude->toString() + "'" : std::string("nothing")));
  }
  const auto* altitude_ref = FindTag(exif, "Exif.GPSInfo.GPSAltitudeRef");
  // GPSAltitudeRef 1 means the altitude is below sea level.
  const bool below = altitude_ref != nullptr && altitude_ref->toLong(0) == 1;
  return std::optional<GeoPoint>(GeoPoint{*lat, *lon, below ? -*alt : *alt});
}

// The camera clock at the exposure: DateTimeOriginal (+ SubSecTimeOriginal), a zone-less local
// time; nullopt when the image has none.
Result<std::optional<Timestamp>> ExifExposureTime(const Exiv2::ExifData& exif,
                                                  const std::string& file) {
  const auto* original = FindTag(exif, "Exif.Photo.DateTimeOriginal");
  if (original == nullptr) return std::optional<Timestamp>();
  const auto iso = ExifDateToIso(original->toString());
  auto time = iso ? ParseIso8601(*iso) : Result<Timestamp>(Fail("expected YYYY:MM:DD HH:MM:SS"));
  if (!time) {
    return Fail(fmt::format("{}: EXIF Exif.Photo.DateTimeOriginal '{}': {}", file,
                            original->toString(), time.error().message));
  }
  if (const auto* subsec = FindTag(exif, "Exif.Photo.SubSecTimeOriginal")) {
    const std::string digits(TrimWhitespace(subsec->toString()));
    if (!digits.empty() && digits.size() <= 9 &&
        std::all_of(digits.begin(), digits.end(),
                    [](unsigned char c) { return std::isdigit(c) != 0; })) {
      time->seconds += std::stod(digits) / std::pow(10.0, static_cast<double>(digits.size()));
    }
  }
  return std::optional<Timestamp>(*time);
}

// GPS time (UTC) when the image has it, since it does not depend on a camera clock set by hand;
// else the exposure time (ExifExposureTime).
Result<std::optional<Timestamp>> ExifTime(const Exiv2::ExifData& exif, const std::string& file) {
  const auto* gps_date = FindTag(exif, "Exif.GPSInfo.GPSDateStamp");
  const auto* gps_time = FindTag(exif, "Exif.GPSInfo.GPSTimeStamp");
  if (gps_date != nullptr && gps_time != nullptr) {
    const auto date = ExifDateToIso(gps_date->toString());
    const auto midnight =
        date ? ParseIso8601(date->substr(0, 10) + "T00:00:00Z") : Result<Timestamp>(Fail(""));
    if (!midnight) {
      return Fail(fmt::format("{}: EXIF Exif.GPSInfo.GPSDateStamp: expected YYYY:MM:DD, got '{}'",
                              file, gps_date->toString()));
    }
    double seconds_of_day = 0;
    const std::array<double, 3> unit_s = {3600, 60, 1};
    for (long i = 0; i < 3; ++i) {
      const auto part = RationalAt(*gps_time, i);
      if (!part || *part < 0) {
        return Fail(
            fmt::format("{}: EXIF Exif.GPSInfo.GPSTimeStamp: expected three non-negative "
                        "rationals (h, min, s), got '{}'",
                        file, gps_time->toString()));
      }
      seconds_of_day += *part * unit_s[static_cast<std::size_t>(i)];
    }
    return std::optional<Timestamp>(Timestamp{midnight->seconds + seconds_of_day, true});
  }
  return ExifExposureTime(exif, file);
}

Result<ExifInfo> ReadExif(const fs::path& path) {
  const std::string file = path.string();
  try {
    auto image = Exiv2::ImageFactory::open(file);
    if (image.get() == nullptr) return Fail(fmt::format("{}: not a readable image", file));
    image->readMetadata();
    const Exiv2::ExifData& exif = image->exifData();
    ExifInfo info;
    info.width_px = image->pixelWidth();
    info.height_px = image->pixelHeight();
    auto position = ExifPosition(exif, file);
    if (!position) return tl::unexpected(position.error());
    info.position = *position;
    auto time = ExifTime(exif, file);
    if (!time) return tl::unexpected(time.error());
    info.time = *time;
    auto exposure = ExifExposureTime(exif, file);
    if (!exposure) return tl::unexpected(exposure.error());
    if (*exposure) info.exposure_s = (*exposure)->seconds;
    if (const auto* f35 = FindTag(exif, "Exif.Photo.FocalLengthIn35mmFilm")) {
      const long value = f35->toLong(0);
      // 0 is EXIF's "unknown".
      if (f35->value().ok() && value > 0) info.focal_length_35mm = static_cast<double>(value);
    }
    if (const auto* f = FindTag(exif, "Exif.Photo.FocalLength")) {
      info.focal_length_mm = RationalAt(*f, 0);
    }
    if (const auto* r = FindTag(exif, "Exif.Photo.FocalPlaneXResolution")) {
      info.focal_plane_x_resolution = RationalAt(*r, 0);
    }
    if (const auto* u = FindTag(exif, "Exif.Photo.FocalPlaneResolutionUnit")) {
      const long unit = u->toLong(0);
      if (u->value().ok()) info.focal_plane_resolution_unit = unit;
    }
    if (const auto* w = FindTag(exif, "Exif.Photo.PixelXDimension")) {
      const long width = w->toLong(0);
      if (w->value().ok() && width > 0 && width <= kMaxImageSidePx) {
        info.pixel_x_dimension = static_cast<int>(width);
      }
    }
    // ASCII tags, padded with spaces or NULs by some cameras.
    const auto text = [&](const char* key) {
      const auto* tag = FindTag(exif, key);
      if (tag == nullptr) return std::string();
      std::string value = tag->toString();
      value = value.substr(0, value.find('\0'));
      return std::string(TrimWhitespace(value));
    };
    info.make = text("Exif.Image.Make");
    info.model = text("Exif.Image.Model");
    return info;
  } catch (const std::exception& e) {
    return Fail(fmt::format("{}: cannot read the image metadata: {}", file, e.what()));
  }
}

Result<std::vector<fs::path>> ListJpegs(const fs::path& directory) {
  std::vector<fs::path> images;
  std::error_code ec;
  for (fs::directory_iterator it(directory, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string extension = ToLower(it->path().extension().string());
    if ((extension == ".jpg" || extension == ".jpeg") && it->is_regular_file(ec)) {
      images.push_back(it->path());
    }
  }
  if (ec)
    return Fail(fmt::format("{}: cannot list the folder: {}", directory.string(), ec.message()));
  // Directory order is arbitrary; sorting makes the file order (the tie-break for equal
  // timestamps) reproducible.
  std::sort(images.begin(), images.end());
  return images;
}

Result<PosesTable> ReadExifFlight(const fs::path& directory) {
  const auto images = ListJpegs(directory);
  if (!images) return tl::unexpected(images.error());
  if (images->empty()) {
    return Fail(fmt::format("{}: no images (expected *.jpg files and optionally {})",
                            directory.string(), kPosesFile));
  }
  PosesTable table;
  std::optional<std::pair<std::string, bool>> first_clock;  // file and is_utc
  for (const fs::path& image : *images) {
    const auto info = ReadExif(image);
    if (!info) return tl::unexpected(info.error());
    if (!info->position) {
      return Fail(
          fmt::format("{}: no EXIF GPS position and no {} row for it", image.string(), kPosesFile));
    }
    if (!info->time) {
      return Fail(
          fmt::format("{}: no EXIF time (GPSDateStamp/GPSTimeStamp or DateTimeOriginal) "
                      "and no {} row for it",
                      image.string(), kPosesFile));
    }
    if (!first_clock) {
      first_clock = std::make_pair(image.string(), info->time->is_utc);
    } else if (first_clock->second != info->time->is_utc) {
      return Fail(fmt::format("{}: EXIF time is {} but {} has {}; one flight needs one clock",
                              image.string(), info->time->is_utc ? "GPS (UTC)" : "camera local",
                              first_clock->first,
                              first_clock->second ? "GPS (UTC)" : "camera local"));
    }
    RecordedFrame frame;
    frame.filename = image.filename().string();
    frame.position = *info->position;
    frame.timestamp_s = info->time->seconds;
    frame.exposure_time_s = info->exposure_s;
    frame.width_px = info->width_px;
    frame.height_px = info->height_px;
    table.frames.push_back(std::move(frame));
  }
  table.timestamps_utc = first_clock->second;
  return table;
}

// ---------------------------------------------------------------------------------------------
// camera.yaml: a flat list of `key: value` lines, written and read here without a YAML library so
// the vehicle module stays light; comments (#) and blank lines are allowed.

Status ValidateIntrinsics(const CameraIntrinsics& k, const std::string& source) {
  const auto bad_side = [](int side) { return side < 1 || side > kMaxImageSidePx; };
  if (bad_side(k.width_px) || bad_side(k.height_px)) {
    return Fail(fmt::format("{}: width_px/height_px: expected image sizes in [1, {}], got {}x{}",
                            source, kMaxImageSidePx, k.width_px, k.height_px));
  }
  const std::array<std::pair<const char*, double>, 4> values = {
      {{"fx_px", k.fx_px}, {"fy_px", k.fy_px}, {"cx_px", k.cx_px}, {"cy_px", k.cy_px}}};
  for (const auto& [key, value] : values) {
    if (!std::isfinite(value) || value <= 0) {
      return Fail(fmt::format("{}: {}: expected a positive finite number of pixels, got {}", source,
                              key, value));
    }
  }
  return Ok();
}

Result<CameraIntrinsics> ReadCameraYaml(const fs::path& yaml_path) {
  const std::string path = yaml_path.string();
  const auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  std::map<std::string, std::pair<int, std::string>, std::less<>> entries;  // key -> line, value
  for (const auto& [number, raw] : SplitLines(*text)) {
    std::string_view line = raw;
    line = TrimWhitespace(line.substr(0, line.find('#')));
    if (line.empty() || line == "---") continue;
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) {
      return Fail(fmt::format("{}: line {}: expected 'key: value', got '{}'", path, number, raw));
    }
    const std::string key(TrimWhitespace(line.substr(0, colon)));
    const std::string value(TrimWhitespace(line.substr(colon + 1)));
    if (!entries.emplace(key, std::make_pair(number, value)).second) {
      return Fail(fmt::format("{}: line {}: key '{}' appears twice", path, number, key));
    }
  }

  CameraIntrinsics k;
  const std::array<std::pair<const char*, int*>, 2> int_keys = {
      {{"width_px", &k.width_px}, {"height_px", &k.height_px}}};
  const std::array<std::pair<const char*, double*>, 4> double_keys = {
      {{"fx_px", &k.fx_px}, {"fy_px", &k.fy_px}, {"cx_px", &k.cx_px}, {"cy_px", &k.cy_px}}};
  const auto take = [&](const char* key) -> Result<std::string> {
    const auto it = entries.find(key);
    if (it == entries.end()) return Fail(fmt::format("{}: missing key '{}'", path, key));
    std::string value = it->second.second;
    entries.erase(it);
    return value;
  };
  for (const auto& [key, slot] : int_keys) {
    const auto value = take(key);
    if (!value) return tl::unexpected(value.error());
    const auto parsed = ParseInt(*value);
    if (!parsed || *parsed < 1 || *parsed > kMaxImageSidePx) {
      return Fail(fmt::format("{}: {}: expected an integer number of pixels in [1, {}], got '{}'",
                              path, key, kMaxImageSidePx, *value));
    }
    *slot = *parsed;
  }
  for (const auto& [key, slot] : double_keys) {
    const auto value = take(key);
    if (!value) return tl::unexpected(value.error());
    const auto parsed = ParseFiniteDouble(*value);
    if (!parsed || *parsed <= 0) {
      return Fail(fmt::format("{}: {}: expected a positive finite number of pixels, got '{}'", path,
                              key, *value));
    }
    *slot = *parsed;
  }
  if (!entries.empty()) {
    const auto& [key, where] = *entries.begin();
    return Fail(
        fmt::format("{}: line {}: unknown key '{}' (expected width_px, height_px, fx_px, "
                    "fy_px, cx_px, cy_px)",
                    path, where.first, key));
  }
  return k;
}

std::string FormatCameraYaml(const CameraIntrinsics& k) {
  return fmt::format(
      "# Pinhole intrinsics of the navigation camera, pixels; (0,0) is the centre of the top-left\n"
      "# pixel. Written by aeroasis FlightRecorder.\n"
      "width_px: {}\nheight_px: {}\nfx_px: {:.6f}\nfy_px: {:.6f}\ncx_px: {:.6f}\ncy_px: {:.6f}\n",
      k.width_px, k.height_px, k.fx_px, k.fy_px, k.cx_px, k.cy_px);
}

struct ResolvedIntrinsics {
  std::optional<CameraIntrinsics> intrinsics;
  std::optional<IntrinsicsSource> source;
  std::string note;  // RecordedFlight::intrinsics_note
};

// Millimetres per EXIF/TIFF FocalPlaneResolutionUnit: 2 inch, 3 cm (EXIF); 4 mm, 5 um (TIFF/EP).
std::optional<double> FocalPlaneUnitMm(long unit) {
  switch (unit) {
    case 2:
      return 25.4;
    case 3:
      return 10.0;
    case 4:
      return 1.0;
    case 5:
      return 1e-3;
    default:
      return std::nullopt;
  }
}

// The first source of IntrinsicsSource's order that gives a focal length. EXIF comes from the
// first frame. An EXIF figure that gives a focal length outside [1, 1e6] px (a corrupt tag) is
// reported as missing, not used.
Result<ResolvedIntrinsics> ResolveIntrinsics(const fs::path& directory, const RecordedFrame& first,
                                             const RecordedFlightOptions& options) {
  ResolvedIntrinsics r;
  std::error_code ec;
  const fs::path camera_path = directory / kCameraFile;
  if (fs::exists(camera_path, ec)) {
    auto k = ReadCameraYaml(camera_path);
    if (!k) return tl::unexpected(k.error());
    r.intrinsics = *k;
    r.source = IntrinsicsSource::kCameraYaml;
    r.note =
        fmt::format("{}: fx {:.1f} px at {}x{}", kCameraFile, k->fx_px, k->width_px, k->height_px);
    return r;
  }
  std::vector<std::string> missing = {fmt::format("no {}", kCameraFile)};
  const fs::path image_path = directory / first.filename;
  const auto info = ReadExif(image_path);
  if (!info) return tl::unexpected(info.error());
  const int width = first.width_px > 0 ? first.width_px : info->width_px;
  const int height = first.height_px > 0 ? first.height_px : info->height_px;
  const bool size_known = width > 0 && height > 0;
  const auto found = [&](IntrinsicsSource source, double fx_px, std::string how) {
    r.intrinsics = CameraIntrinsics::Centred(width, height, fx_px);
    r.source = source;
    r.note = fmt::format("{}: fx {:.1f} px at {}x{}", how, fx_px, width, height);
    return r;
  };
  const auto plausible = [](double fx_px) {
    return std::isfinite(fx_px) && fx_px >= 1 && fx_px <= 1e6;
  };
  const std::string name = EscapeInvalidUtf8(first.filename);
  const auto refuse = [&]() {
    r.note =
        fmt::format("{}: {}", EscapeInvalidUtf8(image_path.string()), fmt::join(missing, "; "));
    return r;
  };

  if (options.focal_length_px) {
    assert(plausible(*options.focal_length_px));
    if (size_known) {
      return found(IntrinsicsSource::kGivenFocalLength, *options.focal_length_px,
                   "focal length given");
    }
  } else {
    missing.push_back("no focal length given");
  }
  if (!size_known) {
    missing.push_back(
        fmt::format("the size of the stored images (poses.csv w,h or {}'s header)", name));
    return refuse();
  }

  if (info->focal_length_35mm) {
    const double fx = FocalLengthPxFrom35mmEquivalent(*info->focal_length_35mm, width, height);
    return found(IntrinsicsSource::kExif35mmEquivalent, fx,
                 fmt::format("EXIF FocalLengthIn35mmFilm {:g} mm on the 43.27 mm diagonal",
                             *info->focal_length_35mm));
  }
  missing.push_back("no EXIF FocalLengthIn35mmFilm");

  const std::optional<double> f_mm = info->focal_length_mm;
  if (!f_mm || !(*f_mm > 0) || !std::isfinite(*f_mm)) {
    missing.push_back(f_mm ? fmt::format("EXIF FocalLength {} is not a positive length", *f_mm)
                           : std::string("no EXIF FocalLength"));
    return refuse();
  }

  // The focal plane resolution is the camera's, for the frame it wrote (PixelXDimension): a
  // resized copy keeps the camera's tags (seneca's 3600 px originals say 4000 px, as the camera
  // wrote them), so the camera's width is taken from there first.
  const double unit_mm =  // 0: none
      info->focal_plane_resolution_unit
          ? FocalPlaneUnitMm(*info->focal_plane_resolution_unit).value_or(0.0)
          : 0.0;
  const std::optional<double> resolution = info->focal_plane_x_resolution;
  if (resolution && *resolution > 0 && std::isfinite(*resolution) && unit_mm > 0) {
    const auto [camera_width, from] =
        info->pixel_x_dimension > 0
            ? std::pair<int, const char*>(info->pixel_x_dimension, "EXIF PixelXDimension")
        : first.original_width_px > 0
            ? std::pair<int, const char*>(first.original_width_px, "poses.csv orig_w")
            : std::pair<int, const char*>(width, "the stored width");
    const double fx_camera = *f_mm * *resolution / unit_mm;
    const double fx = fx_camera * width / camera_width;
    if (plausible(fx)) {
      return found(IntrinsicsSource::kExifFocalPlane, fx,
                   fmt::format("EXIF FocalLength {:g} mm x FocalPlaneXResolution {:g} px per "
                               "{:g} mm = {:.1f} px at the camera's {} px width ({}), scaled",
                               *f_mm, *resolution, unit_mm, fx_camera, camera_width, from));
    }
    missing.push_back(fmt::format(
        "EXIF FocalLength {:g} mm with FocalPlaneXResolution {:g} gives fx {:g} px, outside "
        "[1, 1e6]",
        *f_mm, *resolution, fx));
  } else if (!resolution) {
    missing.push_back("no EXIF FocalPlaneXResolution");
  } else if (unit_mm <= 0) {
    missing.push_back(
        info->focal_plane_resolution_unit
            ? fmt::format("EXIF FocalPlaneResolutionUnit {} is not a length (2 inch, 3 cm, 4 mm, "
                          "5 um)",
                          *info->focal_plane_resolution_unit)
            : std::string("no EXIF FocalPlaneResolutionUnit"));
  } else {
    missing.push_back(
        fmt::format("EXIF FocalPlaneXResolution {} is not a positive number", *resolution));
  }

  if (info->make.empty() || info->model.empty()) {
    missing.push_back("no EXIF Make and Model to look the camera's crop factor up by");
    return refuse();
  }
  std::string why;
  const auto crop = camera_database::FindCropFactor(info->make, info->model, &why);
  if (!crop) {
    missing.push_back(EscapeInvalidUtf8(why));
    return refuse();
  }
  const double f35 = *f_mm * crop->value;
  const double fx = FocalLengthPxFrom35mmEquivalent(f35, width, height);
  if (!plausible(fx)) {
    missing.push_back(
        fmt::format("EXIF FocalLength {:g} mm with crop factor {:g} gives fx {:g} px, "
                    "outside [1, 1e6]",
                    *f_mm, crop->value, fx));
    return refuse();
  }
  return found(IntrinsicsSource::kCameraCropFactor, fx,
               fmt::format("EXIF FocalLength {:g} mm x crop factor {:g} of '{}' '{}' ({}) = "
                           "{:.1f} mm equivalent on the 43.27 mm diagonal",
                           *f_mm, crop->value, EscapeInvalidUtf8(info->make),
                           EscapeInvalidUtf8(info->model), crop->source, f35));
}

// ---------------------------------------------------------------------------------------------
// Writing

std::string FormatOptional(const std::optional<double>& value, int decimals) {
  return value ? fmt::format("{:.{}f}", *value, decimals) : std::string();
}

Result<std::unique_ptr<std::ofstream>> CreateCsv(const fs::path& path, const char* header) {
  auto out = std::make_unique<std::ofstream>(path, std::ios::out | std::ios::trunc);
  if (!*out) return Fail(fmt::format("{}: cannot create for writing", path.string()));
  *out << header << '\n';
  out->flush();
  if (!*out) return Fail(fmt::format("{}: write failed", path.string()));
  return out;
}

Status ValidateFrameForWriting(const RecordedFrame& frame, const Image& image) {
  if (!IsPlainFilename(frame.filename)) {
    return Fail(
        fmt::format("FlightRecorder: frame filename '{}': expected a plain file name "
                    "(no path separators, commas or quotes)",
                    frame.filename));
  }
  const std::string extension = ToLower(fs::path(frame.filename).extension().string());
  if (extension != ".jpg" && extension != ".jpeg") {
    return Fail(
        fmt::format("FlightRecorder: frame filename '{}': expected a .jpg name", frame.filename));
  }
  if (image.width < 1 || image.height < 1 || (image.channels != 1 && image.channels != 3) ||
      image.pixels.size() !=
          static_cast<std::size_t>(image.width) * image.height * image.channels) {
    return Fail(fmt::format(
        "FlightRecorder: {}: expected a non-empty 1- or 3-channel 8-bit image "
        "with width*height*channels pixels, got {}x{}x{} with {} bytes",
        frame.filename, image.width, image.height, image.channels, image.pixels.size()));
  }
  const GeoPoint& p = frame.position;
  if (!IsValidLatLon(p.lat_deg, p.lon_deg) || !std::isfinite(p.alt_m) ||
      !std::isfinite(frame.timestamp_s)) {
    return Fail(
        fmt::format("FlightRecorder: {}: expected a valid position and a finite time, got "
                    "lat {} lon {} alt {} t {}",
                    frame.filename, p.lat_deg, p.lon_deg, p.alt_m, frame.timestamp_s));
  }
  for (const auto& value : {frame.yaw_deg, frame.height_agl_m, frame.pitch_deg, frame.roll_deg,
                            frame.groundspeed_mps, frame.airspeed_mps}) {
    if (value && !std::isfinite(*value)) {
      return Fail(
          fmt::format("FlightRecorder: {}: a recorded sensor value is not finite", frame.filename));
    }
  }
  return Ok();
}

// Whether the exposure clock should time the frames (see RecordedFlight::timed_by_exposure), and
// if so the median offset timestamp_s - exposure_time_s. Both clocks are read to whole seconds,
// so two records of the same instants differ by one offset give or take 1 s; a wider spread says
// the time stamps belong to something else (the GPS fixes).
std::optional<double> ExposureClockOffset(const std::vector<RecordedFrame>& frames) {
  std::vector<double> offsets;
  for (const RecordedFrame& f : frames) {
    if (!f.exposure_time_s) return std::nullopt;
    offsets.push_back(f.timestamp_s - *f.exposure_time_s);
  }
  if (offsets.size() < 2) return std::nullopt;
  std::sort(offsets.begin(), offsets.end());
  constexpr double kClockResolutionS = 1.0;
  if (offsets.back() - offsets.front() <= kClockResolutionS + 1e-6) return std::nullopt;
  const std::size_t n = offsets.size();
  return n % 2 == 1 ? offsets[n / 2] : 0.5 * (offsets[n / 2 - 1] + offsets[n / 2]);
}

}  // namespace

double FocalLengthPxFrom35mmEquivalent(double focal_length_35mm, int width_px, int height_px) {
  assert(focal_length_35mm > 0 && width_px > 0 && height_px > 0);
  // The diagonal of the 36 x 24 mm frame.
  const double kFullFrameDiagonalMm = std::hypot(36.0, 24.0);
  const double longer = std::max(width_px, height_px);
  const double shorter = std::min(width_px, height_px);
  // Wider than 3:2 (with room for rounding of the stored size): a crop of a 4:3 frame.
  const double quoted_shorter = longer / shorter > 1.55 ? 0.75 * longer : shorter;
  return focal_length_35mm * std::hypot(longer, quoted_shorter) / kFullFrameDiagonalMm;
}

const char* IntrinsicsSourceName(IntrinsicsSource source) {
  switch (source) {
    case IntrinsicsSource::kCameraYaml:
      return "camera.yaml";
    case IntrinsicsSource::kGivenFocalLength:
      return "given focal length";
    case IntrinsicsSource::kExif35mmEquivalent:
      return "EXIF 35 mm equivalent";
    case IntrinsicsSource::kExifFocalPlane:
      return "EXIF focal plane resolution";
    case IntrinsicsSource::kCameraCropFactor:
      return "camera crop factor";
  }
  assert(false && "IntrinsicsSource");
  return "?";
}

Result<RecordedFlight> ReadRecordedFlight(const std::string& directory,
                                          const RecordedFlightOptions& options) {
  const fs::path dir(directory);
  std::error_code ec;
  if (!fs::exists(dir, ec)) {
    return Fail(fmt::format("{}: recorded flight folder does not exist", directory));
  }
  if (!fs::is_directory(dir, ec)) {
    return Fail(fmt::format("{}: expected a recorded flight folder, got a file", directory));
  }

  RecordedFlight flight;
  flight.directory = directory;
  const bool has_csv = fs::exists(dir / kPosesFile, ec);
  auto table = has_csv ? ReadPosesCsv(dir) : ReadExifFlight(dir);
  if (!table) return tl::unexpected(table.error());
  flight.pose_source = has_csv ? kPosesFile : "exif";
  flight.timestamps_utc = table->timestamps_utc;
  flight.frames = std::move(table->frames);
  if (const auto offset = ExposureClockOffset(flight.frames)) {
    flight.timed_by_exposure = true;
    flight.exposure_offset_s = *offset;
  }
  std::stable_sort(flight.frames.begin(), flight.frames.end(),
                   [&](const RecordedFrame& a, const RecordedFrame& b) {
                     return flight.timed_by_exposure ? *a.exposure_time_s < *b.exposure_time_s
                                                     : a.timestamp_s < b.timestamp_s;
                   });

  auto intrinsics = ResolveIntrinsics(dir, flight.frames.front(), options);
  if (!intrinsics) return tl::unexpected(intrinsics.error());
  flight.intrinsics = intrinsics->intrinsics;
  flight.intrinsics_source = intrinsics->source;
  flight.intrinsics_note = std::move(intrinsics->note);
  return flight;
}

Result<FlightRecorder> FlightRecorder::Create(const std::string& directory,
                                              const CameraIntrinsics& intrinsics) {
  const fs::path dir(directory);
  if (auto valid = ValidateIntrinsics(intrinsics, "FlightRecorder: intrinsics"); !valid) {
    return tl::unexpected(valid.error());
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Fail(fmt::format("{}: cannot create the folder: {}", directory, ec.message()));

  const std::string yaml = FormatCameraYaml(intrinsics);
  if (auto written = WriteFileAtomically((dir / kCameraFile).string(), yaml.data(), yaml.size());
      !written) {
    return tl::unexpected(written.error());
  }
  FlightRecorder recorder;
  recorder.directory_ = directory;
  auto poses = CreateCsv(dir / kPosesFile, kPosesHeader);
  if (!poses) return tl::unexpected(poses.error());
  auto truth = CreateCsv(dir / kTruthFile, kTruthHeader);
  if (!truth) return tl::unexpected(truth.error());
  recorder.poses_ = std::move(*poses);
  recorder.truth_ = std::move(*truth);
  return recorder;
}

Status FlightRecorder::Record(const CapturedImage& image, const RecordedFrame& frame,
                              const TruthRecord& truth) {
  assert(poses_ && truth_);
  assert(truth.filename.empty() || truth.filename == frame.filename);
  if (auto valid = ValidateFrameForWriting(frame, image.image); !valid) return valid;
  const Image& pixels = image.image;
  const fs::path dir(directory_);

  if (auto written = WriteImageFile(pixels, (dir / frame.filename).string(), kJpegQuality);
      !written) {
    return written;
  }

  const GeoPoint& p = frame.position;
  *poses_ << fmt::format("{},{:.9f},{:.9f},{:.3f},{},{},{},{},{},{},{},{},{}\n", frame.filename,
                         p.lat_deg, p.lon_deg, p.alt_m, FormatIso8601Utc(frame.timestamp_s),
                         FormatOptional(frame.yaw_deg, 6), FormatOptional(frame.height_agl_m, 3),
                         FormatOptional(frame.pitch_deg, 6), FormatOptional(frame.roll_deg, 6),
                         FormatOptional(frame.groundspeed_mps, 3),
                         FormatOptional(frame.airspeed_mps, 3), pixels.width, pixels.height);
  poses_->flush();
  if (!*poses_) return Fail(fmt::format("{}: write failed", (dir / kPosesFile).string()));

  const GeoPoint& q = truth.position;
  const Eigen::Vector3d& e = truth.position_enu_m;
  const Eigen::Vector3d& v = truth.velocity_enu_mps;
  const Eigen::Vector3d& w = truth.wind_enu_mps;
  const Attitude& a = truth.attitude;
  *truth_ << fmt::format(
      "{},{:.6f},{:.9f},{:.9f},{:.3f},{:.3f},{:.3f},{:.3f},{:.4f},{:.4f},{:.4f},{:.6f},{:.6f},"
      "{:.6f},{:.4f},{:.3f},{:.4f},{:.4f},{:.4f},{:.6f}\n",
      frame.filename, truth.t_s, q.lat_deg, q.lon_deg, q.alt_m, e.x(), e.y(), e.z(), v.x(), v.y(),
      v.z(), a.yaw_deg, a.pitch_deg, a.roll_deg, truth.airspeed_mps, truth.height_agl_m, w.x(),
      w.y(), w.z(), truth.battery_soc);
  truth_->flush();
  if (!*truth_) return Fail(fmt::format("{}: write failed", (dir / kTruthFile).string()));
  ++frames_written_;
  return Ok();
}

}  // namespace aeroasis
