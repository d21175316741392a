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
#include "anamorph/io/splat_io.h"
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
    dir_ =
        fs::temp_directory_path() /
        ("anamorph_model_io_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
         "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// Bytes this process has read through read(2) so far (-1 where /proc/self/io is unavailable).
long long bytes_read_so_far() {
  std::ifstream in("/proc/self/io");
  std::string key;
  long long value = -1;
  while (in >> key >> value)
    if (key == "rchar:") return value;
  return -1;
}

// Inserts `bytes` of comment lines after the format line of a PLY file.
void pad_header(const fs::path& p, size_t bytes) {
  std::ifstream in(p, std::ios::binary);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  std::string pad;
  while (pad.size() < bytes) pad += "comment " + std::string(90, 'p') + "\n";
  s.insert(s.find('\n', s.find("format")) + 1, pad);
  std::ofstream(p, std::ios::binary | std::ios::trunc) << s;
}

Model demo_splats() { return make_demo_model(true, {.splat_count = 2000, .sh_degree = 3}); }
Model demo_mesh() { return make_demo_model(false, {.mesh_resolution = 12}); }

}  // namespace

TEST_F(ModelIo, SharedSplatFilesLoadAsSplats) {
  if (!fs::is_directory(kData / "splats")) GTEST_SKIP() << "shared test data absent: " << kData / "splats";
  for (const auto& [name, count] :
       {std::pair{"pc_short.ply", size_t{100}}, std::pair{"donut_fused.ply", size_t{45624}},
        std::pair{"guitar.compressed.ply", size_t{90854}}, std::pair{"biker.spz", size_t{152746}}}) {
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
  for (const char* ext : {".ply", ".splat", ".spz"}) {
    const fs::path p = dir_ / (std::string("s") + ext);
    save_model(p, splats);
    const Model back = load_model(p);
    ASSERT_EQ(back.splats.size(), splats.splats.size()) << ext;
    // .spz: 24-bit fixed point with 12 fractional bits, so within half of 2^-12.
    const float tolerance = std::string(ext) == ".spz" ? 0.5f / 4096.f + 1e-6f : 1e-6f;
    EXPECT_LE((back.splats.positions - splats.splats.positions).cwiseAbs().maxCoeff(), tolerance) << ext;
  }
  EXPECT_EQ(load_model(dir_ / "s.spz").splats.sh_degree, 3);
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
  // (.gltf / .glb hold splats too: KHR_gaussian_splatting, tests/io/test_splat_gltf.cpp.)
  for (const char* ext : {".obj", ".off"}) {
    const std::string msg =
        message_of<InputError>([&] { save_model(dir_ / (std::string("x") + ext), splats); });
    EXPECT_TRUE(contains(msg, "splats") && contains(msg, ".ply")) << ext << ": " << msg;
  }
  EXPECT_TRUE(contains(message_of<InputError>([&] { save_model(dir_ / "x.splat", mesh); }), "mesh"));
  EXPECT_TRUE(contains(message_of<InputError>([&] { save_model(dir_ / "x.spz", mesh); }), "mesh"));
  Model both = splats;
  both.meshes = mesh.meshes;
  EXPECT_TRUE(contains(message_of<InputError>([&] { save_model(dir_ / "x.ply", both); }), "both"));
  EXPECT_TRUE(contains(message_of<InputError>([&] { save_model(dir_ / "x.ply", Model{}); }), "empty"));
  EXPECT_TRUE(fs::is_empty(dir_)) << "nothing written";
}

TEST_F(ModelIo, UnknownFormatsAndMissingFiles) {
  const std::string save_msg = message_of<FormatError>([&] { save_model(dir_ / "x.fbx", demo_mesh()); });
  EXPECT_TRUE(contains(save_msg, ".fbx") && contains(save_msg, ".glb") && contains(save_msg, ".spz"))
      << save_msg;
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

// load_model used to detect the format three times (the header read and parsed each time) and
// `anamorph info` loaded twice. The file is now probed once and the reader continues from the probe:
// what a load reads is the file's size (plus what the probe read ahead), and the format and the
// reader's warnings come back from that one read. Headers are padded to 300 KB so that any second
// header read would show.
TEST_F(ModelIo, ALoadReadsTheFileOnceAndReportsItsFormat) {
  if (bytes_read_so_far() < 0) GTEST_SKIP() << "optional: /proc/self/io unavailable";
  const Model splats = demo_splats(), mesh = demo_mesh();
  write_splats_ply(dir_ / "le.ply", splats.splats);
  write_splats_ply(dir_ / "ascii.ply", splats.splats, {.encoding = PlyEncoding::kAscii});
  save_model(dir_ / "mesh.ply", mesh);
  for (const char* name : {"le.ply", "ascii.ply", "mesh.ply"}) pad_header(dir_ / name, 300000);
  std::ofstream(dir_ / "le.ply", std::ios::binary | std::ios::app) << "trailing";
  save_model(dir_ / "s.splat", splats);
  struct Case {
    const char* name;
    bool splats;
    const char* format;
  };
  for (const Case& c : {Case{"le.ply", true, "ply"}, Case{"ascii.ply", true, "ply"},
                        Case{"mesh.ply", false, "ply"}, Case{"s.splat", true, "splat"}}) {
    const auto size = static_cast<long long>(fs::file_size(dir_ / c.name));
    ModelReadInfo info;
    const long long before = bytes_read_so_far();
    const Model m = load_model(dir_ / c.name, &info);
    const long long read = bytes_read_so_far() - before;
    EXPECT_GE(read, size) << c.name;
    EXPECT_LE(read, size + 64 * 1024)
        << c.name << ": read " << read << " bytes of a " << size << "-byte file";
    EXPECT_EQ(info.splats, c.splats) << c.name;
    EXPECT_EQ(c.splats ? std::string(splat_format_name(info.splat_format)) : info.mesh_format, c.format)
        << c.name;
    EXPECT_EQ(m.has_splats(), c.splats) << c.name;
  }
  ModelReadInfo info;
  load_model(dir_ / "le.ply", &info);
  ASSERT_EQ(info.warnings.size(), 1u);
  EXPECT_TRUE(contains(info.warnings[0], "8 trailing bytes")) << info.warnings[0];
}

// A header that is neither a splat nor a mesh header names the line at fault; a damaged splat
// header (Gaussian properties, but x renamed) gets the splat reader's message.
TEST_F(ModelIo, PlyThatIsNeitherSplatsNorMeshNamesTheLine) {
  std::ofstream(dir_ / "odd.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                     "property float y\nproperty float z\nelement face 1\n"
                                     "property list uchar int corners\nend_header\n0 0 0\n0\n";
  std::string m = message_of<FormatError>([&] { load_model(dir_ / "odd.ply"); });
  EXPECT_TRUE(contains(m, "neither") && contains(m, "header line 7: 'element face 1'")) << m;
  std::ofstream(dir_ / "nov.ply")
      << "ply\nformat ascii 1.0\nelement point 1\nproperty float x\nend_header\n0\n";
  m = message_of<FormatError>([&] { load_model(dir_ / "nov.ply"); });
  EXPECT_TRUE(contains(m, "no 'vertex' element") && contains(m, "header line 3")) << m;
  std::ofstream(dir_ / "splat.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float q\n"
                                       "property float y\nproperty float z\nproperty float opacity\n"
                                       "property float scale_0\nend_header\n0 0 0 0 0\n";
  m = message_of<FormatError>([&] { load_model(dir_ / "splat.ply"); });
  EXPECT_TRUE(contains(m, "position properties (x)")) << m;
}
