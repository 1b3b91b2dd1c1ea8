// The aeroasis command line. Each subcommand lives in its own file and registers itself here.
// Exit codes (README.md, "Exit codes"): 0 success; 1 the run failed part-way (what was written is
// named in the log); 2 bad input or a bad command line, refused before anything was done; 3 an
// unexpected error (an exception: a bug, or the machine out of memory).
#include <spdlog/pattern_formatter.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <exception>
#include <memory>
#include <string>

#include "aeroasis/core/utf8.hpp"
#include "commands.hpp"

namespace {

std::atomic<int> g_errors_logged{0};

// Every log line is valid UTF-8 (a folder name echoed in a message may not be), and every error
// logged is counted, so that no run that logged an error exits 0.
class SafeFormatter : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    if (msg.level >= spdlog::level::err) ++g_errors_logged;
    spdlog::memory_buf_t line;
    pattern_.format(msg, line);
    const std::string text =
        aeroasis::EscapeInvalidUtf8(std::string_view(line.data(), line.size()));
    dest.append(text.data(), text.data() + text.size());
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<SafeFormatter>();
  }

 private:
  spdlog::pattern_formatter pattern_;
};

// The subcommand path the user ran ("downlink ack"), for the message of an escaped exception.
std::string CommandName(const CLI::App& app) {
  std::string name;
  const CLI::App* at = &app;
  while (true) {
    const auto parsed = at->get_subcommands();
    if (parsed.empty()) break;
    at = parsed.front();
    name += (name.empty() ? "" : " ") + at->get_name();
  }
  return name.empty() ? "aeroasis" : name;
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_formatter(std::make_unique<SafeFormatter>());
  CLI::App app{"aeroasis: onboard autonomous science for a planetary aerobot"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "aeroasis 0.1.0");
  aeroasis::apps::RegisterSimCommand(app);
  aeroasis::apps::RegisterInspectCommand(app);
  aeroasis::apps::RegisterPlanCommand(app);
  aeroasis::apps::RegisterReplayCommand(app);
  aeroasis::apps::RegisterDownlinkCommand(app);
  aeroasis::apps::RegisterFlyCommand(app);
  aeroasis::apps::RegisterCampaignCommand(app);
  aeroasis::apps::RegisterSignaturesCommand(app);
  aeroasis::apps::RegisterAnalyzeCommand(app);
  aeroasis::apps::RegisterUplinkCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11's own codes (105, 106, ...) are folded into "bad command line"; --help stays 0.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    spdlog::critical("{}: unexpected error, the run was stopped: {}", CommandName(app), e.what());
    return 3;
  } catch (...) {
    spdlog::critical("{}: unexpected error of unknown type, the run was stopped", CommandName(app));
    return 3;
  }
  const int code = aeroasis::apps::ExitCode();
  return code == 0 && g_errors_logged > 0 ? 1 : code;
}
