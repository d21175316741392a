// Runs the built `anamorph` program (ANAMORPH_CLI) for the CLI tests and collects its exit code and
// output (stdout and stderr together).
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace cli_test {

struct RunResult {
  int code = -1;    // exit code; -1 when the program could not be started or did not exit normally
  std::string out;  // stdout and stderr together
};

inline RunResult run(const std::string& args) {
  const std::string cmd = std::string(ANAMORPH_CLI) + " " + args + " 2>&1";
  RunResult r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace cli_test
