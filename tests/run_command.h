// Runs a shell command as a user would and captures what it printed (stdout and stderr) and its
// exit code. Tests of the afbench binary use it.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace afb::testing_util {

struct CommandResult {
  int code = -1;    // exit code; -1 if it did not exit normally
  std::string out;  // stdout and stderr together
};

inline bool Has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Exactly one line (the error contract's shape).
inline bool OneLine(const std::string& s) { return !s.empty() && s.find('\n') == s.size() - 1; }

inline CommandResult RunCommand(const std::string& command) {
  CommandResult r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace afb::testing_util
