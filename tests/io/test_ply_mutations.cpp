// Mutation run over model files: seeded random edits of PLY headers (property lines corrupted,
// deleted, duplicated, swapped, counts and types changed), truncations and byte flips, applied to
// small generated splat and mesh files (always) and to the real files in ../shared/data (when
// present). Every load must end, within a time bound, with a model or an anamorph error
// (FormatError, IoError, InputError): never a crash, a hang, another exception or a memory blow-up.
// The loads run in forked children with alarm() and an address-space limit, so a crash or a hang is
// counted and fails the test instead of killing or stalling the runner.
//
// ANAMORPH_MUTANTS=N scales the number of mutants per seed file (default: the counts below);
// ANAMORPH_MUTATION_SEED=S changes the random seed; failing mutants are copied to
// $TMPDIR/anamorph_failed_mutants/ for reproduction.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <tbb/global_control.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "test_splat_util.h"

namespace fs = std::filesystem;
using namespace anamorph;

// GCC says __SANITIZE_ADDRESS__, clang __has_feature(address_sanitizer).
#if defined(__SANITIZE_ADDRESS__)
#define ANAMORPH_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ANAMORPH_TEST_UNDER_ASAN 1
#endif
#endif
#ifndef ANAMORPH_TEST_UNDER_ASAN
#define ANAMORPH_TEST_UNDER_ASAN 0
#endif

namespace {

constexpr unsigned kTimeLimitS = 5;  // per load; these files load in milliseconds

enum class Outcome { kLoaded, kAnamorphError, kOtherException, kCrash, kHang };

const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::kLoaded:
      return "loaded";
    case Outcome::kAnamorphError:
      return "anamorph error";
    case Outcome::kOtherException:
      return "other exception";
    case Outcome::kCrash:
      return "crash";
    case Outcome::kHang:
      return "hang";
  }
  return "?";
}

// Loads `path` through every public entry point that accepts it; 0 loaded, 1 anamorph error,
// 2 another exception.
int load_all(const fs::path& path, bool all_entry_points) {
  int code = 0;
  auto attempt = [&](auto&& load) {
    try {
      load();
    } catch (const FormatError&) {
      code = std::max(code, 1);
    } catch (const IoError&) {
      code = std::max(code, 1);
    } catch (const InputError&) {
      code = std::max(code, 1);
    } catch (...) {
      code = 2;
    }
  };
  attempt([&] { load_model(path); });
  if (all_entry_points) {
    attempt([&] { read_splats(path); });
    attempt([&] { read_meshes(path); });
  }
  return code;
}

// Loads mutant(k) for k = 0..count-1 one after the other in a forked child (one fork per run of loads, not
// per load: forking is what costs), each under alarm() and an address-space limit. The child
// reports "started k" and "k ended with code c" through a pipe, so when it dies the parent knows
// which mutant killed it and starts a new child after it. Fills outcomes[k].
void run_in_children(const fs::path& path, size_t count, const std::function<std::string(size_t)>& mutant,
                     bool all_entry_points, std::vector<Outcome>& outcomes) {
  outcomes.assign(count, Outcome::kLoaded);
  size_t first = 0;
  while (first < count) {
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      close(fds[0]);
#if !ANAMORPH_TEST_UNDER_ASAN  // ASan reserves terabytes of shadow address space: no RLIMIT_AS there
      // A lying header must be refused before allocating, not by the machine running out of memory.
      const rlim_t limit = rlim_t{6} << 30;
      const rlimit rl{limit, limit};
      setrlimit(RLIMIT_AS, &rl);
#endif
      tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
      for (size_t k = first; k < count; ++k) {
        test::write_all(path, mutant(k));
        uint32_t msg[2] = {static_cast<uint32_t>(k), 0xffffffffu};
        if (write(fds[1], msg, sizeof msg) != sizeof msg) std::_Exit(3);
        alarm(kTimeLimitS);
        msg[1] = static_cast<uint32_t>(load_all(path, all_entry_points));
        alarm(0);
        if (write(fds[1], msg, sizeof msg) != sizeof msg) std::_Exit(3);
      }
      std::_Exit(0);
    }
    close(fds[1]);
    size_t started = first, next = count;
    bool open = false;  // a load started and did not report
    uint32_t msg[2];
    while (read(fds[0], msg, sizeof msg) == sizeof msg) {
      started = msg[0];
      open = msg[1] == 0xffffffffu;
      if (!open)
        outcomes[started] = msg[1] == 0   ? Outcome::kLoaded
                            : msg[1] == 1 ? Outcome::kAnamorphError
                                          : Outcome::kOtherException;
    }
    close(fds[0]);
    int status = 0;
    waitpid(pid, &status, 0);
    if (open) {
      outcomes[started] =
          WIFSIGNALED(status) && WTERMSIG(status) == SIGALRM ? Outcome::kHang : Outcome::kCrash;
      next = started + 1;
    }
    first = next;
  }
}

// ---- seed files ----

std::string spz_v3_gzip(size_t n, int degree, unsigned seed) {
  std::mt19937 rng(seed);
  const int dim = (degree + 1) * (degree + 1) - 1;
  std::string raw;
  test::put_le<uint32_t>(raw, 0x5053474e);
  test::put_le<uint32_t>(raw, 3);
  test::put_le<uint32_t>(raw, static_cast<uint32_t>(n));
  raw += static_cast<char>(degree);
  raw += static_cast<char>(12);
  raw += '\0';
  raw += '\0';
  const size_t payload = n * (9 + 1 + 3 + 3 + 4 + 3 * static_cast<size_t>(dim));
  for (size_t i = 0; i < payload; ++i) raw += static_cast<char>(rng() & 0xff);
  z_stream zs{};
  deflateInit2(&zs, 6, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&zs, raw.size()) + 64, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(raw.data());
  zs.avail_in = static_cast<uInt>(raw.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

std::string spz_v4(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  const uint64_t sizes[5] = {9 * n, n, 3 * n, 3 * n, 4 * n};
  std::string h;
  test::put_le<uint32_t>(h, 0x5053474e);
  test::put_le<uint32_t>(h, 4);
  test::put_le<uint32_t>(h, static_cast<uint32_t>(n));
  h += '\0';                      // degree 0
  h += static_cast<char>(12);     // fractional bits
  h += '\0';                      // flags
  h += static_cast<char>(5);      // streams
  test::put_le<uint32_t>(h, 32);  // table of contents offset
  h.resize(32, '\0');
  std::string toc, body;
  for (uint64_t s : sizes) {
    std::string raw(s, '\0');
    for (auto& c : raw) c = static_cast<char>(rng() & 0x3f);
    std::string z(ZSTD_compressBound(s), '\0');
    z.resize(ZSTD_compress(z.data(), z.size(), raw.data(), raw.size(), 3));
    test::put_le<uint64_t>(toc, z.size());
    test::put_le<uint64_t>(toc, s);
    body += z;
  }
  return h + toc + body;
}

TriMesh small_mesh() {
  TriMesh m;
  m.vertices.resize(5, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, 0.5f, 1;
  m.faces.resize(6, 3);
  m.faces << 0, 2, 1, 0, 3, 2, 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4;
  m.uvs.resize(5, 2);
  m.uvs << 0, 0, 1, 0, 1, 1, 0, 1, 0.5f, 0.5f;
  m.colors.resize(5, 4);
  m.colors.setConstant(0.5f);
  return m;
}

// A binary mesh PLY with normals, colours, quads, an extra element and a list in the vertex rows.
std::string binary_mesh_ply(bool big_endian) {
  std::string s = std::string("ply\nformat ") + (big_endian ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\ncomment generated\nelement vertex 5\nproperty float x\nproperty float y\n"
                  "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                  "property list uchar short tags\n"
                  "element face 3\nproperty list uchar uint vertex_indices\nproperty int flags\n"
                  "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  auto put = [&](auto v) { big_endian ? test::put_be(s, v) : test::put_le(s, v); };
  const float p[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 0.5f, 1}};
  for (int i = 0; i < 5; ++i) {
    for (float c : p[i]) put(c);
    for (float c : {0.f, 0.f, 1.f}) put(c);
    for (int c = 0; c < 3; ++c) s += static_cast<char>(40 * i + c);
    s += static_cast<char>(i % 3);
    for (int k = 0; k < i % 3; ++k) put(static_cast<int16_t>(k));
  }
  const std::vector<std::vector<uint32_t>> faces = {{0, 3, 2, 1}, {0, 1, 4}, {1, 2, 4}};
  for (const auto& f : faces) {
    s += static_cast<char>(f.size());
    for (uint32_t i : f) put(i);
    put(int32_t{7});
  }
  put(int32_t{0});
  put(int32_t{1});
  return s;
}

std::string off_text() {
  return "OFF\n5 6 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 1\n3 0 2 1\n3 0 3 2\n3 0 1 4\n3 1 2 4\n"
         "3 2 3 4\n3 3 0 4\n";
}

// ---- mutations ----

struct Mutator {
  std::mt19937_64 rng;
  explicit Mutator(uint64_t seed) : rng(seed) {}

  size_t pick(size_t n) { return n == 0 ? 0 : static_cast<size_t>(rng() % n); }

  static std::vector<std::string> split_lines(const std::string& text) {
    std::vector<std::string> lines;
    size_t pos = 0;
    while (pos < text.size()) {
      const size_t nl = text.find('\n', pos);
      if (nl == std::string::npos) {
        lines.push_back(text.substr(pos));
        break;
      }
      lines.push_back(text.substr(pos, nl - pos));
      pos = nl + 1;
    }
    return lines;
  }

  std::string random_type() {
    static const char* types[] = {"char",
                                  "uchar",
                                  "short",
                                  "ushort",
                                  "int",
                                  "uint",
                                  "float",
                                  "double",
                                  "int8",
                                  "uint32",
                                  "float64",
                                  "list uchar int",
                                  "flaot",
                                  "list float float",
                                  "list int uchar",
                                  ""};
    return types[pick(std::size(types))];
  }

  std::string random_count(const std::string& old) {
    uint64_t c = 0;
    try {
      c = std::stoull(old);
    } catch (...) {
    }
    const std::string choices[] = {"0",
                                   "1",
                                   std::to_string(c + 1),
                                   std::to_string(c > 0 ? c - 1 : 0),
                                   std::to_string(2 * c),
                                   std::to_string(c / 2),
                                   "4000000000",
                                   "18446744073709551615",
                                   "99999999999999999999999",
                                   "-1",
                                   "12abc"};
    return choices[pick(std::size(choices))];
  }

  // One edit of the header lines (indices > 0; line 0 is the magic).
  void edit_header(std::vector<std::string>& lines) {
    std::vector<size_t> props, elements;
    for (size_t i = 1; i < lines.size(); ++i) {
      if (lines[i].rfind("property", 0) == 0) props.push_back(i);
      if (lines[i].rfind("element", 0) == 0) elements.push_back(i);
    }
    if (props.empty() || lines.size() < 3) return;
    switch (pick(7)) {
      case 0: {  // corrupt characters of a property line
        std::string& l = lines[props[pick(props.size())]];
        const size_t k = 1 + pick(3);
        for (size_t j = 0; j < k && !l.empty(); ++j) {
          const uint64_t r = rng();
          l[pick(l.size())] = r % 4 == 0 ? static_cast<char>(r >> 8) : static_cast<char>(32 + (r >> 8) % 95);
        }
        break;
      }
      case 1:  // delete a property line
        lines.erase(lines.begin() + static_cast<long>(props[pick(props.size())]));
        break;
      case 2: {  // duplicate a property line somewhere in the header
        const std::string l = lines[props[pick(props.size())]];
        lines.insert(lines.begin() + static_cast<long>(1 + pick(lines.size() - 1)), l);
        break;
      }
      case 3: {  // swap two header lines
        const size_t a = 1 + pick(lines.size() - 1), b = 1 + pick(lines.size() - 1);
        std::swap(lines[a], lines[b]);
        break;
      }
      case 4: {  // change an element count
        if (elements.empty()) break;
        std::string& l = lines[elements[pick(elements.size())]];
        const size_t sp = l.rfind(' ');
        if (sp != std::string::npos) l = l.substr(0, sp + 1) + random_count(l.substr(sp + 1));
        break;
      }
      case 5: {  // change a property's type
        std::string& l = lines[props[pick(props.size())]];
        const size_t sp = l.rfind(' ');
        if (sp != std::string::npos) l = "property " + random_type() + l.substr(sp);
        break;
      }
      default: {  // rename a property to another one of the header (or garble the keyword)
        std::string& l = lines[props[pick(props.size())]];
        const std::string& other = lines[props[pick(props.size())]];
        const size_t sp = l.rfind(' '), osp = other.rfind(' ');
        if (sp != std::string::npos && osp != std::string::npos) l = l.substr(0, sp) + other.substr(osp);
        if (pick(4) == 0) l[0] = 'P';
        break;
      }
    }
  }

  std::string mutate(const std::string& file) {
    std::string out = file;
    const size_t header_end = file.rfind("end_header\n", 1 << 16);
    const bool ply = file.rfind("ply", 0) == 0 && header_end != std::string::npos;
    const size_t op = pick(ply ? 10 : 4);
    if (op == 0) {  // truncate anywhere
      out.resize(pick(out.size()));
    } else if (op == 1 || op == 2) {  // flip 1–16 random bytes
      const size_t k = 1 + pick(16);
      for (size_t j = 0; j < k && !out.empty(); ++j) out[pick(out.size())] = static_cast<char>(rng());
    } else if (op == 3) {  // flip bits near the start (headers, magic, counts)
      const size_t span = std::min<size_t>(out.size(), 256);
      for (size_t j = 0; j < 1 + pick(4) && span > 0; ++j)
        out[pick(span)] ^= static_cast<char>(1u << pick(8));
    } else {  // header edits, one to four
      std::vector<std::string> lines = split_lines(file.substr(0, header_end));
      const size_t edits = op >= 8 ? 2 + pick(3) : 1;
      for (size_t e = 0; e < edits; ++e) edit_header(lines);
      std::string h;
      for (const auto& l : lines) h += l + '\n';
      out = h + file.substr(header_end);
      if (op == 9) out.resize(h.size() + pick(out.size() - h.size() + 1));  // and truncate the body
    }
    return out;
  }
};

uint64_t env_u64(const char* name, uint64_t fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtoull(v, nullptr, 10) : fallback;
}

struct Seed {
  std::string name;  // file name (its extension routes the load)
  std::string bytes;
  size_t mutants;
  bool all_entry_points;
};

class PlyMutations : public ::testing::Test {
 protected:
  // Runs the mutants of every seed; returns the number of failures (crash, hang, other exception).
  void run(const std::vector<Seed>& seeds) {
    const double scale = static_cast<double>(env_u64("ANAMORPH_MUTANTS", 100)) / 100.0;
    const uint64_t base_seed = env_u64("ANAMORPH_MUTATION_SEED", 20261217);
    const fs::path failed_dir = fs::temp_directory_path() / "anamorph_failed_mutants";
    size_t counts[5] = {};
    size_t total = 0;
    for (size_t si = 0; si < seeds.size(); ++si) {
      const Seed& s = seeds[si];
      const fs::path path = dir_ / s.name;
      // The unmutated seed must load: the harness itself works, and the seed is a valid file.
      std::vector<Outcome> outcomes;
      run_in_children(
          path, 1, [&](size_t) { return s.bytes; }, false, outcomes);
      EXPECT_EQ(outcomes[0], Outcome::kLoaded) << "seed " << s.name << " does not load";
      // Mutant k depends on (seed, file, k) only, so it is made again where it is needed.
      auto mutant = [&](size_t k) { return Mutator(base_seed + 7919 * si + 104729 * k).mutate(s.bytes); };
      const size_t n = static_cast<size_t>(static_cast<double>(s.mutants) * scale);
      const auto t0 = std::chrono::steady_clock::now();
      run_in_children(path, n, mutant, s.all_entry_points, outcomes);
      std::printf("[ mutants  ] %s: %zu in %.1f s\n", s.name.c_str(), n,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      for (size_t k = 0; k < n; ++k) {
        const Outcome o = outcomes[k];
        ++counts[static_cast<int>(o)];
        ++total;
        if (o == Outcome::kOtherException || o == Outcome::kCrash || o == Outcome::kHang) {
          fs::create_directories(failed_dir);
          const fs::path keep = failed_dir / (std::to_string(k) + "_" + s.name);
          test::write_all(keep, mutant(k));
          ADD_FAILURE() << outcome_name(o) << " on mutant " << k << " of " << s.name << " (kept as " << keep
                        << ")";
        }
      }
    }
    std::printf(
        "[ mutants  ] %zu: %zu loaded, %zu anamorph errors, %zu other exceptions, %zu crashes, "
        "%zu hangs\n",
        total, counts[0], counts[1], counts[2], counts[3], counts[4]);
    EXPECT_GT(counts[1], total / 4) << "most mutants should be refused; the mutations did too little";
  }

  void SetUp() override {
    // Thousands of small writes: in memory (/dev/shm) where there is one, else the temp folder.
    std::error_code ec;
    const fs::path base = fs::is_directory("/dev/shm", ec) && access("/dev/shm", W_OK) == 0
                              ? fs::path("/dev/shm")
                              : fs::temp_directory_path();
    dir_ = base / ("anamorph_mutants_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

}  // namespace

TEST_F(PlyMutations, GeneratedFilesNeverCrashOrHang) {
  std::vector<Seed> seeds;
  auto splat_ply = [&](const std::string& name, size_t n, int degree, bool normals, PlyEncoding enc) {
    write_splats_ply(dir_ / name, test::make_cloud(n, degree, normals, 3), {.encoding = enc});
    seeds.push_back({name, test::read_all(dir_ / name), 500, true});
  };
  splat_ply("le.ply", 12, 1, true, PlyEncoding::kBinaryLittleEndian);
  splat_ply("ascii.ply", 6, 0, false, PlyEncoding::kAscii);
  splat_ply("be.ply", 5, 2, false, PlyEncoding::kBinaryBigEndian);
  write_meshes(dir_ / "mesh.ply", {small_mesh()});
  seeds.push_back({"mesh.ply", test::read_all(dir_ / "mesh.ply"), 500, true});
  seeds.push_back({"mesh_le.ply", binary_mesh_ply(false), 500, true});
  seeds.push_back({"mesh_be.ply", binary_mesh_ply(true), 300, true});
  seeds.push_back({"mesh.off", off_text(), 200, false});
  write_splats_dotsplat(dir_ / "s.splat", test::make_cloud(8, 0, false, 4));
  seeds.push_back({"s.splat", test::read_all(dir_ / "s.splat"), 100, false});
  seeds.push_back({"v3.spz", spz_v3_gzip(20, 1, 5), 200, false});
  seeds.push_back({"v4.spz", spz_v4(20, 6), 200, false});
  run(seeds);
}

TEST_F(PlyMutations, SharedFilesNeverCrashOrHang) {
  const fs::path data = fs::path(ANAMORPH_SHARED_DATA);
  if (!fs::is_directory(data / "splats")) GTEST_SKIP() << "shared test data absent: " << data / "splats";
  std::vector<Seed> seeds;
  for (const auto& [file, count] :
       {std::pair{"splats/pc_short.ply", 600}, std::pair{"splats/donut_fused.ply", 80},
        std::pair{"splats/guitar.compressed.ply", 100}, std::pair{"splats/biker.spz", 20},
        std::pair{"meshes/cow.off", 60}}) {
    if (!fs::is_regular_file(data / file)) continue;
    seeds.push_back(
        {fs::path(file).filename().string(), test::read_all(data / file), static_cast<size_t>(count), false});
  }
  run(seeds);
}
