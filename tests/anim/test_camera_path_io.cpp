// The camera path readers and writers: a known orbit camera written in each format reads back as the
// same Camera as make_orbit_camera (1e-9), each format's timing and interpolation, the up axis, and a
// one-line error naming the file and the frame or key for every kind of bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "anamorph/anim/camera_path_io.h"
#include "anamorph/core/error.h"

using namespace anamorph;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

class CameraPathIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("anamorph_anim_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = (dir_ / name).string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  // The message of the error reading `file` throws (an anamorph::Error), "" if none.
  static std::string error_of(const std::string& file, const CameraPathReadOptions& o = {}) {
    try {
      read_camera_path(file, o);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

const OrbitView kView{0.4, 0.25};

OrbitParams params() {
  OrbitParams p;
  p.target = {0.1, 0.2, -0.3};
  p.radius = 2.5;
  p.fov_y = deg_to_rad(40.0);
  p.width = 160;
  p.height = 120;
  return p;
}

void expect_same_camera(const Camera& a, const Camera& b, double tol) {
  EXPECT_LE((a.R - b.R).cwiseAbs().maxCoeff(), tol) << a.R << "\n---\n" << b.R;
  EXPECT_LE((a.t - b.t).cwiseAbs().maxCoeff(), tol);
  EXPECT_NEAR(a.fy, b.fy, tol * b.fy);
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
}

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// The camera → world matrix of an OpenCV camera in OpenGL camera axes (x right, y up, −z forward).
Eigen::Matrix4d c2w_gl(const Camera& cam) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = cam.R.transpose() * Eigen::Vector3d(1, -1, -1).asDiagonal();
  m.topRightCorner<3, 1>() = cam.eye();
  return m;
}

json row_major(const Eigen::Matrix4d& m) {
  json a = json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) a.push_back(m(r, c));
  return a;
}

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (uint8_t(bytes[i]) << 16) | (uint8_t(bytes[i + 1]) << 8) | uint8_t(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(k[(v >> s) & 63]);
  }
  if (i + 1 == bytes.size()) {
    const uint32_t v = uint8_t(bytes[i]) << 16;
    out += {k[(v >> 18) & 63], k[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const uint32_t v = (uint8_t(bytes[i]) << 16) | (uint8_t(bytes[i + 1]) << 8);
    out += {k[(v >> 18) & 63], k[(v >> 12) & 63], k[(v >> 6) & 63], '='};
  }
  return out;
}

std::string floats(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4);
}

// The rotation of an OpenCV camera as a glTF node's (x, y, z, w) quaternion (local −Z forward, +Y up).
Eigen::Quaterniond gltf_rotation(const Camera& cam) {
  return Eigen::Quaterniond(Eigen::Matrix3d(cam.R.transpose() * Eigen::Vector3d(1, -1, -1).asDiagonal()));
}

}  // namespace

TEST_F(CameraPathIo, OurViewKeyIsTheOrbitCameraBitForBit) {
  const OrbitParams p = params();
  json keys = json::array();
  keys.push_back({{"t", 0},
                  {"view", {rad_to_deg(kView.azimuth), rad_to_deg(kView.polar)}},
                  {"radius", p.radius},
                  {"target", vec(p.target)},
                  {"fov", 40.0}});
  const std::string file = write("ours.json", json({{"fps", 25}, {"keys", keys}}).dump());
  EXPECT_EQ(detect_camera_path_format(file), CameraPathFormat::kAnamorph);
  const CameraPath path = read_camera_path(file);
  ASSERT_EQ(path.keys.size(), 1u);
  EXPECT_EQ(path.frame_count(), 1);  // one key: a still
  const OrbitView v{wrap_angle(deg_to_rad(rad_to_deg(kView.azimuth))), deg_to_rad(rad_to_deg(kView.polar))};
  OrbitParams q = p;
  q.fov_y = deg_to_rad(40.0);
  const Camera want = make_orbit_camera(v, q);
  const Camera got = camera_at(path.pose_at(0), p.width, p.height);
  EXPECT_EQ(got.R, want.R);
  EXPECT_EQ(got.t, want.t);
  EXPECT_EQ(got.fy, want.fy);
  ASSERT_TRUE(path.keys[0].pose.orbit_view);
  EXPECT_EQ(path.keys[0].pose.orbit_view->azimuth, v.azimuth);
  // Without a target and radius: the defaults (the model's framing), else an error naming the key.
  const std::string bare = write("bare.json", R"({"keys": [{"t": 0, "view": [10, 5]}]})");
  EXPECT_NE(error_of(bare).find("key 0: a view key needs a \"target\""), std::string::npos) << error_of(bare);
  const CameraPath framed = read_camera_path(bare, {.default_target = p.target, .default_radius = 3.0});
  EXPECT_EQ(*framed.keys[0].pose.target, p.target);
  EXPECT_NEAR((framed.keys[0].pose.eye - p.target).norm(), 3.0, 1e-12);
}

TEST_F(CameraPathIo, OurLookAtKeysAndSmoothInterpolation) {
  const OrbitParams p = params();
  const Camera want = make_orbit_camera(kView, p);
  json keys = json::array();
  keys.push_back({{"t", 0}, {"position", vec(want.eye())}, {"target", vec(p.target)}, {"fov", 40.0}});
  keys.push_back(
      {{"t", 1.5}, {"position", {0, 1, 4}}, {"target", {0, 0, 0}}, {"up", {0, 1, 0}}, {"fov", 60.0}});
  keys.push_back({{"t", 2.0}, {"view", {90, 0}}, {"radius", 3}, {"target", {0, 0, 0}}});
  const std::string file =
      write("keys.json", json({{"fps", 10}, {"size", {320, 240}}, {"keys", keys}}).dump());
  const CameraPath path = read_camera_path(file);
  EXPECT_EQ(path.interpolation, PathInterpolation::kSmooth);
  EXPECT_EQ(path.frame_count(), 21);
  EXPECT_EQ(*path.render_width, 320);
  EXPECT_EQ(*path.render_height, 240);
  expect_same_camera(camera_at(path.pose_at(0), p.width, p.height), want, 1e-9);
  EXPECT_NEAR(path.pose_at(0.75).fov_y, deg_to_rad(50.0), 1e-12);  // fov linear
  // Round trip through our writer (look-at keys), still the same cameras.
  write_camera_path(dir_ / "out.json", path);
  const CameraPath again = read_camera_path(dir_ / "out.json");
  ASSERT_EQ(again.keys.size(), 3u);
  for (double t : {0.0, 0.3, 1.5, 1.8, 2.0})
    expect_same_camera(camera_at(again.pose_at(t), 64, 48), camera_at(path.pose_at(t), 64, 48), 1e-9);
}

TEST_F(CameraPathIo, UpAxisTurnsThePath) {
  const std::string file = write(
      "z.json", R"({"keys": [{"t": 0, "position": [0, -3, 1], "target": [0, 0, 1], "up": [0, 0, 1]}]})");
  const CameraPath yup = read_camera_path(file, {.up = UpAxis::kPlusZ});
  const Eigen::Matrix3d m = up_axis_rotation(UpAxis::kPlusZ).cast<double>();
  EXPECT_LT((yup.keys[0].pose.eye - m * Eigen::Vector3d(0, -3, 1)).norm(), 1e-12);
  // Z-up "up" is Y-up's up: the camera is level.
  EXPECT_LT((yup.keys[0].pose.rotation.row(1).transpose() - Eigen::Vector3d(0, -1, 0)).norm(), 1e-9);
  // Written back in the file's frame.
  write_camera_path(dir_ / "back.json", yup, UpAxis::kPlusZ);
  const json j = json::parse(std::ifstream(dir_ / "back.json"));
  EXPECT_NEAR(j["keys"][0]["position"][1].get<double>(), -3.0, 1e-12);
}

TEST_F(CameraPathIo, NerfstudioCameraPath) {
  const OrbitParams p = params();
  const Camera a = make_orbit_camera(kView, p), b = make_orbit_camera({1.2, -0.3}, p);
  json frames = json::array();
  frames.push_back({{"camera_to_world", row_major(c2w_gl(a))}, {"fov", 40.0}, {"aspect", 4.0 / 3}});
  frames.push_back({{"camera_to_world", row_major(c2w_gl(b))}, {"fov", 40.0}, {"aspect", 4.0 / 3}});
  frames.push_back({{"camera_to_world", row_major(c2w_gl(a))}, {"fov", 40.0}, {"aspect", 4.0 / 3}});
  const json doc = {{"camera_type", "perspective"},
                    {"render_width", 160},
                    {"render_height", 120},
                    {"fps", 30},
                    {"seconds", 0.1},
                    {"keyframes", json::array({{{"matrix", "ignored"}}})},
                    {"camera_path", frames}};
  const std::string file = write("camera_path.json", doc.dump());
  EXPECT_EQ(detect_camera_path_format(file), CameraPathFormat::kNerfstudio);
  const CameraPath path = read_camera_path(file);
  EXPECT_EQ(path.frame_count(), 3);
  EXPECT_EQ(path.fps, 30);
  EXPECT_EQ(*path.render_width, 160);
  EXPECT_EQ(*path.render_height, 120);
  expect_same_camera(camera_at(path.pose_at(path.frame_time(0)), 160, 120), a, 1e-9);
  expect_same_camera(camera_at(path.pose_at(path.frame_time(1)), 160, 120), b, 1e-9);
  // Our nerfstudio writer reads back as the same cameras.
  write_nerfstudio_camera_path(dir_ / "ns.json", path, 160, 120);
  const CameraPath again = read_camera_path(dir_ / "ns.json");
  ASSERT_EQ(again.frame_count(), 3);
  for (int i = 0; i < 3; ++i)
    expect_same_camera(camera_at(again.pose_at(again.frame_time(i)), 160, 120),
                       camera_at(path.pose_at(path.frame_time(i)), 160, 120), 1e-12);
}

TEST_F(CameraPathIo, NerfstudioBadFramesNameTheFrame) {
  const Camera a = make_orbit_camera(kView, params());
  Eigen::Matrix4d scaled = c2w_gl(a);
  scaled.topLeftCorner<3, 3>() *= 2.0;
  Eigen::Matrix4d mirrored = c2w_gl(a);
  mirrored.col(0) *= -1;
  auto doc = [&](const Eigen::Matrix4d& bad, double fov) {
    json frames = json::array();
    frames.push_back({{"camera_to_world", row_major(c2w_gl(a))}, {"fov", 40.0}});
    frames.push_back({{"camera_to_world", row_major(bad)}, {"fov", fov}});
    return json({{"camera_path", frames}}).dump();
  };
  const std::string s = write("scaled.json", doc(scaled, 40));
  EXPECT_NE(error_of(s).find("'" + s + "': frame 1: camera_to_world is not a rigid transform"),
            std::string::npos)
      << error_of(s);
  const std::string m = write("mirrored.json", doc(mirrored, 40));
  EXPECT_NE(error_of(m).find("frame 1: camera_to_world is not a rigid"), std::string::npos) << error_of(m);
  const std::string f = write("fov.json", doc(c2w_gl(a), 180));
  EXPECT_NE(error_of(f).find("frame 1: field of view must lie in (0, 180)"), std::string::npos)
      << error_of(f);
  const std::string none = write("none.json", R"({"camera_path": []})");
  EXPECT_NE(error_of(none).find("'" + none + "': camera_path: no frames"), std::string::npos)
      << error_of(none);
  const std::string fish = write("fish.json", R"({"camera_type": "fisheye", "camera_path": [{}]})");
  EXPECT_NE(error_of(fish).find("camera_type"), std::string::npos) << error_of(fish);
}

TEST_F(CameraPathIo, SuperSplatSettingsAnimTrack) {
  const OrbitParams p = params();
  const Camera a = make_orbit_camera(kView, p);
  json track = {{"name", "cameraAnim"},
                {"duration", 2},
                {"frameRate", 30},
                {"target", "camera"},
                {"loopMode", "repeat"},
                {"interpolation", "step"},
                {"smoothness", 1},
                {"keyframes",
                 {{"times", {0, 30, 45}},
                  {"values",
                   {{"position", {a.eye().x(), a.eye().y(), a.eye().z(), 0, 1, 4, 2, 1, 3}},
                    {"target", {p.target.x(), p.target.y(), p.target.z(), 0, 0, 0, 0, 0, 0}},
                    {"fov", {40, 50, 60}}}}}}};
  const json doc = {
      {"version", 2}, {"camera", {{"fov", 50}, {"animTrack", "cameraAnim"}}}, {"animTracks", {track}}};
  const std::string file = write("settings.json", doc.dump());
  EXPECT_EQ(detect_camera_path_format(file), CameraPathFormat::kSuperSplatSettings);
  const CameraPath path = read_camera_path(file);
  EXPECT_EQ(path.fps, 30);
  EXPECT_EQ(path.frame_count(), 60);  // duration × frameRate
  EXPECT_EQ(path.interpolation, PathInterpolation::kStep);
  EXPECT_DOUBLE_EQ(path.keys[1].t, 1.0);  // times are frames
  expect_same_camera(camera_at(path.pose_at(0), p.width, p.height), a, 1e-9);
  // Step: frame 29 is still key 0; frame 30 is key 1.
  EXPECT_EQ(path.pose_at(path.frame_time(29)).eye, path.keys[0].pose.eye);
  EXPECT_EQ(path.pose_at(path.frame_time(30)).eye, path.keys[1].pose.eye);
  // Spline with smoothness: smooth, through the keys.
  json spline = doc;
  spline["animTracks"][0]["interpolation"] = "spline";
  spline["animTracks"][0]["smoothness"] = 0.5;
  const CameraPath s = read_camera_path(write("spline.json", spline.dump()));
  EXPECT_EQ(s.interpolation, PathInterpolation::kSmooth);
  EXPECT_EQ(s.smoothness, 0.5);
  EXPECT_EQ(s.pose_at(1.0).eye, s.keys[1].pose.eye);
  EXPECT_NE(s.pose_at(1.2).eye, s.keys[1].pose.eye);
  // Times not increasing: the key is named.
  json back = doc;
  back["animTracks"][0]["keyframes"]["times"] = {0, 30, 20};
  const std::string b = write("back.json", back.dump());
  EXPECT_NE(error_of(b).find("'" + b + "': key 2: times must increase"), std::string::npos) << error_of(b);
  json short_values = doc;
  short_values["animTracks"][0]["keyframes"]["values"]["position"] = {0, 0, 1};
  const std::string sv = write("short.json", short_values.dump());
  EXPECT_NE(error_of(sv).find("key 1: values.position: too few values"), std::string::npos) << error_of(sv);
}

TEST_F(CameraPathIo, SuperSplatDocumentPoseSets) {
  const OrbitParams p = params();
  const Camera a = make_orbit_camera(kView, p);
  const json doc = {
      {"version", 1},
      {"camera", {{"fov", 40}}},
      {"timeline", {{"frames", 90}, {"frameRate", 30}, {"smoothness", 1}}},
      {"poseSets",
       {{{"name", "set 1"},
         {"poses",
          {{{"name", "a"}, {"frame", 0}, {"position", vec(a.eye())}, {"target", vec(p.target)}},
           {{"name", "b"}, {"frame", 60}, {"position", {0, 1, 4}}, {"target", {0, 0, 0}}, {"fov", 55}}}}}}}};
  const std::string file = write("document.json", doc.dump());
  EXPECT_EQ(detect_camera_path_format(file), CameraPathFormat::kSuperSplatDocument);
  const CameraPath path = read_camera_path(file);
  EXPECT_EQ(path.frame_count(), 90);
  EXPECT_DOUBLE_EQ(path.keys[1].t, 2.0);
  expect_same_camera(camera_at(path.pose_at(0), p.width, p.height), a, 1e-9);  // fov from camera.fov
  EXPECT_NEAR(path.keys[1].pose.fov_y, deg_to_rad(55), 1e-15);
  json zero = doc;
  zero["poseSets"][0]["poses"][1]["fov"] = 0;
  const std::string z = write("zero.json", zero.dump());
  EXPECT_NE(error_of(z).find("key 1: field of view must lie in (0, 180)"), std::string::npos) << error_of(z);
}

namespace {

// A glTF with camera node 1 under a parent node 0 (translated by `offset`), its translation animated
// LINEAR/STEP/CUBICSPLINE over keys at 0, 1, 2 s, rotation animated (two keys).
json animated_gltf(const std::string& interpolation, const std::string& buffer_uri, size_t* bytes,
                   const std::vector<float>& data) {
  *bytes = data.size() * 4;
  const bool cubic = interpolation == "CUBICSPLINE";
  const size_t nt = 3, translation_floats = cubic ? 27 : 9;
  json buffer = {{"byteLength", *bytes}};
  if (!buffer_uri.empty()) buffer["uri"] = buffer_uri;
  return {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes",
       {{{"name", "rig"}, {"translation", {0.5, 0, 0}}, {"children", {1}}},
        {{"name", "cam"}, {"camera", 0}}}},
      {"cameras",
       {{{"type", "perspective"}, {"perspective", {{"yfov", 0.6}, {"znear", 0.01}, {"aspectRatio", 1.5}}}}}},
      {"buffers", {buffer}},
      {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", *bytes}}}},
      {"accessors",
       {{{"bufferView", 0},
         {"byteOffset", 0},
         {"componentType", 5126},
         {"count", nt},
         {"type", "SCALAR"},
         {"min", {0}},
         {"max", {2}}},
        {{"bufferView", 0},
         {"byteOffset", 12},
         {"componentType", 5126},
         {"count", cubic ? 9 : 3},
         {"type", "VEC3"}},
        {{"bufferView", 0},
         {"byteOffset", 12 + translation_floats * 4},
         {"componentType", 5126},
         {"count", 2},
         {"type", "SCALAR"}},
        {{"bufferView", 0},
         {"byteOffset", 20 + translation_floats * 4},
         {"componentType", 5126},
         {"count", 2},
         {"type", "VEC4"}}}},
      {"animations",
       {{{"samplers",
          {{{"input", 0}, {"output", 1}, {"interpolation", interpolation}},
           {{"input", 2}, {"output", 3}, {"interpolation", "LINEAR"}}}},
         {"channels",
          {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "translation"}}}},
           {{"sampler", 1}, {"target", {{"node", 1}, {"path", "rotation"}}}}}}}}}};
}

std::vector<float> animated_data(bool cubic, const Eigen::Quaternionf& q1) {
  std::vector<float> d = {0, 1, 2};
  const float pts[3][3] = {{0, 0, 4}, {2, 0, 4}, {2, 2, 4}};
  for (int k = 0; k < 3; ++k) {
    if (cubic) d.insert(d.end(), {0, 0, 0});  // in-tangent
    d.insert(d.end(), pts[k], pts[k] + 3);
    if (cubic) d.insert(d.end(), {0, 0, 0});  // out-tangent
  }
  d.insert(d.end(), {0, 2});
  d.insert(d.end(), {0, 0, 0, 1, q1.x(), q1.y(), q1.z(), q1.w()});
  return d;
}

}  // namespace

TEST_F(CameraPathIo, GltfStillCameraIsTheOrbitCamera) {
  const OrbitParams p = params();
  const Camera want = make_orbit_camera(kView, p);
  const Eigen::Quaterniond q = gltf_rotation(want);
  const Eigen::Vector3d e = want.eye();
  const json doc = {
      {"asset", {{"version", "2.0"}}},
      {"nodes", {{{"camera", 0}, {"translation", vec(e)}, {"rotation", {q.x(), q.y(), q.z(), q.w()}}}}},
      {"cameras", {{{"type", "perspective"}, {"perspective", {{"yfov", p.fov_y}, {"znear", 0.01}}}}}}};
  const std::string file = write("still.gltf", doc.dump());
  EXPECT_EQ(detect_camera_path_format(file), CameraPathFormat::kGltf);
  const CameraPath path = read_camera_path(file);
  EXPECT_EQ(path.frame_count(), 1);
  expect_same_camera(camera_at(path.pose_at(0), p.width, p.height), want, 1e-9);
}

TEST_F(CameraPathIo, GltfAnimatedCameraLinearStepCubic) {
  const Eigen::Quaternionf q1(Eigen::AngleAxisf(0.5f, Eigen::Vector3f::UnitY()));
  for (const std::string interp : {"LINEAR", "STEP", "CUBICSPLINE"}) {
    const bool cubic = interp == "CUBICSPLINE";
    const std::vector<float> data = animated_data(cubic, q1);
    size_t bytes = 0;
    const json doc =
        animated_gltf(interp, "data:application/octet-stream;base64," + base64(floats(data)), &bytes, data);
    const std::string file = write("anim_" + interp + ".gltf", doc.dump());
    const CameraPath path = read_camera_path(file, {.gltf_fps = 4});
    ASSERT_EQ(path.frame_count(), 9) << interp;  // 0 … 2 s at 4 fps
    auto eye = [&](int f) { return path.pose_at(path.frame_time(f)).eye; };
    // The parent's translation (0.5, 0, 0) is applied.
    EXPECT_LT((eye(0) - Eigen::Vector3d(0.5, 0, 4)).norm(), 1e-6) << interp;
    EXPECT_LT((eye(4) - Eigen::Vector3d(2.5, 0, 4)).norm(), 1e-6) << interp;
    EXPECT_LT((eye(8) - Eigen::Vector3d(2.5, 2, 4)).norm(), 1e-6) << interp;
    const double x2 = eye(2).x();  // halfway between keys 0 and 1
    if (interp == "STEP") {
      EXPECT_NEAR(x2, 0.5, 1e-6);
    } else {
      EXPECT_NEAR(x2, 1.5, 1e-6);  // LINEAR; CUBICSPLINE with zero tangents: the Hermite midpoint is the mean
    }
    if (cubic) {
      EXPECT_NEAR(eye(1).x(), 0.5 + 2 * (3 * 0.0625 - 2 * 0.015625), 1e-6);  // smoothstep(1/4)
    }
    // The rotation: at 2 s, turned 0.5 rad about Y (slerped at 1 s: 0.25 rad); looking down the node's −Z.
    const Eigen::Vector3d f_end = path.pose_at(2.0).rotation.row(2).transpose();
    EXPECT_LT((f_end - Eigen::Vector3d(-std::sin(0.5), 0, -std::cos(0.5))).norm(), 1e-6) << interp;
    const Eigen::Vector3d f_mid = path.pose_at(1.0).rotation.row(2).transpose();
    EXPECT_LT((f_mid - Eigen::Vector3d(-std::sin(0.25), 0, -std::cos(0.25))).norm(), 1e-6) << interp;
    EXPECT_NEAR(path.pose_at(0).fov_y, 0.6, 1e-15);
  }
}

TEST_F(CameraPathIo, GlbContainerAndExternalBuffer) {
  const Eigen::Quaternionf q1(Eigen::AngleAxisf(0.5f, Eigen::Vector3f::UnitY()));
  const std::vector<float> data = animated_data(false, q1);
  size_t bytes = 0;
  // GLB: the buffer without a URI is the binary chunk.
  std::string text = animated_gltf("LINEAR", "", &bytes, data).dump();
  while (text.size() % 4) text += ' ';
  const std::string bin = floats(data);
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string glb = u32(0x46546C67) + u32(2) +
                          u32(static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size())) +
                          u32(static_cast<uint32_t>(text.size())) + u32(0x4E4F534A) + text +
                          u32(static_cast<uint32_t>(bin.size())) + u32(0x004E4942) + bin;
  const std::string file = write("cam.glb", glb);
  EXPECT_EQ(detect_camera_path_format(file), CameraPathFormat::kGltf);
  const CameraPath a = read_camera_path(file, {.gltf_fps = 4});
  // The same as a .gltf with the buffer in a file beside it.
  write("cam.bin", bin);
  const CameraPath b = read_camera_path(
      write("cam.gltf", animated_gltf("LINEAR", "cam.bin", &bytes, data).dump()), {.gltf_fps = 4});
  ASSERT_EQ(a.frame_count(), b.frame_count());
  for (int f = 0; f < a.frame_count(); ++f)
    EXPECT_EQ(a.pose_at(a.frame_time(f)).eye, b.pose_at(b.frame_time(f)).eye);
  // A truncated GLB, a NaN in the buffer: one line naming the file (and the frame).
  const std::string cut = write("cut.glb", glb.substr(0, 40));
  EXPECT_NE(error_of(cut).find("'" + cut + "' (glTF)"), std::string::npos) << error_of(cut);
  std::vector<float> nan = data;
  nan[3 + 3] = std::nanf("");  // key 1's x
  const std::string n = write(
      "nan.gltf",
      animated_gltf("LINEAR", "data:application/octet-stream;base64," + base64(floats(nan)), &bytes, nan)
          .dump());
  EXPECT_NE(error_of(n, {.gltf_fps = 4}).find("frame 1: the camera's transform is not finite"),
            std::string::npos)
      << error_of(n, {.gltf_fps = 4});
}

TEST_F(CameraPathIo, UnknownAndBrokenFiles) {
  const std::string unknown = write("x.json", R"({"hello": 1})");
  EXPECT_NE(error_of(unknown).find("'" + unknown + "': unknown format"), std::string::npos)
      << error_of(unknown);
  EXPECT_THROW(read_camera_path(unknown), FormatError);
  const std::string broken = write("y.json", "{\"keys\": [");
  EXPECT_NE(error_of(broken).find("not a JSON document"), std::string::npos) << error_of(broken);
  EXPECT_THROW(read_camera_path(dir_ / "missing.json"), IoError);
  const std::string nokeys = write("z.json", R"({"fps": 24, "keys": []})");
  EXPECT_NE(error_of(nokeys).find("keys: no keys"), std::string::npos) << error_of(nokeys);
  const std::string notnum =
      write("w.json", R"({"keys": [{"t": 0, "position": [0, 0, "a"], "target": [0, 0, 0]}]})");
  EXPECT_NE(error_of(notnum).find("key 0.position: expected a number"), std::string::npos)
      << error_of(notnum);
  const std::string order = write(
      "o.json",
      R"({"keys": [{"t": 1, "view": [0, 0], "radius": 2, "target": [0,0,0]}, {"t": 1, "view": [9, 0], "radius": 2, "target": [0,0,0]}]})");
  EXPECT_NE(error_of(order).find("key 1: times must increase"), std::string::npos) << error_of(order);
}
