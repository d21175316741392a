// Helpers shared by the splat I/O tests: random clouds, temporary folders, raw file access and
// bit-level comparisons.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "anamorph/model/splat_cloud.h"

namespace anamorph::test {

inline std::filesystem::path shared_splats() {
  return std::filesystem::path(ANAMORPH_SHARED_DATA) / "splats";
}

// A fresh, empty folder under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("anamorph_splat_test_" + std::to_string(rd()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_all(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Random but plausible 3DGS values (log scales around −4, quaternions not unit length).
inline SplatCloud make_cloud(size_t n, int degree, bool normals, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  SplatCloud c;
  c.resize(n, degree, normals);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(n); ++i) {
    for (int k = 0; k < 3; ++k) {
      c.positions(i, k) = 3.f * u(rng);
      c.log_scales(i, k) = -4.f + u(rng);
      c.sh_dc(i, k) = 1.5f * u(rng);
      if (normals) c.normals(i, k) = u(rng);
    }
    for (int k = 0; k < 4; ++k) c.rotations(i, k) = 1.5f * u(rng);
    c.opacity_logits[i] = 4.f * u(rng);
    for (Eigen::Index k = 0; k < c.sh_rest.cols(); ++k) c.sh_rest(i, k) = 0.4f * u(rng);
  }
  return c;
}

template <typename M>
bool same_bits(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0);
}

inline void expect_same_cloud(const SplatCloud& a, const SplatCloud& b) {
  EXPECT_EQ(a.size(), b.size());
  EXPECT_EQ(a.sh_degree, b.sh_degree);
  EXPECT_TRUE(same_bits(a.positions, b.positions));
  EXPECT_TRUE(same_bits(a.log_scales, b.log_scales));
  EXPECT_TRUE(same_bits(a.rotations, b.rotations));
  EXPECT_TRUE(same_bits(a.opacity_logits, b.opacity_logits));
  EXPECT_TRUE(same_bits(a.sh_dc, b.sh_dc));
  EXPECT_TRUE(same_bits(a.sh_rest, b.sh_rest));
  EXPECT_TRUE(same_bits(a.normals, b.normals));
  ASSERT_EQ(a.extras.size(), b.extras.size());
  for (size_t e = 0; e < a.extras.size(); ++e) {
    EXPECT_EQ(a.extras[e].name, b.extras[e].name);
    EXPECT_EQ(a.extras[e].type, b.extras[e].type);
    EXPECT_EQ(a.extras[e].bytes, b.extras[e].bytes);
  }
  EXPECT_EQ(a.ply_comments, b.ply_comments);
  EXPECT_EQ(a.extra_elements_before, b.extra_elements_before);
  ASSERT_EQ(a.extra_elements.size(), b.extra_elements.size());
  for (size_t e = 0; e < a.extra_elements.size(); ++e) {
    const ExtraElement &x = a.extra_elements[e], &y = b.extra_elements[e];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.count, y.count);
    ASSERT_EQ(x.properties.size(), y.properties.size());
    for (size_t p = 0; p < x.properties.size(); ++p) {
      EXPECT_EQ(x.properties[p].name, y.properties[p].name);
      EXPECT_EQ(x.properties[p].type, y.properties[p].type);
      EXPECT_EQ(x.properties[p].count_type, y.properties[p].count_type);
    }
    EXPECT_EQ(x.bytes, y.bytes) << "element " << x.name;
  }
}

// Appends the little-endian bytes of a value.
template <typename T>
void put_le(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s.append(b, sizeof(T));
}
template <typename T>
void put_be(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (size_t i = 0; i < sizeof(T); ++i) s.push_back(b[sizeof(T) - 1 - i]);
}

inline float get_f32(const std::string& s, size_t off) {
  float v;
  std::memcpy(&v, s.data() + off, 4);
  return v;
}

}  // namespace anamorph::test
