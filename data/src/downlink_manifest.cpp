// The downlink manifest's JSON form, written for the ground and read back from its ack.
#include <fmt/format.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unordered_set>

#include "aeroasis/data/downlink.hpp"

namespace aeroasis {
namespace {

constexpr const char* kManifestFormat = "aeroasis-downlink-manifest";

// A JSON string literal of `text`. Product ids are printable ASCII (the store checks), so the
// usual case is a plain copy; anything else goes through nlohmann's escaping, with bytes that are
// not UTF-8 replaced rather than thrown on.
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
  return nlohmann::json(std::string(text))
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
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
  DownlinkAck ack;
  ack.source = source;
  if (auto it = doc.find("format"); it != doc.end() && *it != kManifestFormat) {
    return Fail(
        fmt::format("{}: format: expected \"{}\", got {}", source, kManifestFormat, it->dump()));
  }
  const auto store_id = doc.find("store_id");
  if (store_id == doc.end() || !store_id->is_string() || store_id->get<std::string>().empty()) {
    return Fail(fmt::format("{}: store_id: expected the store's id (a string), got {}", source,
                            store_id == doc.end() ? "nothing" : store_id->dump()));
  }
  ack.store_id = store_id->get<std::string>();
  const auto pass = doc.find("pass");
  if (pass == doc.end() || !pass->is_number_integer() || pass->get<std::int64_t>() < 1) {
    return Fail(fmt::format("{}: pass: expected a pass number >= 1, got {}", source,
                            pass == doc.end() ? "nothing" : pass->dump()));
  }
  ack.pass = pass->get<std::int64_t>();
  const auto selected = doc.find("selected");
  if (selected == doc.end() || !selected->is_array()) {
    return Fail(fmt::format("{}: selected: expected an array of products, got {}", source,
                            selected == doc.end() ? "nothing" : selected->type_name()));
  }
  std::unordered_set<std::string> seen;
  for (std::size_t i = 0; i < selected->size(); ++i) {
    const auto& item = (*selected)[i];
    const auto id = item.find("id");  // end() for a non-object
    if (!item.is_object() || id == item.end() || !id->is_string() ||
        id->get<std::string>().empty()) {
      return Fail(fmt::format("{}: selected[{}].id: expected a product id (a string), got {}",
                              source, i,
                              !item.is_object()  ? item.dump()
                              : id == item.end() ? std::string("nothing")
                                                 : id->dump()));
    }
    std::string value = id->get<std::string>();
    if (!seen.insert(value).second) {
      return Fail(fmt::format("{}: selected[{}].id: \"{}\" is listed twice", source, i, value));
    }
    ack.ids.push_back(std::move(value));
  }
  return ack;
}

Result<DownlinkAck> ReadManifestFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Fail(fmt::format("{}: cannot open the manifest", path));
  std::stringstream text;
  text << in.rdbuf();
  return ParseManifest(text.str(), path);
}

}  // namespace aeroasis
