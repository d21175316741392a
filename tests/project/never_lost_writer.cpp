// Child process of test_never_lost: loads a project or a model and saves it to a destination, the
// way the studio saves a project and `anamorph bake` writes a baked model, so that the test can kill
// it at any moment of the write.
//   never_lost_writer SRC DST [LIMIT_BYTES]
// SRC/DST: *.anamorph.json (load_project/save_project) or a model file (load_model/save_model).
// LIMIT_BYTES: the process may write at most this many bytes to any file (RLIMIT_FSIZE): the write
// that crosses it kills the process with SIGXFSZ, i.e. a kill at an exact byte of the output.
// Prints "writing" (flushed) just before the save and "wrote MS" after it.
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "anamorph/project/project.h"

int main(int argc, char** argv) {
  using namespace anamorph;
  if (argc != 3 && argc != 4) {
    std::fprintf(stderr, "usage: never_lost_writer SRC DST [LIMIT_BYTES]\n");
    return 1;
  }
  const std::string src = argv[1], dst = argv[2];
  auto is_project = [](const std::string& p) {
    const std::string suffix = ".anamorph.json";
    return p.size() > suffix.size() && p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  try {
    Project project;
    Model model;
    if (is_project(src))
      project = load_project(src);
    else
      model = load_model(src);
    if (argc == 4) {
      const rlimit lim{std::strtoull(argv[3], nullptr, 10), RLIM_INFINITY};
      if (setrlimit(RLIMIT_FSIZE, &lim) != 0) {
        std::perror("setrlimit");
        return 1;
      }
    }
    std::printf("writing\n");
    std::fflush(stdout);
    const auto t0 = std::chrono::steady_clock::now();
    if (is_project(dst))
      save_project(dst, project);
    else
      save_model(dst, model);
    std::printf("wrote %.3f\n",
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    return 0;
  } catch (const Error& e) {
    std::fprintf(stderr, "never_lost_writer: %s\n", e.what());
    return 1;
  }
}
