// The main of every GoogleTest binary here (instead of gtest_main). Where the environment sets
// ANAMORPH_REQUIRE_ALL=1 (CI does, in .ci/run), every skipped test becomes a failure, so that a broken
// install — no headless GL, no shared data, a missing package — cannot pass as a skip. A skip that is
// optional by design (a vector level that runs only when asked for) says so with a message starting
// "optional:"; those stay skips.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <string>

namespace {

bool require_all() {
  const char* v = std::getenv("ANAMORPH_REQUIRE_ALL");
  return v != nullptr && std::strcmp(v, "1") == 0;
}

// Adds a failure to each refused skip as the test ends, before the result printer reports it: the test
// then reports FAILED (ctest reads "[  SKIPPED ]" in the output as a skip, so it must not be printed).
class RefuseSkips : public testing::EmptyTestEventListener {
  void OnTestEnd(const testing::TestInfo& info) override {
    const testing::TestResult& result = *info.result();
    if (!result.Skipped()) return;
    std::string why;
    for (int i = 0; i < result.total_part_count(); ++i)
      if (result.GetTestPartResult(i).skipped()) why = result.GetTestPartResult(i).message();
    if (why.rfind("optional:", 0) == 0) return;
    ADD_FAILURE() << "ANAMORPH_REQUIRE_ALL=1: this test may not skip here (" << why << ")";
  }
};

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  // gtest calls OnTestEnd in the reverse order of the listeners: ours, appended after the result
  // printer, runs before it, so the printer sees the failure it adds.
  if (require_all()) testing::UnitTest::GetInstance()->listeners().Append(new RefuseSkips);  // gtest owns it
  return RUN_ALL_TESTS();
}
