// Internal to anamorph::io: what the glTF splat reader (splat_gltf.cpp) and writer
// (splat_gltf_write.cpp) share: the KHR_gaussian_splatting names, the GLB container and the frame's
// SH signs. See splat_gltf.cpp's head for the layout.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace anamorph::splat_detail {

using nlohmann::json;

inline constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
inline constexpr uint32_t kJsonChunk = 0x4E4F534A;
inline constexpr uint32_t kBinChunk = 0x004E4942;
inline constexpr int kByte = 5120, kUByte = 5121, kShort = 5122, kUShort = 5123, kFloat = 5126;
inline constexpr const char* kExtension = "KHR_gaussian_splatting";
inline constexpr const char* kGenerator = "Anamorph";

inline const std::string kPrefix = "KHR_gaussian_splatting:";
inline const std::string kLogScale = "_ANAMORPH_LOG_SCALE";
inline const std::string kOpacityLogit = "_ANAMORPH_OPACITY_LOGIT";
inline const std::string kNormal = "_ANAMORPH_NORMAL";

// Sign of SH coefficient k (1..15, 3DGS order) under the half turn about Z: odd |m| flips.
inline constexpr std::array<float, 16> kShHalfTurnSign = {1, -1, 1, -1, 1, -1, 1, -1,
                                                          1, -1, 1, -1, 1, -1, 1, -1};
// k = l² + n with m = n − l: |m| odd ⇔ (k − l² − l) odd ⇔ k odd, as l² + l is even: the table above.

inline float exp_f(float x) { return static_cast<float>(std::exp(static_cast<double>(x))); }
inline float sigmoid_f(float x) {
  return static_cast<float>(1.0 / (1.0 + std::exp(-static_cast<double>(x))));
}

inline uint32_t le32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

inline std::string shown(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// Extra per-splat PLY properties: one accessor each, named kExtraPrefix + the property's name, in the
// cloud's order (accessor order), the PLY type in the accessor's extras as {"anamorph_ply_type": TYPE}.
// char / uchar / short / ushort and finite floats are SCALARs of their own component type; int, uint,
// non-finite floats and doubles are their 16-bit words (VEC2 / VEC4 of unsigned short): glTF's mesh
// attributes have no 32-bit integer or double component, and the validator refuses NaN floats.
inline const std::string kExtraPrefix = "_ANAMORPH_EXTRA_";

// The JSON and the GLB binary chunk (empty for .gltf).
struct Container {  // NOLINT(bugprone-exception-escape): nlohmann::json's constructors
  json doc;
  std::string_view bin;
  bool glb = false;
};

// The document and the binary chunk of a .glb or .gltf in memory; FormatError naming the file.
Container parse_container(const std::filesystem::path& path, const uint8_t* data, size_t size,
                          std::vector<std::string>* warnings);

bool is_splat_primitive(const json& prim);

}  // namespace anamorph::splat_detail
