// A cloud of 3D Gaussian splats, stored as a structure of arrays in the activations of the reference
// 3DGS code (log scales, logit opacity, unnormalised quaternions, raw SH coefficients), so that a file
// read and written again is bit-exact. Derived quantities (covariances, colours) are computed on use.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace anamorph {

constexpr float kShC0 = 0.28209479177387814f;

// Number of SH coefficients per colour channel for a degree: (d+1)².
constexpr int sh_coeff_count(int degree) { return (degree + 1) * (degree + 1); }

// A per-splat property that the library does not interpret, kept so that writing a file back
// loses nothing. Values are stored as the file stored them: `type` is a PLY type name
// ("float", "uchar", "int", ...), `bytes` holds count × size(type) bytes in host byte order.
struct ExtraProperty {
  std::string name;
  std::string type;
  std::vector<uint8_t> bytes;
};

// A PLY element other than the splats' own (a trainer's cameras, metadata), kept as the file stored
// it so that writing a PLY back loses nothing. `bytes` holds the rows in binary layout, host byte
// order: per row and property, a scalar's bytes, or a list's count (of count_type) then its entries.
struct ExtraElement {
  struct Property {
    std::string name;
    std::string type;        // PLY type name as the file spelled it (a list's entry type)
    std::string count_type;  // a list's count type; empty for a scalar
  };
  std::string name;
  uint64_t count = 0;
  std::vector<Property> properties;
  std::vector<uint8_t> bytes;
};

using RowMatrix3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrix4f = Eigen::Matrix<float, Eigen::Dynamic, 4, Eigen::RowMajor>;
using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct SplatCloud {
  // All arrays have size() rows.
  RowMatrix3f positions;           // μ, world units
  RowMatrix3f log_scales;          // per-axis log σ (3DGS stores log scales)
  RowMatrix4f rotations;           // quaternion (w, x, y, z) exactly as stored: NOT necessarily unit length
  Eigen::VectorXf opacity_logits;  // logit(opacity)
  RowMatrix3f sh_dc;               // degree-0 SH coefficient per channel (f_dc_0..2)
  // Higher-order SH, coefficient-major: column 3·(k−1) + c holds coefficient k ∈ [1, (d+1)²) of
  // channel c ∈ {R, G, B}. (The Inria PLY stores f_rest channel-major; io converts.) N × 3·((d+1)²−1).
  RowMatrixXf sh_rest;
  int sh_degree = 0;                  // 0..3
  RowMatrix3f normals;                // optional (0 rows when absent); the reference files store zeros
  std::vector<ExtraProperty> extras;  // per splat, in file order (permuted and filtered with the splats)
  // What a PLY file held besides the splats, written back by the PLY writer: the header's comment
  // and obj_info lines (verbatim, keyword included, in order) and its other elements in file order,
  // the first extra_elements_before of them before the splats' element.
  std::vector<std::string> ply_comments;
  std::vector<ExtraElement> extra_elements;
  size_t extra_elements_before = 0;

  size_t size() const { return static_cast<size_t>(positions.rows()); }
  bool empty() const { return positions.rows() == 0; }
  // Resizes every array to n rows for the given SH degree (contents unspecified).
  void resize(size_t n, int degree, bool with_normals = false);

  // Derived, per splat.
  float opacity(size_t i) const;                     // sigmoid(logit)
  Eigen::Vector3f scale(size_t i) const;             // exp(log scale)
  Eigen::Quaternionf unit_rotation(size_t i) const;  // normalised; identity for a zero quaternion
  Eigen::Matrix3f covariance(size_t i) const;        // R S Sᵀ Rᵀ
  // Colour seen along unit direction d (from the camera towards the splat), SH up to sh_degree,
  // plus 0.5, clamped at 0 below (as the reference rasteriser).
  Eigen::Vector3f color(size_t i, const Eigen::Vector3f& dir) const;
};

// Real SH basis values for degree ≤ 3 at unit direction d, in the reference 3DGS ordering and signs.
// out must hold (degree+1)² values.
void eval_sh_basis(int degree, const Eigen::Vector3f& d, float* out);

}  // namespace anamorph
