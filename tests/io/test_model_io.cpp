// Model dispatch: splat files → Model::splats, mesh files → Model::meshes (a PLY by its header),
// saving by extension, and the errors for formats that do not fit the model.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "test_expect.h"

namespace fs = std::filesystem;
using namespace anamorph;
using anamorph::test::contains;
using anamorph::test::message_of;

namespace {

const fs::path kData = fs::path(ANAMORPH_SHARED_DATA);

class ModelIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("anamorph_model_io_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

Model demo_splats() { return make_demo_model(true, {.splat_count = 2000, .sh_degree = 3}); }
Model demo_mesh() { return make_demo_model(false, {.mesh_resolution = 12}); }

}  // namespace

TEST_F(ModelIo, SharedSplatFilesLoadAsSplats) {
  if (!fs::is_directory(kData / "splats")) GTEST_SKIP() << "shared test data absent: " << kData / "splats";
  for (const auto& [name, count] : {std::pair{"pc_short.ply", size_t{100}}, std::pair{"donut_fused.ply", size_t{45624}},
                                    std::pair{"guitar.compressed.ply", size_t{90854}},
                                    std::pair{"biker.spz", size_t{152746}}}) {
    const Model m = load_model(kData / "splats" / name);
    EXPECT_EQ(m.splats.size(), count) << name;
    EXPECT_FALSE(m.has_meshes()) << name;
    EXPECT_EQ(m.source_path, (kData / "splats" / name).string());
  }
}

TEST_F(ModelIo, SharedMeshFilesLoadAsMeshes) {
  if (!fs::is_directory(kData / "meshes")) GTEST_SKIP() << "shared test data absent: " << kData / "meshes";
  const Model spot = load_model(kData / "meshes" / "spot_triangulated.obj");
  ASSERT_EQ(spot.meshes.size(), 1u);
  EXPECT_EQ(spot.meshes[0].faces.rows(), 5856);
  EXPECT_FALSE(spot.has_splats());
  EXPECT_EQ(load_model(kData / "meshes" / "cow.off").meshes.at(0).faces.rows(), 5804);
}

TEST_F(ModelIo, PlyIsRoutedByItsHeader) {
  save_model(dir_ / "mesh.ply", demo_mesh());
  save_model(dir_ / "splats.ply", demo_splats());
  const Model mesh = load_model(dir_ / "mesh.ply");
  const Model splats = load_model(dir_ / "splats.ply");
  EXPECT_TRUE(mesh.has_meshes());
  EXPECT_FALSE(mesh.has_splats());
  EXPECT_TRUE(splats.has_splats());
  EXPECT_FALSE(splats.has_meshes());
  EXPECT_EQ(splats.splats.size(), 2000u);
  EXPECT_EQ(splats.splats.sh_degree, 3);
  // Content, not the name, decides when the extension says nothing.
  fs::copy_file(dir_ / "splats.ply", dir_ / "splats.data");
  EXPECT_EQ(load_model(dir_ / "splats.data").splats.size(), 2000u);
}

TEST_F(ModelIo, SaveAndLoadEveryWritableFormat) {
  const Model splats = demo_splats();
  for (const char* ext : {".ply", ".splat"}) {
    const fs::path p = dir_ / (std::string("s") + ext);
    save_model(p, splats);
    const Model back = load_model(p);
    ASSERT_EQ(back.splats.size(), splats.splats.size()) << ext;
    EXPECT_TRUE(back.splats.positions.isApprox(splats.splats.positions, 1e-6f)) << ext;
  }
  const Model mesh = demo_mesh();
  for (const char* ext : {".obj", ".ply", ".off", ".gltf", ".glb"}) {
    const fs::path p = dir_ / (std::string("m") + ext);
    save_model(p, mesh);
    const Model back = load_model(p);
    ASSERT_EQ(back.meshes.size(), 1u) << ext;
    EXPECT_EQ(back.meshes[0].faces.rows(), mesh.meshes[0].faces.rows()) << ext;
    const Bounds a = mesh.bounds(), b = back.bounds();
    EXPECT_TRUE(a.min.isApprox(b.min, 1e-5f) && a.max.isApprox(b.max, 1e-5f)) << ext;
  }
}

TEST_F(ModelIo, MismatchesAreInputErrors) {
  const Model splats = demo_splats(), mesh = demo_mesh();
  for (const char* ext : {".obj", ".off", ".gltf", ".glb"}) {
    const std::string msg = message_of<InputError>([&] { save_model(dir_ / (std::string("x") + ext), splats); });
    EXPECT_TRUE(contains(msg, "splats") && contains(msg, ".ply")) << ext << ": " << msg;
  }
  EXPECT_TRUE(contains(message_of<InputError>([&] { save_model(dir_ / "x.splat", mesh); }), "mesh"));
  Model both = splats;
  both.meshes = mesh.meshes;
  EXPECT_TRUE(contains(message_of<InputError>([&] { save_model(dir_ / "x.ply", both); }), "both"));
  EXPECT_TRUE(contains(message_of<InputError>([&] { save_model(dir_ / "x.ply", Model{}); }), "empty"));
  EXPECT_TRUE(fs::is_empty(dir_)) << "nothing written";
}

TEST_F(ModelIo, UnknownFormatsAndMissingFiles) {
  const std::string save_msg = message_of<FormatError>([&] { save_model(dir_ / "x.fbx", demo_mesh()); });
  EXPECT_TRUE(contains(save_msg, ".fbx") && contains(save_msg, ".glb")) << save_msg;
  EXPECT_TRUE(contains(message_of<FormatError>([&] { save_model(dir_ / "x.spz", demo_splats()); }), "read-only"));
  std::ofstream(dir_ / "notes.txt") << "hello, not a model\n";
  const std::string load_msg = message_of<FormatError>([&] { load_model(dir_ / "notes.txt"); });
  EXPECT_TRUE(contains(load_msg, "notes.txt") && contains(load_msg, ".splat") && contains(load_msg, ".obj"))
      << load_msg;
  EXPECT_TRUE(contains(message_of<IoError>([&] { load_model(dir_ / "absent.ply"); }), "absent.ply"));
  // A vertex-only PLY that is not a splat file: a mesh without triangles.
  std::ofstream(dir_ / "points.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                        "property float y\nproperty float z\nend_header\n0 0 0\n";
  EXPECT_TRUE(contains(message_of<FormatError>([&] { load_model(dir_ / "points.ply"); }), "no triangles"));
}
