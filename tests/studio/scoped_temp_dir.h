// A fresh folder under the system's temporary directory for one test, removed with everything in it
// when it goes out of scope, so that the studio tests leave nothing behind in /tmp.
#pragma once

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <system_error>

namespace anamorph::studio::test {

class ScopedTempDir {
 public:
  explicit ScopedTempDir(const std::string& tag)
      : path_(std::filesystem::temp_directory_path() /
              ("anamorph_studio_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(next()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScopedTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  static int next() {
    static std::atomic<int> n{0};
    return n++;
  }
  std::filesystem::path path_;
};

}  // namespace anamorph::studio::test
