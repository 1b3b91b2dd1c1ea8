#pragma once
// Runs commands as a user does: a shell command line, or the `aeroasis` command
// (AEROASIS_CLI_PATH, set by tests/CMakeLists.txt), returning the exit code and what it printed.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace aeroasis::testing {

struct CliRun {
  int exit_code = -1;
  std::string output;  // the command's standard output (RunCli: stdout and stderr together)
};

// `command` through /bin/sh; its output is read whole, binary-safe.
inline CliRun RunShell(const std::string& command) {
  CliRun r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 65536> buf{};
  for (std::size_t n; (n = fread(buf.data(), 1, buf.size(), pipe)) > 0;)
    r.output.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline CliRun RunCli(const std::string& args) {
  return RunShell(std::string(AEROASIS_CLI_PATH) + " " + args + " 2>&1");
}

}  // namespace aeroasis::testing
