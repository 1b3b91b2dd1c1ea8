// The downlink manifest's JSON form, written for the ground and read back from its ack.
#include <fmt/format.h>

#include <charconv>
#include <fstream>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unordered_set>

#include "aeroasis/core/json_fields.hpp"
#include "aeroasis/core/json_text.hpp"
#include "aeroasis/core/read_file.hpp"
#include "aeroasis/data/downlink.hpp"

namespace aeroasis {
namespace {

constexpr const char* kManifestFormat = "aeroasis-downlink-manifest";

// A JSON string literal of `text`. Product ids are printable ASCII (the store checks), so the
// usual case is a plain copy; anything else goes through the project's JSON writer, which escapes
// bytes that are not UTF-8 rather than throwing on them.
std::string JsonQuote(std::string_view text) {
  bool plain = true;
  for (unsigned char c : text) plain = plain && c >= 0x20 && c < 0x7f && c != '"' && c != '\\';
  if (plain) {
    std::string out;
    out.reserve(text.size() + 2);
    out += '"';
    out += text;
    out += '"';
    return out;
  }
  return JsonText(nlohmann::json(std::string(text)));
}

}  // namespace

std::string ManifestToJson(const DownlinkPass& pass) {
  // Written with fmt, one product a line: a pass may list 100,000 products, and building a
  // nlohmann document of them takes longer than drawing the pass.
  std::string out;
  out.reserve(256 + pass.selected.size() * 120);
  auto it = std::back_inserter(out);
  fmt::format_to(it,
                 "{{\n  \"format\": \"{}\",\n  \"store_id\": {},\n  \"pass\": {},\n"
                 "  \"budget_bytes\": {},\n  \"total_bytes\": {},\n  \"selected\": [",
                 kManifestFormat, JsonQuote(pass.store_id), pass.pass, pass.budget_bytes,
                 pass.total_bytes);
  for (std::size_t i = 0; i < pass.selected.size(); ++i) {
    const ManifestItem& item = pass.selected[i];
    fmt::format_to(it,
                   "{}\n    {{\"id\": {}, \"kind\": \"{}\", \"bytes\": {}, \"value\": {}, "
                   "\"created_s\": {}, \"crc32\": \"{:08x}\"}}",
                   i == 0 ? "" : ",", JsonQuote(item.id), ProductKindName(item.kind), item.bytes,
                   item.value, item.created_s, item.crc32);
  }
  fmt::format_to(it,
                 "{}],\n  \"deferred_count\": {},\n  \"oversize_count\": {},\n"
                 "  \"skipped_corrupt\": [",
                 pass.selected.empty() ? "" : "\n  ", pass.deferred_count, pass.oversize_count);
  for (std::size_t i = 0; i < pass.skipped_corrupt.size(); ++i) {
    const PayloadProblem& bad = pass.skipped_corrupt[i];
    fmt::format_to(it, "{}\n    {{\"id\": {}, \"file\": {}, \"reason\": {}}}", i == 0 ? "" : ",",
                   JsonQuote(bad.id), JsonQuote(bad.file), JsonQuote(bad.reason));
  }
  fmt::format_to(it, "{}]\n}}\n", pass.skipped_corrupt.empty() ? "" : "\n  ");
  return out;
}

namespace {

// The manifest's fields through core's readers; each error names the source and the field's path.
class ManifestReader {
 public:
  explicit ManifestReader(const std::string& source) : source_(source) {}

  Result<std::string> String(const nlohmann::json& object, const std::string& path, const char* key,
                             bool allow_empty = false) const {
    return allow_empty ? JsonStringField(object, key, Name(path))
                       : JsonNonEmptyStringField(object, key, Name(path));
  }
  Result<std::int64_t> Integer(const nlohmann::json& object, const std::string& path,
                               const char* key, std::int64_t min) const {
    return JsonIntegerField(object, key, Name(path), min);
  }
  Result<double> Number(const nlohmann::json& object, const std::string& path,
                        const char* key) const {
    return JsonFiniteField(object, key, Name(path));
  }
  Result<const nlohmann::json*> Array(const nlohmann::json& object, const std::string& path,
                                      const char* key) const {
    return JsonArrayField(object, key, Name(path));
  }
  Status Object(const nlohmann::json& j, const std::string& path) const {
    if (j.is_object()) return Ok();
    return Fail(fmt::format("{}: expected an object, got {}", Name(path), j.type_name()));
  }

 private:
  std::string Name(const std::string& path) const { return source_ + ": " + path; }
  const std::string& source_;
};

// Assigns the value of a Result to `out`, or returns its error from the enclosing function.
#define AEROASIS_READ(out, expr)                       \
  do {                                                 \
    auto aeroasis_read_ = (expr);                      \
    if (!aeroasis_read_) {                             \
      return tl::unexpected(aeroasis_read_.error());   \
    }                                                  \
    out = static_cast<decltype(out)>(*aeroasis_read_); \
  } while (false)

}  // namespace

Result<DownlinkAck> ParseManifest(std::string_view json_text, const std::string& source) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for 1e400
    return Fail(fmt::format("{}: not valid JSON: {}", source, e.what()));
  }
  if (!doc.is_object()) {
    return Fail(fmt::format("{}: expected a manifest object, got {}", source, doc.type_name()));
  }
  const ManifestReader read(source);
  std::string format;
  AEROASIS_READ(format, read.String(doc, "format", "format"));
  if (format != kManifestFormat) {
    return Fail(fmt::format("{}: format: expected \"{}\", got {}", source, kManifestFormat,
                            JsonQuote(format)));
  }
  DownlinkAck ack;
  ack.source = source;
  DownlinkPass& m = ack.manifest;
  AEROASIS_READ(m.store_id, read.String(doc, "store_id", "store_id"));
  AEROASIS_READ(m.pass, read.Integer(doc, "pass", "pass", 1));
  AEROASIS_READ(m.budget_bytes, read.Integer(doc, "budget_bytes", "budget_bytes", 0));
  AEROASIS_READ(m.total_bytes, read.Integer(doc, "total_bytes", "total_bytes", 0));
  AEROASIS_READ(m.deferred_count, read.Integer(doc, "deferred_count", "deferred_count", 0));
  AEROASIS_READ(m.oversize_count, read.Integer(doc, "oversize_count", "oversize_count", 0));

  const nlohmann::json* selected = nullptr;
  AEROASIS_READ(selected, read.Array(doc, "selected", "selected"));
  std::unordered_set<std::string> seen;
  for (std::size_t i = 0; i < selected->size(); ++i) {
    const nlohmann::json& item = (*selected)[i];
    const std::string at = fmt::format("selected[{}]", i);
    if (auto s = read.Object(item, at); !s) return tl::unexpected(s.error());
    ManifestItem out;
    AEROASIS_READ(out.id, read.String(item, at + ".id", "id"));
    if (!seen.insert(out.id).second) {
      return Fail(fmt::format("{}: {}.id: {} is listed twice", source, at, JsonQuote(out.id)));
    }
    std::string kind;
    AEROASIS_READ(kind, read.String(item, at + ".kind", "kind"));
    AEROASIS_READ(out.kind, ParseProductKind(kind, fmt::format("{}: {}.kind", source, at)));
    AEROASIS_READ(out.bytes, read.Integer(item, at + ".bytes", "bytes", 0));
    AEROASIS_READ(out.value, read.Number(item, at + ".value", "value"));
    AEROASIS_READ(out.created_s, read.Number(item, at + ".created_s", "created_s"));
    std::string crc;
    AEROASIS_READ(crc, read.String(item, at + ".crc32", "crc32"));
    std::uint32_t crc_value = 0;
    const auto [ptr, ec] = std::from_chars(crc.data(), crc.data() + crc.size(), crc_value, 16);
    if (crc.size() != 8 || ec != std::errc() || ptr != crc.data() + crc.size()) {
      return Fail(fmt::format("{}: {}.crc32: expected 8 hexadecimal digits, got {}", source, at,
                              JsonQuote(crc)));
    }
    out.crc32 = crc_value;
    m.selected.push_back(std::move(out));
  }

  const nlohmann::json* skipped = nullptr;
  AEROASIS_READ(skipped, read.Array(doc, "skipped_corrupt", "skipped_corrupt"));
  for (std::size_t i = 0; i < skipped->size(); ++i) {
    const nlohmann::json& item = (*skipped)[i];
    const std::string at = fmt::format("skipped_corrupt[{}]", i);
    if (auto s = read.Object(item, at); !s) return tl::unexpected(s.error());
    PayloadProblem bad;
    AEROASIS_READ(bad.id, read.String(item, at + ".id", "id"));
    AEROASIS_READ(bad.file, read.String(item, at + ".file", "file", true));
    AEROASIS_READ(bad.reason, read.String(item, at + ".reason", "reason", true));
    m.skipped_corrupt.push_back(std::move(bad));
  }
  return ack;
}

#undef AEROASIS_READ

Result<DownlinkAck> ReadManifestFile(const std::string& path) {
  auto text = ReadWholeFile(path);
  if (!text) return tl::unexpected(text.error());
  return ParseManifest(*text, path);
}

}  // namespace aeroasis
