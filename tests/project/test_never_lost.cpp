// Work is never lost: a child process saving a project (as the studio does) or a baked model (as
// `anamorph bake` does) over an existing file is killed in the middle of the write, again and again,
// at random moments (SIGKILL) and at exact byte offsets (RLIMIT_FSIZE: the write crossing the limit
// kills it with SIGXFSZ). Every time the file must be, bit for bit, either the old one or the new one,
// and the only other files left beside it are temporaries that nothing would take for it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "anamorph/io/model_io.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/rig.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Outcome {
  int status = 0;      // waitpid status
  std::string output;  // the child's stdout
};

// Runs never_lost_writer SRC DST [limit]; kill_after_ms ≥ 0: SIGKILL that long after it announced
// the write. Returns its status and output.
Outcome run_writer(const fs::path& src, const fs::path& dst, double kill_after_ms, long long limit = -1) {
  int pipefd[2];
  if (pipe(pipefd) != 0) throw std::runtime_error("pipe failed");
  const std::string exe = NEVER_LOST_WRITER, s = src.string(), d = dst.string(), l = std::to_string(limit);
  std::vector<char*> argv = {const_cast<char*>(exe.c_str()), const_cast<char*>(s.c_str()),
                             const_cast<char*>(d.c_str())};
  if (limit >= 0) argv.push_back(const_cast<char*>(l.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {  // only async-signal-safe calls until exec
    dup2(pipefd[1], 1);
    close(pipefd[0]);
    close(pipefd[1]);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(pipefd[1]);
  Outcome o;
  char buf[256];
  bool killed = false;
  for (;;) {
    const ssize_t n = read(pipefd[0], buf, sizeof buf);
    if (n <= 0) break;
    o.output.append(buf, static_cast<size_t>(n));
    if (!killed && kill_after_ms >= 0 && o.output.find("writing\n") != std::string::npos) {
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(kill_after_ms));
      kill(pid, SIGKILL);
      killed = true;
    }
  }
  close(pipefd[0]);
  waitpid(pid, &o.status, 0);
  return o;
}

// After a trial: the files in `dir` other than `target`; each must be a temporary of the atomic
// writer (".NAME.tmp-PID-N", hidden, not ending like the file) and is removed. Returns their count.
int sweep_temporaries(const fs::path& dir, const fs::path& target) {
  int count = 0;
  const std::string prefix = "." + target.filename().string() + ".tmp-";
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path() == target) continue;
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.rfind(prefix, 0), 0u) << "a stray file beside the target: " << name;
    const std::string tail = name.size() > prefix.size() ? name.substr(prefix.size()) : "";
    EXPECT_TRUE(!tail.empty() && tail.find_first_not_of("0123456789-") == std::string::npos) << name;
    EXPECT_NE(e.path().extension(), target.extension()) << "a temporary that looks like the file: " << name;
    fs::remove(e.path());
    ++count;
  }
  return count;
}

struct Files {
  fs::path dir, old_src, new_src;
  std::string old_bytes, new_bytes;
};

// Kills the writer repeatedly while it replaces `old` with `new` at dir/target_name.
void kill_repeatedly(const Files& f, const std::string& target_name, int random_kills,
                     bool expect_mid_write) {
  const fs::path work = f.dir / "work";
  fs::create_directories(work);
  const fs::path target = work / target_name;
  // An uninterrupted run: how long the write takes, and that it writes exactly the new bytes.
  fs::copy_file(f.old_src, target, fs::copy_options::overwrite_existing);
  const Outcome full = run_writer(f.new_src, target, -1);
  ASSERT_TRUE(WIFEXITED(full.status) && WEXITSTATUS(full.status) == 0) << full.output;
  ASSERT_EQ(read_bytes(target), f.new_bytes);
  const double write_ms = std::stod(full.output.substr(full.output.find("wrote ") + 6));
  ASSERT_NE(f.old_bytes, f.new_bytes);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> delay(0.0, 1.3 * write_ms);
  int old_kept = 0, new_written = 0, mid_write = 0;
  for (int trial = 0; trial < random_kills; ++trial) {
    fs::copy_file(f.old_src, target, fs::copy_options::overwrite_existing);
    const Outcome o = run_writer(f.new_src, target, delay(rng));
    const std::string now = read_bytes(target);
    const bool is_old = now == f.old_bytes, is_new = now == f.new_bytes;
    EXPECT_TRUE(is_old || is_new) << "trial " << trial << ": the file is neither the old nor the new one ("
                                  << now.size() << " bytes; old " << f.old_bytes.size() << ", new "
                                  << f.new_bytes.size() << ")";
    old_kept += is_old;
    new_written += is_new;
    mid_write += sweep_temporaries(work, target) > 0;
  }
  std::printf(
      "%s: write %.1f ms; %d random SIGKILLs: old file kept %d, new file complete %d, killed mid-write "
      "(a temporary left) %d\n",
      target_name.c_str(), write_ms, random_kills, old_kept, new_written, mid_write);
  if (expect_mid_write) {
    EXPECT_GE(mid_write, random_kills / 10) << "the kills did not land during the write";
  }
  EXPECT_GE(old_kept, 1);
  // Exact offsets: the write that crosses `limit` bytes kills the writer (or fails cleanly).
  std::vector<long long> limits = {0, 1, 100, 4096, 65536, static_cast<long long>(f.new_bytes.size()) - 1};
  std::uniform_int_distribution<long long> offset(1, static_cast<long long>(f.new_bytes.size()) - 1);
  for (int k = 0; k < 8; ++k) limits.push_back(offset(rng));
  int signalled = 0;
  for (long long limit : limits) {
    if (limit >= static_cast<long long>(f.new_bytes.size())) continue;
    fs::copy_file(f.old_src, target, fs::copy_options::overwrite_existing);
    const Outcome o = run_writer(f.new_src, target, -1, limit);
    const bool by_signal = WIFSIGNALED(o.status) && WTERMSIG(o.status) == SIGXFSZ;
    const bool failed_cleanly = WIFEXITED(o.status) && WEXITSTATUS(o.status) != 0;
    EXPECT_TRUE(by_signal || failed_cleanly) << "limit " << limit << ": the writer went on past the limit";
    signalled += by_signal;
    EXPECT_TRUE(read_bytes(target) == f.old_bytes)
        << "killed at byte " << limit << ": the old file is damaged";
    const int temps = sweep_temporaries(work, target);
    if (failed_cleanly) {
      EXPECT_EQ(temps, 0) << "a failed write must remove its temporary";
    }
  }
  std::printf("%s: %zu kills at exact byte offsets (%d by SIGXFSZ): old file intact each time\n",
              target_name.c_str(), limits.size(), signalled);
  EXPECT_GT(signalled, 0);
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("anamorph_never_lost_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A project with two layers on an ellipse rig (a JSON of a few hundred kilobytes).
Project sample_project() {
  OrbitParams cam{.radius = 3.0, .width = 300, .height = 240};
  Image mask(cam.width, cam.height, 1, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if ((x - 150.0) * (x - 150.0) / (110.0 * 110.0) + (y - 120.0) * (y - 120.0) / (80.0 * 80.0) < 1.0)
        *mask.pixel(x, y) = 255;
  Project p;
  p.model_path = "demo";
  for (int k = 0; k < 2; ++k) {
    ProjectLayer l;
    l.name = "layer " + std::to_string(k);
    l.rig =
        build_rig(mask, {0.4 * k, 0.1}, cam, {{100.5, 120.5}, {150.5, 80.5}, {200.5, 130.5}, {150.5, 170.5}});
    l.rig.handles[0].translation = {3.0 + k, -2.0};
    p.layers.push_back(std::move(l));
  }
  return p;
}

}  // namespace

TEST(NeverLost, ProjectSaveKilledMidWriteKeepsTheOldFile) {
  Files f;
  f.dir = fresh_dir("project");
  Project p = sample_project();
  f.old_src = f.dir / "old.anamorph.json";
  save_project(f.old_src, p);
  p.layers[1].rig.handles[2].rotation = 0.25;
  p.layers.push_back(p.layers[0]);  // the new file is larger, so a truncation can be told apart
  f.new_src = f.dir / "new.anamorph.json";
  save_project(f.new_src, p);
  f.old_bytes = read_bytes(f.old_src);
  f.new_bytes = read_bytes(f.new_src);
  ASSERT_GT(f.old_bytes.size(), 100000u);
  kill_repeatedly(f, "scene.anamorph.json", 25, false);
  fs::remove_all(f.dir);
}

TEST(NeverLost, BakedModelWriteKilledMidWriteKeepsTheOldFile) {
  Files f;
  f.dir = fresh_dir("model");
  Model m = load_model_or_builtin("demo:20000");
  ASSERT_GT(m.splats.size(), 0u);
  f.old_src = f.dir / "old.ply";
  save_model(f.old_src, m);
  m.splats.positions.col(0).array() += 0.01f;  // "deformed"
  f.new_src = f.dir / "new.ply";
  save_model(f.new_src, m);
  f.old_bytes = read_bytes(f.old_src);
  f.new_bytes = read_bytes(f.new_src);
  ASSERT_GT(f.new_bytes.size(), 1000000u);  // 20,000 splats of degree 3: ≈ 5 MB
  kill_repeatedly(f, "baked.ply", 25, true);
  fs::remove_all(f.dir);
}
