#include "progress_bar.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include "aeroasis/core/utf8.hpp"

namespace aeroasis::apps {

ProgressBar::ProgressBar(bool quiet) : quiet_(quiet), tty_(isatty(2) != 0) {}

void ProgressBar::Update(std::size_t done, std::size_t total, const std::string& what) {
  if (quiet_ || total == 0) return;
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(kWidth * done / total);
    fmt::print(stderr, "\r[{}{}] {:>4}/{} {:<60.60}", std::string(filled, '#'),
               std::string(kWidth - filled, '.'), done, total, EscapeInvalidUtf8(what));
    if (done == total) fmt::print(stderr, "\n");
  } else if (done * 10 / total != last_decile_ || done == total) {
    last_decile_ = done * 10 / total;
    spdlog::info("{}/{} {}", done, total, what);
  }
}

}  // namespace aeroasis::apps
