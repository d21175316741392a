// `edit --add-layer --region/--pick` and `rig --region/--pick` end to end: a region edit moves the
// subject at the key view, leaves every splat outside the region bit-identical, and vanishes at a far
// view; floaters are reported; bad regions are clear errors naming the file and the problem, with the
// project left as it was.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "anamorph/io/image_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/region.h"
#include "anamorph/rig/rig_io.h"
#include "cli_run.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

using cli_test::run;
using cli_test::RunResult;

class CliRegion : public cli_test::CliTest {
 protected:
  void write(const std::string& name, const std::string& text) const { std::ofstream(path(name)) << text; }
};

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// An outdoor-like scene made from a real capture (the shared data has clean cut-outs only): the donut
// capture as the subject, on a generated ground disc of splats 4× its size, with faint floaters above.
SplatCloud compose_scene(const SplatCloud& subject) {
  const Eigen::Vector3f lo = subject.positions.colwise().minCoeff(),
                        hi = subject.positions.colwise().maxCoeff();
  const Eigen::Vector3f c = 0.5f * (lo + hi);
  const float r = 0.5f * (hi - lo).norm();
  const size_t ns = subject.size(), ng = 20000, nf = 400;
  SplatCloud out;
  out.resize(ns + ng + nf, 0);
  for (size_t i = 0; i < ns; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    out.positions.row(k) = subject.positions.row(k);
    out.log_scales.row(k) = subject.log_scales.row(k);
    out.rotations.row(k) = subject.rotations.row(k);
    out.opacity_logits[k] = subject.opacity_logits[k];
    out.sh_dc.row(k) = subject.sh_dc.row(k);
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (size_t i = ns; i < ns + ng + nf; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const bool ground = i < ns + ng;
    Eigen::Vector3f p;
    if (ground) {  // a disc of radius 4r just below the subject
      do p = Eigen::Vector3f(u(rng), 0.f, u(rng));
      while (p.squaredNorm() > 1.f);
      p = Eigen::Vector3f(c.x() + 4 * r * p.x(), lo.y() - 0.02f * r, c.z() + 4 * r * p.z());
    } else {  // floaters: faint splats in a slab above
      p = Eigen::Vector3f(c.x() + 3 * r * u(rng), hi.y() + r * (1.2f + 0.8f * u(rng)),
                          c.z() + 3 * r * u(rng));
    }
    out.positions.row(k) = p.transpose();
    out.log_scales.row(k) << std::log(0.02f * r), std::log(ground ? 0.003f * r : 0.02f * r),
        std::log(0.02f * r);
    out.rotations.row(k) << 1.f, 0.f, 0.f, 0.f;
    out.opacity_logits[k] = ground ? 3.f : std::log(0.05f / 0.95f);
    out.sh_dc.row(k) << (ground ? -0.6f : 0.8f), (ground ? -0.3f : 0.8f), -0.8f;
  }
  return out;
}

struct LayerSide {
  size_t outside = 0, inside_moved = 0;
};

// Splats of `before` whose centre projects outside the region (by a margin) must equal `after` bit for
// bit; counts those inside that moved.
LayerSide compare(const SplatCloud& before, const SplatCloud& after, const Rig& rig) {
  LayerSide s;
  const Camera cam = make_orbit_camera(rig.view, rig.camera);
  EXPECT_EQ(before.size(), after.size());
  for (size_t i = 0; i < before.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const Eigen::Vector3d p = before.positions.row(k).cast<double>().transpose();
    const Eigen::Vector2d q = cam.project(p);
    const bool same = (before.positions.row(k).array() == after.positions.row(k).array()).all();
    if (!region_contains(rig.silhouette.region, q) &&
        region_border_distance(rig.silhouette.region, q) > 1e-3) {
      ++s.outside;
      EXPECT_TRUE(same) << "splat " << i << " at pixel " << q.transpose()
                        << " is outside the region but moved";
      if (!same) break;
    } else if (!same) {
      ++s.inside_moved;
    }
  }
  return s;
}

}  // namespace

TEST_F(CliRegion, LassoedSubjectOfARealCaptureMovesAndNothingElseDoes) {
  const fs::path data = fs::path(ANAMORPH_SHARED_DATA) / "splats" / "donut_fused.ply";
  if (!fs::exists(data)) GTEST_SKIP() << "no shared test data at " << data;
  const SplatCloud subject = read_splats(data);
  const size_t ns = subject.size();
  const SplatCloud scene = compose_scene(subject);
  write_splats_ply(path("scene.ply"), scene);
  // The layer's camera, to draw the lasso around the subject: a plain rig at the same view and size.
  const std::string view = "20,25", size = "240x240";
  RunResult r =
      run("rig " + path("scene.ply") + " --view " + view + " --size " + size + " -o " + path("plain.json"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  // The 400 floaters (and the capture's own faint splats) are left out of the silhouette.
  const size_t at_report = r.out.find(" splats below opacity 0.1 left out");
  ASSERT_NE(at_report, std::string::npos) << r.out;
  EXPECT_GE(std::stoul(r.out.substr(r.out.rfind(' ', at_report - 1) + 1)), 400u) << r.out;
  const Rig plain = load_rig(path("plain.json"));
  const Camera cam = make_orbit_camera(plain.view, plain.camera);
  // The lasso: the subject's box in the view plus 6 px; the depth range: its camera depths.
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  double znear = 1e9, zfar = -1e9;
  std::vector<int> hist(240 * 240, 0);
  for (size_t i = 0; i < ns; ++i) {
    const Eigen::Vector3d p = scene.positions.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
    const Eigen::Vector2d q = cam.project(p);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
    znear = std::min(znear, cam.to_camera(p).z());
    zfar = std::max(zfar, cam.to_camera(p).z());
    const int x = static_cast<int>(q.x()), y = static_cast<int>(q.y());
    if (x >= 0 && y >= 0 && x < 240 && y < 240) ++hist[static_cast<size_t>(y) * 240 + static_cast<size_t>(x)];
  }
  lo = (lo.array() - 6.0).max(0.0);
  hi = (hi.array() + 6.0).min(240.0);
  ASSERT_LT(hi.x() - lo.x(), 200.0) << "the subject is framed small (the ground disc is 4x its size)";
  char buf[256];
  std::snprintf(buf, sizeof buf, R"({"polygon": [[%.1f, %.1f], [%.1f, %.1f], [%.1f, %.1f], [%.1f, %.1f]]})",
                lo.x(), lo.y(), hi.x(), lo.y(), hi.x(), hi.y(), lo.x(), hi.y());
  write("lasso.json", buf);
  const double falloff = 0.02 * (zfar - znear);
  std::snprintf(buf, sizeof buf, "%.6f,%.6f", znear - falloff, zfar + falloff);
  const std::string range = buf;
  // The handle where the subject's splats are densest (the donut's centre may be its hole).
  const size_t best = static_cast<size_t>(std::max_element(hist.begin(), hist.end()) - hist.begin());
  const std::string at = std::to_string(best % 240) + ".5, " + std::to_string(best / 240) + ".5";

  // `rig --region`: the rig covers the subject, not the ground disc around it.
  r = run("rig " + path("scene.ply") + " --view " + view + " --size " + size + " --region " +
          path("lasso.json") + " --depth-range " + range + " -o " + path("cut.json"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_LT(load_rig(path("cut.json")).mesh.vertices.rows(), plain.mesh.vertices.rows() / 2);

  // The edit: the lassoed subject, in its depth range, moved 12 px right at the key view.
  const std::string proj = path("s.anamorph.json");
  ASSERT_EQ(run("new " + path("scene.ply") + " -o " + proj).code, 0);
  ASSERT_EQ(run("bake " + proj + " --view " + view + " -o " + path("before.ply")).code, 0);
  write("h.json", R"({"handles": [{"at": [)" + at + R"(], "translate": [12, 0]}]})");
  r = run("edit " + proj + " --add-layer --view " + view + " --size " + size + " --width 20,20 --region " +
          path("lasso.json") + " --depth-range " + range + " --depth-falloff " + std::to_string(falloff) +
          " --handles " + path("h.json") + " --preview " + path("edit.png"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("region: polygon"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(path("edit.png")));
  const Project p = load_project(proj);
  ASSERT_EQ(p.layers.size(), 1u);
  const Rig& rig = p.layers[0].rig;
  ASSERT_EQ(rig.silhouette.region.kind, "polygon");

  const SplatCloud before = read_splats(path("before.ply"));
  ASSERT_EQ(run("bake " + proj + " --view " + view + " -o " + path("key.ply")).code, 0);
  const SplatCloud key = read_splats(path("key.ply"));
  const LayerSide side = compare(before, key, rig);
  EXPECT_GT(side.outside, 10000u);       // most of the ground, and the floaters
  EXPECT_GT(side.inside_moved, ns / 2);  // the subject moves at its key view
  // In the region but beyond the depth range (ground behind the subject): bit-identical too.
  size_t behind = 0;
  for (size_t i = ns; i < scene.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const Eigen::Vector3d c = before.positions.row(k).cast<double>().transpose();
    if (cam.to_camera(c).z() <= zfar + 2 * falloff + 1e-6 &&
        cam.to_camera(c).z() >= znear - 2 * falloff - 1e-6)
      continue;
    ++behind;
    ASSERT_TRUE((before.positions.row(k).array() == key.positions.row(k).array()).all()) << "splat " << i;
  }
  EXPECT_GT(behind, 1000u);
  // At a far view the edit has vanished: everything is bit-identical.
  ASSERT_EQ(run("bake " + proj + " --view 200,25 -o " + path("far.ply")).code, 0);
  EXPECT_EQ(read_splats(path("far.ply")).positions, before.positions);
  // The README's pictures are rendered from these files: ANAMORPH_REGION_FIGURES=DIR keeps them.
  if (const char* keep = std::getenv("ANAMORPH_REGION_FIGURES")) {
    fs::create_directories(keep);
    for (const char* f : {"scene.ply", "lasso.json", "h.json", "s.anamorph.json", "edit.png"})
      fs::copy_file(path(f), fs::path(keep) / f, fs::copy_options::overwrite_existing);
    std::ofstream(fs::path(keep) / "args.txt")
        << "view " << view << "\nsize " << size << "\nrange " << range << "\nfalloff " << falloff << "\n";
  }
}

TEST_F(CliRegion, BadRegionsAreClearErrorsAndLeaveTheProject) {
  const std::string proj = path("d.anamorph.json");
  ASSERT_EQ(run("new demo -o " + proj).code, 0);
  const std::string original = slurp(proj);
  write("h.json", R"({"handles": [{"at": [100, 100], "translate": [5, 0]}]})");
  const std::string add =
      "edit " + proj + " --add-layer --view 0,0 --size 200x200 --handles " + path("h.json");
  auto expect_error = [&](const std::string& extra, const std::string& file, const std::string& problem) {
    const RunResult r = run(add + " " + extra);
    if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
    EXPECT_NE(r.code, 0) << extra;
    EXPECT_NE(r.out.find(file), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(problem), std::string::npos) << r.out;
    EXPECT_EQ(slurp(proj), original) << "the project changed after a failed edit";
  };
  write("bow.json", R"({"polygon": [[20, 20], [180, 180], [180, 20], [20, 180]]})");
  expect_error("--region " + path("bow.json"), "bow.json", "intersects itself");
  write("out.json", R"({"polygon": [[20, 20], [260, 20], [100, 150]]})");
  expect_error("--region " + path("out.json"), "out.json", "outside the 200x200 image");
  write("empty.json", R"({"polygon": []})");
  expect_error("--region " + path("empty.json"), "empty.json", "empty region");
  write("line.json", R"({"polygon": [[10, 10], [50, 50], [90, 90]]})");
  expect_error("--region " + path("line.json"), "line.json", "empty region");
  write("corner.json", R"({"polygon": [[0, 0], [15, 0], [15, 15], [0, 15]]})");
  expect_error("--region " + path("corner.json"), "corner.json", "contains no part of the silhouette");
  write("broken.json", R"({"polygon": [[0, 0], [15, 0])");
  expect_error("--region " + path("broken.json"), "broken.json", "malformed JSON");
  write_image(path("small.png"), Image(50, 40, 1, 255));
  expect_error("--region " + path("small.png"), "small.png", "is 50x40 but the layer's view is 200x200");
  write_image(path("black.png"), Image(200, 200, 1, 0));
  expect_error("--region " + path("black.png"), "black.png", "empty region");
  expect_error("--region " + path("missing.png"), "missing.png", "");
  expect_error("--pick 2,2", "--pick 2,2", "on the background");
  expect_error("--pick 300,20", "--pick 300,20", "outside the 200x200 image");
  expect_error("--pick 100,100 --region " + path("bow.json"), "--region and --pick", "one of them");
}

TEST_F(CliRegion, LassoRegionOnTheDemoIsStoredAndPreviewed) {
  const std::string proj = path("d.anamorph.json");
  ASSERT_EQ(run("new demo -o " + proj).code, 0);
  write("h.json", R"({"handles": [{"at": [100, 90], "translate": [6, -4]}]})");
  write("lasso.json", R"({"polygon": [[40, 30], [160, 30], [160, 120], [40, 120]]})");
  const RunResult r =
      run("edit " + proj + " --add-layer --view 0,0 --size 200x200 --region " + path("lasso.json") +
          " --handles " + path("h.json") + " --preview " + path("p.png"));
  if (no_gl(r)) GTEST_SKIP() << "no headless GL here: " << r.out;
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("region: polygon, 1 outline(s)"), std::string::npos) << r.out;
  const Project p = load_project(proj);
  const SilhouetteRegion& reg = p.layers[0].rig.silhouette.region;
  ASSERT_EQ(reg.kind, "polygon");
  ASSERT_EQ(reg.outlines.size(), 1u);
  EXPECT_EQ(reg.outlines[0].points(1, 0), 160.0);
  // The preview draws the region's border (orange) over the render.
  const Image png = read_image(path("p.png"), true);
  const uint8_t* px = png.pixel(100, 120);  // on the bottom edge (pixel centres at +0.5: row 119/120)
  const uint8_t* py = png.pixel(100, 119);
  EXPECT_TRUE((px[0] > 200 && px[1] > 90 && px[1] < 190 && px[2] < 80) ||
              (py[0] > 200 && py[1] > 90 && py[1] < 190 && py[2] < 80));
  // Nothing below the lasso moves: the bunny's lower half at this view bakes bit-identical.
  ASSERT_EQ(run("bake " + proj + " --view 0,0 -o " + path("k.ply")).code, 0);
  ASSERT_EQ(run("new demo -o " + path("e.anamorph.json")).code, 0);
  ASSERT_EQ(run("bake " + path("e.anamorph.json") + " --view 0,0 -o " + path("b.ply")).code, 0);
  const LayerSide s = compare(read_splats(path("b.ply")), read_splats(path("k.ply")), p.layers[0].rig);
  EXPECT_GT(s.outside, 100u);
  EXPECT_GT(s.inside_moved, 100u);
  // And `rig --region` makes the same cut.
  const RunResult rr =
      run("rig demo --view 0,0 --size 200x200 --region " + path("lasso.json") + " -o " + path("r.json"));
  ASSERT_EQ(rr.code, 0) << rr.out;
  EXPECT_EQ(load_rig(path("r.json")).silhouette.region.outlines[0].points, reg.outlines[0].points);
  // `rig --pick` on the bunny (one part): the region is the bunny and a band around it.
  const RunResult rp = run("rig demo --view 0,0 --size 200x200 --pick 100,100 -o " + path("k.json") +
                           " --preview " + path("k.png"));
  ASSERT_EQ(rp.code, 0) << rp.out;
  EXPECT_NE(rp.out.find("region: the part at 100,100"), std::string::npos) << rp.out;
  const Rig pr = load_rig(path("k.json"));
  EXPECT_EQ(pr.silhouette.region.kind, "pick");
  EXPECT_EQ(pr.silhouette.region.pick, Eigen::Vector2d(100, 100));
  EXPECT_TRUE(region_contains(pr.silhouette.region, {100, 100}));
  EXPECT_FALSE(region_contains(pr.silhouette.region, {2, 2}));
}
