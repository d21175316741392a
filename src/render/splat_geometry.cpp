// Per-frame geometry updates of uploaded splats (CPU part of Renderer::update_splat_geometry): new
// centres and covariances replace the uploaded ones, the culling data is re-derived in one parallel
// pass without allocation. See anamorph/render/splat_projection.h.
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "anamorph/render/splat_projection.h"

namespace anamorph {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Upper bound of sqrt(λ_max(Σ)) from c = (xx xy xz yy yz zz), without an eigen-decomposition.
// With m = tr Σ / 3 and B = Σ − m I (eigenvalues β, Σβ = 0, Σβ² = |B|²_F), the largest β is at most
// sqrt(2/3 |B|²_F) (equality when the two smaller eigenvalues are equal).
inline float sigma_max_bound(const float* c) {
  const float m = (c[0] + c[3] + c[5]) * (1.f / 3.f);
  const float a = c[0] - m, b = c[3] - m, d = c[5] - m;
  const float dev2 = a * a + b * b + d * d + 2.f * (c[1] * c[1] + c[2] * c[2] + c[4] * c[4]);
  const float lambda = m + std::sqrt((2.f / 3.f) * dev2);
  return std::sqrt(std::max(lambda, 0.f));
}

struct Partial {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
  size_t invalid = 0;
};

}  // namespace

void update_splat_geometry_data(const float* positions, const float* cov6, const float* rot, size_t n,
                                SplatUploadData& data, RowMatrix3f& out_positions, Bounds& out_bounds) {
  const size_t have = data.extent.size();
  if (have != n || data.cov6.size() != 6 * n || data.opacity.size() != n ||
      data.attributes_invalid.size() != n)
    throw InputError("update_splat_geometry: " + std::to_string(n) + " splats given, but " +
                     std::to_string(have) +
                     " were uploaded (the update must keep the count of the last upload)");
  if (n > 0 && (!positions || !cov6))
    throw InputError("update_splat_geometry: positions and covariances must not be null for " +
                     std::to_string(n) + " splats");
  if (static_cast<size_t>(out_positions.rows()) != n) out_positions.resize(static_cast<Eigen::Index>(n), 3);
  float* pos_out = out_positions.data();
  float* cov_out = data.cov6.data();
  float* ext_out = data.extent.data();
  const uint8_t* attr_bad = data.attributes_invalid.data();

  const Partial total = tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, n, 16384), Partial{},
      [&](const tbb::blocked_range<size_t>& r, Partial acc) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
          const float* p = positions + 3 * i;
          const float* c = cov6 + 6 * i;
          float* pd = pos_out + 3 * i;
          float* cd = cov_out + 6 * i;
          pd[0] = p[0];
          pd[1] = p[1];
          pd[2] = p[2];
          // Finite iff x − x == 0 (NaN and ±inf give NaN); summed so that one test covers the splat.
          float probe = (p[0] - p[0]) + (p[1] - p[1]) + (p[2] - p[2]);
          for (int k = 0; k < 6; ++k) {
            cd[k] = c[k];
            probe += c[k] - c[k];
          }
          if (rot) {
            const float* q = rot + 4 * i;
            probe += (q[0] - q[0]) + (q[1] - q[1]) + (q[2] - q[2]) + (q[3] - q[3]);
          }
          const float ext = sigma_max_bound(c);
          if (!(probe == 0.f) || attr_bad[i] || !std::isfinite(ext)) {
            cd[0] = kNaN;
            ext_out[i] = kNaN;
            ++acc.invalid;
            continue;
          }
          ext_out[i] = ext;
          const Eigen::Map<const Eigen::Vector3f> pv(p);
          acc.lo = acc.lo.cwiseMin(pv);
          acc.hi = acc.hi.cwiseMax(pv);
        }
        return acc;
      },
      [](Partial a, const Partial& b) {
        a.lo = a.lo.cwiseMin(b.lo);
        a.hi = a.hi.cwiseMax(b.hi);
        a.invalid += b.invalid;
        return a;
      });
  data.invalid = total.invalid;
  out_bounds = Bounds{};
  if (total.invalid < n) {
    out_bounds.min = total.lo;
    out_bounds.max = total.hi;
    out_bounds.valid = true;
  }
}

}  // namespace anamorph
