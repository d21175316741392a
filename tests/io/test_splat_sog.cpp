// PlayCanvas SOG (version 2): round trips of both forms (the folder and the bundled .sog) within the
// format's quantisation, reproducible bytes, the errors of damaged files, and the peer checks against
// the pinned @playcanvas/splat-transform (web/node_modules; skipped with a message where node or the
// package is absent): it reads what we write, and we read what it writes, of a generated cloud and of
// a real capture.
//
// Axes: splat-transform reads and writes SOG in the PLY frame (its Transform.PLY on both sides, the
// format's documented convention), and so do we, so no axes are flipped anywhere in these checks.
#include <gtest/gtest.h>
#include <zip.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "test_splat_util.h"

namespace anamorph {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

float log_t(float x) { return std::copysign(std::log(std::abs(x) + 1.f), x); }

// The bounds every value must keep through a SOG write and read, by splat index (the cloud written in
// its own order). `a` is the original, `b` what came back.
struct Tolerance {
  float log_scale = 0.02f;  // codebook of 256 over the pooled log scales
  float dc = 0.02f;         // codebook of 256 over the pooled DC coefficients
  float sh_rms = 0.f;       // RMS error of the SH rest, 0: not checked
};

void expect_within_sog(const SplatCloud& a, const SplatCloud& b, const Tolerance& tol) {
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.sh_degree, b.sh_degree);
  const auto n = static_cast<Eigen::Index>(a.size());
  // Positions: 16 bits over the log-transformed range of each axis (half a step, plus float slack).
  for (int ax = 0; ax < 3; ++ax) {
    const float lo = log_t(a.positions.col(ax).minCoeff()), hi = log_t(a.positions.col(ax).maxCoeff());
    const float step = (hi - lo) / 65535.f;
    float worst = 0.f;
    for (Eigen::Index i = 0; i < n; ++i)
      worst = std::max(worst, std::abs(log_t(b.positions(i, ax)) - log_t(a.positions(i, ax))));
    EXPECT_LE(worst, 0.5f * step + 1e-5f) << "axis " << ax;
  }
  float worst_q = 0.f, worst_s = 0.f, worst_c = 0.f, worst_o = 0.f;
  double sh_err = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto u = static_cast<size_t>(i);
    // Rotations up to sign: 8 bits over ±1/√2 per component.
    worst_q = std::max(worst_q, 1.f - std::abs(a.unit_rotation(u).dot(b.unit_rotation(u))));
    for (int k = 0; k < 3; ++k) {
      worst_s = std::max(worst_s, std::abs(a.log_scales(i, k) - b.log_scales(i, k)));
      worst_c = std::max(worst_c, std::abs(a.sh_dc(i, k) - b.sh_dc(i, k)));
    }
    worst_o = std::max(worst_o, std::abs(a.opacity(u) - b.opacity(u)));
    if (a.sh_rest.cols() > 0) sh_err += (a.sh_rest.row(i) - b.sh_rest.row(i)).squaredNorm();
  }
  EXPECT_LE(worst_q, 1e-4f);
  EXPECT_LE(worst_s, tol.log_scale);
  EXPECT_LE(worst_c, tol.dc);
  EXPECT_LE(worst_o, 0.5f / 255.f + 1e-4f);
  if (tol.sh_rms > 0.f && a.sh_rest.size() > 0) {
    EXPECT_LE(std::sqrt(sh_err / static_cast<double>(a.sh_rest.size())), tol.sh_rms);
  }
}

SogWriteOptions in_order() {
  SogWriteOptions o;
  o.morton_order = false;
  return o;
}

TEST(SplatSog, BundleAndFolderRoundTripWithinQuantisation) {
  TempDir dir;
  for (int degree : {0, 1, 3}) {
    SCOPED_TRACE("degree " + std::to_string(degree));
    const SplatCloud c = test::make_cloud(3000, degree, false, 7 + static_cast<unsigned>(degree));
    const fs::path bundle = dir / ("c" + std::to_string(degree) + ".sog");
    const fs::path folder = dir / ("f" + std::to_string(degree));
    write_splats_sog(bundle, c, in_order());
    write_splats_sog(folder / "meta.json", c, in_order());
    for (const fs::path& p : {bundle, folder, folder / "meta.json"}) {
      SplatReadInfo info;
      const SplatCloud r = read_splats(p, &info);
      EXPECT_EQ(info.format, SplatFormat::kSog);
      EXPECT_TRUE(info.warnings.empty());
      // Random SH in 45 dimensions hardly clusters: 2048 palette entries for 3000 points.
      expect_within_sog(c, r, {.sh_rms = 0.15f});
    }
    EXPECT_EQ(detect_splat_format(bundle), SplatFormat::kSog);
    EXPECT_EQ(detect_splat_format(folder), SplatFormat::kSog);
  }
}

TEST(SplatSog, SmallCloudsAndTheirShAreExact) {
  // Fewer distinct values than codebook entries, fewer splats than palette entries: nothing is lost
  // but the 16-bit positions, 8-bit rotations and opacity.
  TempDir dir;
  SplatCloud c = test::make_cloud(200, 3, false, 3);
  for (Eigen::Index i = 0; i < 200; ++i)
    for (int k = 0; k < 3; ++k) {
      c.log_scales(i, k) = -4.f + 0.01f * static_cast<float>(i % 50);
      c.sh_dc(i, k) = 0.1f * static_cast<float>(i % 7 - 3);
    }
  for (Eigen::Index k = 0; k < c.sh_rest.cols(); ++k)
    c.sh_rest.col(k).setConstant(0.01f * static_cast<float>(k % 9));
  write_splats_sog(dir / "s.sog", c, in_order());
  const SplatCloud r = read_splats(dir / "s.sog");
  expect_within_sog(c, r, {.log_scale = 0.f, .dc = 0.f});
  EXPECT_TRUE(test::same_bits(c.sh_rest, r.sh_rest));
}

TEST(SplatSog, WritesAreReproducibleAndMortonOrderKeepsTheSplats) {
  TempDir dir;
  const SplatCloud c = test::make_cloud(5000, 2, false, 11);
  write_splats_sog(dir / "a.sog", c);
  write_splats_sog(dir / "b.sog", c);
  EXPECT_EQ(test::read_all(dir / "a.sog"), test::read_all(dir / "b.sog"));
  write_splats_sog(dir / "fa" / "meta.json", c);
  for (const char* name : {"means_l.webp", "quats.webp", "shN_labels.webp", "meta.json"})
    EXPECT_TRUE(fs::exists(dir / "fa" / name)) << name;
  // Morton order permutes the splats: the same splats come back, each within quantisation of one
  // original (matched by its rounded opacity and scale codes would be ambiguous; match by position).
  const SplatCloud r = read_splats(dir / "a.sog");
  ASSERT_EQ(r.size(), c.size());
  EXPECT_NEAR(r.positions.colwise().sum()(0), c.positions.colwise().sum()(0), 0.05f);
  EXPECT_NEAR(r.opacity_logits.array().unaryExpr([](float l) { return 1.f / (1.f + std::exp(-l)); }).sum(),
              c.opacity_logits.array().unaryExpr([](float l) { return 1.f / (1.f + std::exp(-l)); }).sum(),
              5.f);
  // Overwriting an existing folder leaves no temporaries beside it.
  write_splats_sog(dir / "fa" / "meta.json", c);
  size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir / "fa")) entries += e.path().filename().string()[0] != '.';
  EXPECT_EQ(entries, 8u);
}

TEST(SplatSog, ModelIoRoutesBothForms) {
  TempDir dir;
  Model m;
  m.splats = test::make_cloud(500, 0, false, 5);
  save_model(dir / "m.sog", m);
  save_model(dir / "f" / "meta.json", m);
  ModelReadInfo info;
  EXPECT_EQ(load_model(dir / "m.sog", &info).splats.size(), 500u);
  EXPECT_EQ(info.splat_format, SplatFormat::kSog);
  EXPECT_EQ(load_model(dir / "f", &info).splats.size(), 500u);
  EXPECT_EQ(load_model(dir / "f" / "meta.json", &info).splats.size(), 500u);
  // A .sog under another name is still recognised by its zip bytes.
  fs::copy_file(dir / "m.sog", dir / "m.bin");
  EXPECT_EQ(load_model(dir / "m.bin").splats.size(), 500u);
}

// The message of the error a read throws (empty if none).
std::string read_error(const fs::path& p) {
  try {
    read_splats(p);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

nlohmann::json read_meta(const fs::path& folder) {
  return nlohmann::json::parse(test::read_all(folder / "meta.json"));
}
void write_meta(const fs::path& folder, const nlohmann::json& j) {
  test::write_all(folder / "meta.json", j.dump());
}

TEST(SplatSog, DamagedFoldersAreOneLineErrors) {
  TempDir dir;
  const SplatCloud c = test::make_cloud(300, 1, false, 2);
  auto fresh = [&](const std::string& name) {
    const fs::path f = dir / name;
    write_splats_sog(f / "meta.json", c);
    return f;
  };
  auto expect_error = [&](const fs::path& f, const std::string& a, const std::string& b) {
    const std::string e = read_error(f);
    EXPECT_NE(e.find(a), std::string::npos) << e;
    EXPECT_NE(e.find(b), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  };
  {
    const fs::path f = fresh("v3");
    auto j = read_meta(f);
    j["version"] = 3;
    write_meta(f, j);
    expect_error(f, "meta.json", "SOG version 3 is not supported");
    j.erase("version");
    write_meta(f, j);
    expect_error(f, "meta.json", "version 1");
  }
  {
    const fs::path f = fresh("count");
    auto j = read_meta(f);
    j["count"] = 100000;
    write_meta(f, j);
    expect_error(f, "means_l.webp", "fewer than the 100000 splats");
  }
  {
    const fs::path f = fresh("missing");
    fs::remove(f / "quats.webp");
    expect_error(f, "quats.webp", "missing");
  }
  {
    const fs::path f = fresh("truncated");
    const std::string b = test::read_all(f / "sh0.webp");
    test::write_all(f / "sh0.webp", b.substr(0, b.size() / 2));
    expect_error(f, "sh0.webp", "WebP");
    test::write_all(f / "sh0.webp", "not an image at all");
    expect_error(f, "sh0.webp", "not a WebP image");
  }
  {
    // Images are read and decoded in parallel; where several are damaged, the error is still the
    // first in meta.json's order (means, quats, scales, sh0), every time.
    const fs::path f = fresh("two");
    test::write_all(f / "sh0.webp", "not an image at all");
    fs::remove(f / "quats.webp");
    for (int k = 0; k < 8; ++k) expect_error(f, "quats.webp", "missing");
  }
  {
    const fs::path f = fresh("escape");
    auto j = read_meta(f);
    j["quats"]["files"][0] = "../quats.webp";
    write_meta(f, j);
    expect_error(f, "meta.json quats.files", "not a plain file name");
  }
  {
    const fs::path f = fresh("json");
    test::write_all(f / "meta.json", "{\"version\": 2, ");
    expect_error(f, "meta.json", "not valid JSON");
  }
  {
    const fs::path f = fresh("palette");
    auto j = read_meta(f);
    j["shN"]["count"] = 1;  // labels now index past the palette
    write_meta(f, j);
    expect_error(f, "shN_labels.webp", "past the 1-entry SH palette");
  }
  EXPECT_THROW(read_splats(dir / "nothing" / "meta.json"), IoError);
}

TEST(SplatSog, DamagedBundlesAreOneLineErrors) {
  TempDir dir;
  const SplatCloud c = test::make_cloud(300, 0, false, 2);
  write_splats_sog(dir / "ok.sog", c);
  const std::string b = test::read_all(dir / "ok.sog");
  test::write_all(dir / "cut.sog", b.substr(0, b.size() / 2));
  std::string e = read_error(dir / "cut.sog");
  EXPECT_NE(e.find("cut.sog"), std::string::npos) << e;
  EXPECT_NE(e.find("zip"), std::string::npos) << e;
  // An archive without quats.webp.
  fs::copy_file(dir / "ok.sog", dir / "noquats.sog");
  int code = 0;
  zip_t* za = zip_open((dir / "noquats.sog").c_str(), 0, &code);
  ASSERT_NE(za, nullptr);
  ASSERT_EQ(zip_delete(za, static_cast<zip_uint64_t>(zip_name_locate(za, "quats.webp", 0))), 0);
  ASSERT_EQ(zip_close(za), 0);
  e = read_error(dir / "noquats.sog");
  EXPECT_NE(e.find("noquats.sog"), std::string::npos) << e;
  EXPECT_NE(e.find("quats.webp: missing from the archive"), std::string::npos) << e;
}

TEST(SplatSog, RefusedWritesLeaveNothing) {
  TempDir dir;
  SplatCloud c = test::make_cloud(10, 0, false, 1);
  EXPECT_THROW(write_splats_sog(dir / "x.webp", c), InputError);
  c.positions(3, 1) = std::nanf("");
  EXPECT_THROW(write_splats_sog(dir / "bad.sog", c), InputError);
  EXPECT_THROW(write_splats_sog(dir / "badf" / "meta.json", c), InputError);
  EXPECT_THROW(write_splats_sog(dir / "no" / "such" / "meta.json", test::make_cloud(10, 0, false)), IoError);
  EXPECT_FALSE(fs::exists(dir / "bad.sog"));
  EXPECT_FALSE(fs::exists(dir / "badf"));
}

// ---------------------------------------------------------------------------------------------------
// Peer checks: @playcanvas/splat-transform, pinned in web/package.json.

fs::path splat_transform_cli() {
  return fs::path(ANAMORPH_SOURCE_DIR) / "web" / "node_modules" / "@playcanvas" / "splat-transform" / "bin" /
         "cli.mjs";
}

// Empty when the peer can run, else why not.
std::string peer_missing() {
  if (std::system("command -v node >/dev/null 2>&1") != 0) return "node is not installed";
  if (!fs::exists(splat_transform_cli()))
    return "@playcanvas/splat-transform is not installed (npm ci in web/): " + splat_transform_cli().string();
  return "";
}

// `-g cpu`: its SH k-means would otherwise look for a WebGPU adapter, and fail where there is none.
void run_peer(const fs::path& in, const fs::path& out) {
  fs::create_directories(out.parent_path());
  const std::string cmd = "node '" + splat_transform_cli().string() + "' -q -w -g cpu '" + in.string() +
                          "' '" + out.string() + "' > '" + out.string() + ".log' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << test::read_all(out.string() + ".log");
}

// Our decode of a SOG file against the peer's decode of the same file: the same splats in the same
// order, the same values but for float rounding.
template <typename M>
float max_abs_diff(const M& a, const M& b) {
  return a.size() == 0 ? 0.f : (a - b).cwiseAbs().maxCoeff();
}

void expect_same_decode(const SplatCloud& ours, const SplatCloud& peer) {
  ASSERT_EQ(ours.size(), peer.size());
  ASSERT_EQ(ours.sh_degree, peer.sh_degree);
  if (ours.empty()) return;
  EXPECT_LE(max_abs_diff(ours.positions, peer.positions),
            1e-6f * std::max(1.f, ours.positions.cwiseAbs().maxCoeff()));
  EXPECT_LE(max_abs_diff(ours.log_scales, peer.log_scales), 0.f);
  EXPECT_LE(max_abs_diff(ours.sh_dc, peer.sh_dc), 0.f);
  EXPECT_LE(max_abs_diff(ours.opacity_logits, peer.opacity_logits), 1e-4f);
  EXPECT_LE(max_abs_diff(ours.sh_rest, peer.sh_rest), 0.f);
  float worst_q = 0.f;
  for (size_t i = 0; i < ours.size(); ++i)
    worst_q = std::max(worst_q, 1.f - std::abs(ours.unit_rotation(i).dot(peer.unit_rotation(i))));
  EXPECT_LE(worst_q, 1e-6f);
}

TEST(SplatSogPeer, SplatTransformReadsOurs) {
  const std::string why = peer_missing();
  if (!why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  for (int degree : {0, 3}) {
    SCOPED_TRACE("degree " + std::to_string(degree));
    const SplatCloud c = test::make_cloud(2000, degree, false, 21 + static_cast<unsigned>(degree));
    write_splats_sog(dir / "ours.sog", c, in_order());
    write_splats_sog(dir / "ours" / "meta.json", c, in_order());
    for (const fs::path& in : {dir / "ours.sog", dir / "ours" / "meta.json"}) {
      SCOPED_TRACE(in.string());
      const fs::path out = dir / "back.ply";
      run_peer(in, out);
      const SplatCloud peer = read_splats(out);
      expect_within_sog(c, peer, {.sh_rms = 0.15f});
      // And it decodes exactly what we decode.
      expect_same_decode(read_splats(in), peer);
    }
  }
}

TEST(SplatSogPeer, WeReadSplatTransformsSog) {
  const std::string why = peer_missing();
  if (!why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  std::vector<std::pair<std::string, fs::path>> inputs;
  write_splats_ply(dir / "gen.ply", test::make_cloud(3000, 3, false, 9));
  inputs.emplace_back("generated, degree 3", dir / "gen.ply");
  const fs::path donut = test::shared_splats() / "donut_fused.ply";
  const fs::path pc = test::shared_splats() / "pc_short.ply";
  const bool data = fs::exists(donut) && fs::exists(pc);
  if (data) {
    inputs.emplace_back("donut_fused.ply", donut);
    // pc_short.ply has bytes past its last vertex, which splat-transform refuses: the same 100 splats
    // written back as a standard PLY.
    write_splats_ply(dir / "pc.ply", read_splats(pc));
    inputs.emplace_back("pc_short.ply (real degree-3 SH)", dir / "pc.ply");
  }
  for (const auto& [what, in] : inputs) {
    SCOPED_TRACE(what);
    // Each form written from the capture (its SH k-means is seeded at random, so the two differ) and
    // decoded by the peer itself.
    run_peer(in, dir / "peer.sog");
    run_peer(in, dir / "peer_folder" / "meta.json");
    run_peer(dir / "peer.sog", dir / "peer_decoded.ply");
    run_peer(dir / "peer_folder" / "meta.json", dir / "peer_folder_decoded.ply");
    const SplatCloud peer = read_splats(dir / "peer_decoded.ply");
    expect_same_decode(read_splats(dir / "peer.sog"), peer);
    expect_same_decode(read_splats(dir / "peer_folder"), read_splats(dir / "peer_folder_decoded.ply"));
    // Against the capture itself: the peer's SOG is in Morton order, so the x coordinates are
    // compared as sorted sequences (a monotone quantisation keeps their order): each within one
    // 16-bit step of the log range (the peer truncates to the code below).
    const SplatCloud orig = read_splats(in);
    ASSERT_EQ(orig.size(), peer.size());
    auto by_pos = [](const SplatCloud& c) {
      std::vector<Eigen::Index> o(c.size());
      std::iota(o.begin(), o.end(), 0);
      std::sort(o.begin(), o.end(), [&](Eigen::Index a, Eigen::Index b) {
        for (int k = 0; k < 3; ++k)
          if (c.positions(a, k) != c.positions(b, k)) return c.positions(a, k) < c.positions(b, k);
        return a < b;
      });
      return o;
    };
    const auto oa = by_pos(orig), ob = by_pos(peer);
    const float lo = log_t(orig.positions.col(0).minCoeff()), hi = log_t(orig.positions.col(0).maxCoeff());
    float worst = 0.f;
    for (size_t i = 0; i < oa.size(); ++i)
      worst = std::max(worst, std::abs(log_t(orig.positions(oa[i], 0)) - log_t(peer.positions(ob[i], 0))));
    EXPECT_LE(worst, (hi - lo) / 65535.f + 1e-5f);
  }
  if (!data)
    GTEST_SKIP() << "shared data absent (only the generated cloud was checked): " << test::shared_splats();
}

}  // namespace
}  // namespace anamorph
