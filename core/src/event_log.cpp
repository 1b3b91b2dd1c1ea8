#include "aeroasis/core/event_log.hpp"

#include <fmt/format.h>

#include "aeroasis/core/json_text.hpp"

namespace aeroasis {

Result<EventLog> EventLog::Open(const std::string& path) {
  EventLog log;
  log.path_ = path;
  log.out_ = std::make_unique<std::ofstream>(path, std::ios::trunc);
  if (!*log.out_) return Fail(fmt::format("{}: cannot create event log", path));
  return log;
}

void EventLog::Write(double t, const std::string& type, nlohmann::json fields) {
  nlohmann::json line = {{"t", t}, {"type", type}};
  line.update(fields);
  *out_ << JsonText(line) << '\n';
  out_->flush();
}

}  // namespace aeroasis
