// Test helpers for the glTF files we write: the Khronos validator (tests/gltf/validate.mjs on node,
// the npm package pinned in web/), and a small GLB reader (the container, the JSON, accessors dense,
// sparse or without data) to check what a file holds.
//
// The including test target defines ANAMORPH_NODE (node's path, "" when absent) and
// ANAMORPH_SOURCE_DIR (anamorph_test does).
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace gltf_check {

// CI sets ANAMORPH_REQUIRE_ALL=1: then what would skip a test fails it.
inline bool require_all() {
  const char* v = std::getenv("ANAMORPH_REQUIRE_ALL");
  return v && std::string(v) == "1";
}

struct Validation {
  bool ran = false;    // false: node or the validator package is missing (why: `output`)
  bool ok = false;     // no errors
  std::string output;  // every issue, one per line, and the summary
};

// Runs a shell command; its exit code 77 counts as "did not run" (skipped).
inline Validation run_command(const std::string& cmd) {
  Validation v;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) {
    v.output = "cannot run " + cmd;
    return v;
  }
  std::array<char, 4096> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) v.output.append(buf.data(), n);
  const int status = ::pclose(p);
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  v.ran = code != 77;
  v.ok = code == 0;
  return v;
}

// Runs `node tests/gltf/SCRIPT ARGS... --web WEB_DIR` (exit 77: skipped, what it needs is missing).
inline Validation run_node_script(const std::string& script, const std::string& args) {
  Validation v;
  const std::string node = ANAMORPH_NODE;
  const std::string src = ANAMORPH_SOURCE_DIR;
  // The web/ folder with node_modules: $ANAMORPH_WEB_DIR (as export-web takes it), else the source tree's.
  const char* env_web = std::getenv("ANAMORPH_WEB_DIR");
  const std::string web = env_web && *env_web ? env_web : src + "/web";
  if (node.empty()) {
    v.output = "node is not installed (scripts/packages-test.txt: nodejs)";
    return v;
  }
  return run_command("'" + node + "' '" + src + "/tests/gltf/" + script + "' --web '" + web + "' " + args +
                     " 2>&1");
}

// The Khronos validator on one file (tests/gltf/validate.mjs).
inline Validation validate(const std::filesystem::path& file) {
  return run_node_script("validate.mjs", "'" + file.string() + "'");
}

// Validates `file`; a missing validator skips the calling test (fails it under ANAMORPH_REQUIRE_ALL=1).
#define EXPECT_GLTF_VALID(file) EXPECT_NODE_SCRIPT_OK(::gltf_check::validate(file), "glTF validator")

// A node script's result: a skip (what it needs is missing) skips the calling test, or fails it under
// ANAMORPH_REQUIRE_ALL=1; otherwise it must have passed. Its output is printed either way.
#define EXPECT_NODE_SCRIPT_OK(result, what)                                               \
  do {                                                                                    \
    const ::gltf_check::Validation v_ = (result);                                         \
    if (!v_.ran) {                                                                        \
      if (::gltf_check::require_all()) FAIL() << (what) << " unavailable: " << v_.output; \
      GTEST_SKIP() << (what) << " unavailable: " << v_.output;                            \
    }                                                                                     \
    EXPECT_TRUE(v_.ok) << v_.output;                                                      \
    std::printf("%s", v_.output.c_str());                                                 \
  } while (0)

struct Glb {  // NOLINT(bugprone-exception-escape): nlohmann::json's constructors
  nlohmann::json doc;
  std::string bin;
};

inline uint32_t u32_at(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

inline Glb read_glb(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  if (s.size() < 20 || s.compare(0, 4, "glTF") != 0 || u32_at(s, 4) != 2 || u32_at(s, 8) != s.size())
    throw std::runtime_error("not a GLB 2 file of the stated length: " + path.string());
  Glb g;
  size_t at = 12;
  while (at + 8 <= s.size()) {
    const uint32_t len = u32_at(s, at), type = u32_at(s, at + 4);
    if (at + 8 + len > s.size() || len % 4 != 0)
      throw std::runtime_error("bad GLB chunk in " + path.string());
    if (type == 0x4E4F534A) g.doc = nlohmann::json::parse(s.substr(at + 8, len));
    if (type == 0x004E4942) g.bin = s.substr(at + 8, len);
    at += 8 + len;
  }
  return g;
}

inline size_t components(const std::string& type) {
  if (type == "SCALAR") return 1;
  if (type == "VEC2") return 2;
  if (type == "VEC3") return 3;
  if (type == "VEC4") return 4;
  throw std::runtime_error("unexpected accessor type " + type);
}

// The bytes of buffer view `view` from `offset`.
inline const char* view_data(const Glb& g, int view, size_t offset = 0) {
  const auto& bv = g.doc["bufferViews"][view];
  return g.bin.data() + bv.value("byteOffset", size_t{0}) + offset;
}

inline uint32_t index_at(const char* p, int component_type, size_t i) {
  if (component_type == 5121) return static_cast<uint8_t>(p[i]);
  if (component_type == 5123) {
    uint16_t v;
    std::memcpy(&v, p + 2 * i, 2);
    return v;
  }
  uint32_t v;
  std::memcpy(&v, p + 4 * i, 4);
  return v;
}

// A float accessor's values, count × components, as a reader sees them (zeros without a buffer view,
// sparse values substituted). Integer accessors (indices) come back converted to float.
inline std::vector<float> read_floats(const Glb& g, int index) {
  const auto& a = g.doc["accessors"][index];
  const size_t comps = components(a["type"]);
  const size_t count = a["count"];
  const int ct = a["componentType"];
  std::vector<float> out(count * comps, 0.f);
  if (a.contains("bufferView")) {
    const char* p = view_data(g, a["bufferView"], a.value("byteOffset", size_t{0}));
    for (size_t i = 0; i < out.size(); ++i) {
      if (ct == 5126)
        std::memcpy(&out[i], p + 4 * i, 4);
      else
        out[i] = static_cast<float>(index_at(p, ct, i));
    }
  }
  if (a.contains("sparse")) {
    const auto& sp = a["sparse"];
    const size_t n = sp["count"];
    const char* ip = view_data(g, sp["indices"]["bufferView"], sp["indices"].value("byteOffset", size_t{0}));
    const char* vp = view_data(g, sp["values"]["bufferView"], sp["values"].value("byteOffset", size_t{0}));
    for (size_t j = 0; j < n; ++j) {
      const uint32_t at = index_at(ip, sp["indices"]["componentType"], j);
      std::memcpy(&out[at * comps], vp + 4 * comps * j, 4 * comps);
    }
  }
  return out;
}

// The indices a sparse accessor substitutes (empty for a dense one).
inline std::vector<uint32_t> sparse_indices(const Glb& g, int index) {
  const auto& a = g.doc["accessors"][index];
  std::vector<uint32_t> out;
  if (!a.contains("sparse")) return out;
  const auto& sp = a["sparse"];
  const char* ip = view_data(g, sp["indices"]["bufferView"], sp["indices"].value("byteOffset", size_t{0}));
  for (size_t j = 0; j < sp["count"].get<size_t>(); ++j)
    out.push_back(index_at(ip, sp["indices"]["componentType"], j));
  return out;
}

}  // namespace gltf_check
