#pragma once
// Runs the vfix program as a user would and captures what it prints.

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <limits>
#include <string>

namespace vfix::test {

struct RunResult {
  int status;       ///< Exit code, -1 when it did not exit normally.
  std::string out;  ///< stdout and stderr together.
};

inline RunResult run_vfix(const std::string& args) {
  const std::string cmd = std::string(VFIX_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (pipe && std::fgets(buf.data(), buf.size(), pipe)) out += buf.data();
  const int status = pipe ? pclose(pipe) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// The number after "key: " at the start of a line of `out`, or NaN.
inline double field(const std::string& out, const std::string& key) {
  const std::string needle = key + ": ";
  for (std::size_t pos = out.find(needle); pos != std::string::npos; pos = out.find(needle, pos + 1)) {
    if (pos == 0 || out[pos - 1] == '\n') return std::stod(out.substr(pos + needle.size()));
  }
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace vfix::test
