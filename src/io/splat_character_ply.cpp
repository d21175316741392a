// A bound splat cloud's character as PLY elements (see splat_character_ply.h).
#include "splat_character_ply.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "anamorph/core/error.h"

namespace anamorph::io_detail {

namespace {

const char* const kJointElement = "anamorph_joint";
const char* const kClipElement = "anamorph_clip";
const char* const kChannelElement = "anamorph_channel";
const char* const kTrs[10] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw", "sx", "sy", "sz"};

bool is_character_element(const ExtraElement& e) {
  return e.name == kJointElement || e.name == kClipElement || e.name == kChannelElement;
}

class Writer {
 public:
  explicit Writer(std::vector<uint8_t>& out) : out_(out) {}
  template <typename T>
  void put(T v) {
    const size_t at = out_.size();
    out_.resize(at + sizeof(T));
    std::memcpy(out_.data() + at, &v, sizeof(T));
  }
  void put_name(const std::string& s) {
    put(static_cast<uint32_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }
  void put_doubles(const std::vector<double>& v) {
    put(static_cast<uint32_t>(v.size()));
    for (double x : v) put(x);
  }

 private:
  std::vector<uint8_t>& out_;
};

class Reader {
 public:
  Reader(const ExtraElement& e, const std::filesystem::path& path) : e_(e), path_(path) {}
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, e_.bytes.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string get_name() {
    const auto n = get<uint32_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(e_.bytes.data() + at_), n);
    at_ += n;
    return s;
  }
  std::vector<double> get_doubles() {
    const auto n = get<uint32_t>();
    need(static_cast<size_t>(n) * sizeof(double));
    std::vector<double> v(n);
    for (double& x : v) x = get<double>();
    return v;
  }
  bool done() const { return at_ == e_.bytes.size(); }

 private:
  void need(size_t n) const {
    if (e_.bytes.size() - at_ < n)
      throw FormatError("cannot load '" + path_.string() + "': element " + e_.name + " is truncated");
  }
  const ExtraElement& e_;
  const std::filesystem::path& path_;
  size_t at_ = 0;
};

ExtraElement::Property scalar(const std::string& name, const std::string& type) { return {name, type, ""}; }
ExtraElement::Property list(const std::string& name, const std::string& type) { return {name, type, "uint"}; }

std::vector<ExtraElement::Property> joint_layout() {
  std::vector<ExtraElement::Property> p = {list("name", "uchar"), scalar("parent", "int")};
  for (const char* t : kTrs) p.push_back(scalar(t, "double"));
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) p.push_back(scalar("ib" + std::to_string(r) + std::to_string(c), "double"));
  return p;
}
std::vector<ExtraElement::Property> clip_layout() { return {list("name", "uchar")}; }
std::vector<ExtraElement::Property> channel_layout() {
  return {scalar("clip", "int"),   scalar("joint", "int"),
          scalar("path", "uchar"), scalar("interpolation", "uchar"),
          list("times", "double"), list("values", "double")};
}

void check_layout(const ExtraElement& e, const std::vector<ExtraElement::Property>& want,
                  const std::filesystem::path& path) {
  bool ok = e.properties.size() == want.size();
  for (size_t i = 0; ok && i < want.size(); ++i)
    ok = e.properties[i].name == want[i].name && e.properties[i].type == want[i].type &&
         e.properties[i].count_type == want[i].count_type;
  if (!ok)
    throw FormatError("cannot load '" + path.string() + "': element " + e.name +
                      " does not have the layout anamorph writes (see docs/formats.md, \"Bound splats\")");
}

// Removes the character's elements, keeping extra_elements_before pointing at the splats' place.
void remove_character_elements(SplatCloud& cloud) {
  std::vector<ExtraElement> kept;
  size_t before = 0;
  for (size_t i = 0; i < cloud.extra_elements.size(); ++i) {
    if (is_character_element(cloud.extra_elements[i])) continue;
    if (i < cloud.extra_elements_before) ++before;
    kept.push_back(std::move(cloud.extra_elements[i]));
  }
  cloud.extra_elements = std::move(kept);
  cloud.extra_elements_before = before;
}

}  // namespace

void put_character_elements(SplatCloud& cloud, const Character& character) {
  remove_character_elements(cloud);
  if (character.empty()) return;
  const Skeleton& sk = character.skeleton;
  ExtraElement joints{kJointElement, sk.joints.size(), joint_layout(), {}};
  Writer wj(joints.bytes);
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const Joint& jt = sk.joints[j];
    wj.put_name(jt.name);
    wj.put(static_cast<int32_t>(jt.parent));
    for (int c = 0; c < 3; ++c) wj.put(jt.translation[c]);
    wj.put(jt.rotation.x());
    wj.put(jt.rotation.y());
    wj.put(jt.rotation.z());
    wj.put(jt.rotation.w());
    for (int c = 0; c < 3; ++c) wj.put(jt.scale[c]);
    const Eigen::Matrix4d ib = j < sk.inverse_bind.size() ? sk.inverse_bind[j] : Eigen::Matrix4d::Identity();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) wj.put(ib(r, c));
  }
  ExtraElement clips{kClipElement, character.clips.size(), clip_layout(), {}};
  Writer wc(clips.bytes);
  ExtraElement channels{kChannelElement, 0, channel_layout(), {}};
  Writer wk(channels.bytes);
  for (size_t c = 0; c < character.clips.size(); ++c) {
    wc.put_name(character.clips[c].name);
    for (const ClipChannel& ch : character.clips[c].channels) {
      wk.put(static_cast<int32_t>(c));
      wk.put(static_cast<int32_t>(ch.joint));
      wk.put(static_cast<uint8_t>(ch.path));
      wk.put(static_cast<uint8_t>(ch.interpolation));
      wk.put_doubles(ch.times);
      wk.put_doubles(ch.values);
      ++channels.count;
    }
  }
  cloud.extra_elements.push_back(std::move(joints));
  cloud.extra_elements.push_back(std::move(clips));
  cloud.extra_elements.push_back(std::move(channels));
}

void take_character_elements(SplatCloud& cloud, Character& character, const std::filesystem::path& path) {
  character = Character{};
  const ExtraElement *je = nullptr, *ce = nullptr, *ke = nullptr;
  for (const ExtraElement& e : cloud.extra_elements) {
    if (e.name == kJointElement) je = &e;
    if (e.name == kClipElement) ce = &e;
    if (e.name == kChannelElement) ke = &e;
  }
  if (!je && !ce && !ke) return;
  const std::string where = "cannot load '" + path.string() + "': ";
  if (!je || !ce || !ke)
    throw FormatError(where +
                      "a bound cloud needs the elements anamorph_joint, anamorph_clip and "
                      "anamorph_channel together (one is missing)");
  check_layout(*je, joint_layout(), path);
  check_layout(*ce, clip_layout(), path);
  check_layout(*ke, channel_layout(), path);
  Skeleton& sk = character.skeleton;
  Reader rj(*je, path);
  for (uint64_t j = 0; j < je->count; ++j) {
    Joint jt;
    jt.name = rj.get_name();
    jt.parent = rj.get<int32_t>();
    if (jt.parent < -1 || jt.parent >= static_cast<int64_t>(j))
      throw FormatError(where + "joint " + std::to_string(j) + " ('" + jt.name + "') has parent " +
                        std::to_string(jt.parent) + " (parents must come before their children)");
    for (int c = 0; c < 3; ++c) jt.translation[c] = rj.get<double>();
    const double qx = rj.get<double>(), qy = rj.get<double>(), qz = rj.get<double>(), qw = rj.get<double>();
    jt.rotation = Eigen::Quaterniond(qw, qx, qy, qz);
    for (int c = 0; c < 3; ++c) jt.scale[c] = rj.get<double>();
    Eigen::Matrix4d ib;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) ib(r, c) = rj.get<double>();
    if (!ib.allFinite() || !(std::abs(ib.topLeftCorner<3, 3>().determinant()) > 1e-12))
      throw FormatError(where + "joint " + std::to_string(j) + " ('" + jt.name +
                        "') has a singular or non-finite inverse bind matrix");
    sk.joints.push_back(std::move(jt));
    sk.inverse_bind.push_back(ib);
  }
  Reader rc(*ce, path);
  for (uint64_t c = 0; c < ce->count; ++c) character.clips.push_back(Clip{rc.get_name(), {}});
  Reader rk(*ke, path);
  for (uint64_t k = 0; k < ke->count; ++k) {
    const std::string item = where + "channel " + std::to_string(k) + ": ";
    const auto clip = rk.get<int32_t>();
    ClipChannel ch;
    ch.joint = rk.get<int32_t>();
    const auto p = rk.get<uint8_t>(), ip = rk.get<uint8_t>();
    ch.times = rk.get_doubles();
    ch.values = rk.get_doubles();
    if (clip < 0 || clip >= static_cast<int64_t>(character.clips.size()))
      throw FormatError(item + "clip " + std::to_string(clip) + " is out of range");
    if (ch.joint < 0 || ch.joint >= static_cast<int>(sk.joints.size()))
      throw FormatError(item + "joint " + std::to_string(ch.joint) + " is out of range (" +
                        std::to_string(sk.joints.size()) + " joints)");
    if (p > 2 || ip > 2) throw FormatError(item + "unknown path or interpolation code");
    ch.path = static_cast<ClipPath>(p);
    ch.interpolation = static_cast<ClipInterpolation>(ip);
    for (size_t i = 0; i < ch.times.size(); ++i)
      if (!std::isfinite(ch.times[i]) || (i > 0 && !(ch.times[i] > ch.times[i - 1])))
        throw FormatError(item + "keyframe times are not strictly increasing (key " + std::to_string(i) +
                          ")");
    const size_t per_key =
        static_cast<size_t>(ch.components()) * (ch.interpolation == ClipInterpolation::kCubicSpline ? 3 : 1);
    if (ch.values.size() != ch.times.size() * per_key)
      throw FormatError(item + std::to_string(ch.values.size()) + " values for " +
                        std::to_string(ch.times.size()) + " keys (expected " +
                        std::to_string(ch.times.size() * per_key) + ")");
    character.clips[static_cast<size_t>(clip)].channels.push_back(std::move(ch));
  }
  if (!rj.done() || !rc.done() || !rk.done())
    throw FormatError(where + "the character elements hold more bytes than their rows");
  remove_character_elements(cloud);
}

}  // namespace anamorph::io_detail
