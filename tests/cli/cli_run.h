// Runs the built `anamorph` program (ANAMORPH_CLI) for the CLI tests and collects its exit code and
// output (stdout and stderr together); the CLI tests' fixture (a temporary folder per test).
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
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

// A test in a fresh temporary folder of its own (named by the suite and the test), removed after it.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* t = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() / ("anamorph_" + std::string(t->test_suite_name()) + "_" +
                                                     std::to_string(::getpid()) + "_" + t->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // True when the command failed because no headless GL context can be made here (the test skips,
  // naming the reason: `if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;`).
  static bool no_gl(const RunResult& r) { return r.code != 0 && r.out.find("EGL") != std::string::npos; }
  std::filesystem::path dir_;
};

}  // namespace cli_test
