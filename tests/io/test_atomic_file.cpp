// Atomic writes: the destination appears whole or not at all, and no temporary is left behind.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
size_t count_files(const fs::path& dir) {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}
}  // namespace

TEST(AtomicFile, FailedWriteKeepsOldContentAndLeavesNoTemporary) {
  const fs::path dir = fs::temp_directory_path() / ("anamorph_atomic_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path f = dir / "out.txt";
  write_file_atomically(f, "first");
  EXPECT_EQ(slurp(f), "first");
  EXPECT_THROW(write_atomically(f,
                                [](const fs::path& tmp) {
                                  std::ofstream(tmp) << "half";
                                  throw IoError("simulated failure");
                                }),
               IoError);
  EXPECT_EQ(slurp(f), "first");
  EXPECT_EQ(count_files(dir), 1u);
  write_file_atomically(f, "second");
  EXPECT_EQ(slurp(f), "second");
  EXPECT_EQ(count_files(dir), 1u);
  fs::remove_all(dir);
}

TEST(AtomicFile, MissingFolderIsAClearError) {
  try {
    write_file_atomically("/nonexistent-anamorph-dir/x.txt", "x");
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos);
  }
}
