// Shared helpers of the libFuzzer targets: a per-process temporary file for the readers that only
// take a path, and the rule every target checks: whatever the bytes, a reader returns or throws one
// of the library's errors (anamorph::Error); any other exception is a finding, as are crashes,
// sanitizer reports, hangs (-timeout) and runaway memory (-rss_limit_mb), which libFuzzer catches.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/model/splat_cloud.h"

namespace anamorph::fuzz {

// /dev/shm/anamorph-fuzz-<pid><extension> (tmpfs, so the write costs no disk), or the system's temp
// folder where there is no /dev/shm. One per process: libFuzzer runs inputs one after another.
inline std::filesystem::path temp_path(const std::string& extension) {
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::is_directory("/dev/shm", ec)
                                        ? std::filesystem::path("/dev/shm")
                                        : std::filesystem::temp_directory_path();
  return dir / ("anamorph-fuzz-" + std::to_string(::getpid()) + extension);
}

// Writes the input to temp_path(extension) and returns the path.
inline std::filesystem::path write_temp(const uint8_t* data, size_t size, const std::string& extension) {
  const std::filesystem::path path = temp_path(extension);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write the temporary input %s\n", path.string().c_str());
    std::abort();
  }
  return path;
}

// Runs f; our errors are the expected outcome of bad bytes, anything else aborts (a finding).
template <typename F>
void expect_clean(const char* what, F&& f) {
  try {
    f();
  } catch (const anamorph::Error&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz %s: escaped a non-anamorph exception: %s\n", what, e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "fuzz %s: escaped an exception that is not a std::exception\n", what);
    std::abort();
  }
}

// A property of an accepted input failed: abort with a message (a finding).
[[noreturn]] inline void fail(const char* what, const std::string& message) {
  std::fprintf(stderr, "fuzz %s: %s\n", what, message.c_str());
  std::abort();
}

// What every reader promises of a cloud it returns: every array has size() rows, the SH block fits
// the degree, positions are finite (a NaN position is a FormatError).
inline void check_cloud(const char* what, const SplatCloud& c) {
  const Eigen::Index n = c.positions.rows();
  if (c.log_scales.rows() != n || c.rotations.rows() != n || c.opacity_logits.rows() != n ||
      c.sh_dc.rows() != n || c.sh_rest.rows() != n)
    fail(what, "attribute arrays of different lengths");
  if (c.sh_degree < 0 || c.sh_degree > 3) fail(what, "SH degree " + std::to_string(c.sh_degree));
  const int rest = 3 * ((c.sh_degree + 1) * (c.sh_degree + 1) - 1);
  if (c.sh_rest.cols() != rest) fail(what, "sh_rest has " + std::to_string(c.sh_rest.cols()) + " columns");
  if (c.normals.rows() != 0 && c.normals.rows() != n) fail(what, "normals of a different length");
  if (!c.positions.allFinite()) fail(what, "a non-finite position was accepted");
}

}  // namespace anamorph::fuzz
