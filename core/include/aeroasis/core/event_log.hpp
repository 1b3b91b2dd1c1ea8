#pragma once
// Mission events as JSON lines: one object a line with `t` (mission seconds) and `type`. Each line
// is flushed as written, so a run cut short keeps every event up to the cut.
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "aeroasis/core/result.hpp"

namespace aeroasis {

class EventLog {
 public:
  static Result<EventLog> Open(const std::string& path);
  void Write(double t, const std::string& type, nlohmann::json fields);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::unique_ptr<std::ofstream> out_;
};

}  // namespace aeroasis
