#pragma once
#include <cstddef>
#include <string>

namespace aeroasis::apps {

// A one-line progress bar on a terminal; a line every tenth of the flight otherwise (logs).
class ProgressBar {
 public:
  explicit ProgressBar(bool quiet);
  void Update(std::size_t done, std::size_t total, const std::string& what);

 private:
  bool quiet_;
  bool tty_;
  std::size_t last_decile_ = 0;
};

}  // namespace aeroasis::apps
