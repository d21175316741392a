// GLSL sources of the renderer. The splat projection mirrors project_splat() in
// splat_projection.cpp (the CPU reference); keep the two in step.
#include "shaders.h"

namespace anamorph::shaders {

const char* const kSplatProject = R"GLSL(
#version 450
layout(local_size_x = 128) in;

layout(binding = 0) uniform samplerBuffer u_pos;     // RGB32F, 1 texel per splat: μ (world)
layout(binding = 1) uniform samplerBuffer u_cov;     // RGB32F, 2 texels: Σ xx xy xz | yy yz zz
layout(binding = 2) uniform samplerBuffer u_logit;   // R32F: opacity logit
layout(binding = 3) uniform samplerBuffer u_dc;      // RGB32F: SH coefficient 0
layout(binding = 4) uniform samplerBuffer u_rest;    // RGB32F, (K-1) texels: SH coefficients 1..K-1
layout(binding = 5) uniform usamplerBuffer u_order;  // R32UI: splat ids, back to front
layout(binding = 6) uniform samplerBuffer u_sh_rot;  // RGBA32F: SH frame rotation (w, x, y, z) per splat
layout(rgba32f, binding = 0) uniform writeonly imageBuffer u_out;  // 4 texels per drawn splat

uniform uint u_offset;      // first sorted index of this dispatch
uniform uint u_count;       // number of sorted splats
uniform mat3 u_W;           // world → camera rotation
uniform vec3 u_t;           // world → camera translation
uniform vec4 u_intr;        // fx, fy, cx, cy (px)
uniform vec2 u_size;        // image width, height (px)
uniform vec4 u_tan;         // J clamp: x/z in [x, y], y/z in [z, w]
uniform vec3 u_eye;         // camera centre (world)
uniform int u_coeffs;       // (degree+1)^2
uniform vec2 u_depth;       // z_ndc = u_depth.x - u_depth.y / z
uniform int u_has_sh_rotation;  // 1: SH evaluated along R^T d (R from u_sh_rot), 0: along d

const float C0 = 0.28209479177387814;
const float C1 = 0.4886025119029199;
const float C2[5] = float[](1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
                            -1.0925484305920792, 0.5462742152960396);
const float C3[7] = float[](-0.5900435899266435, 2.890611442640554, -0.4570457994644658,
                            0.3731763325901154, -0.4570457994644658, 1.445305721320277,
                            -0.5900435899266435);

void cull(int k) { imageStore(u_out, 4 * k, vec4(0.0)); }

void main() {
  uint kk = gl_GlobalInvocationID.x + u_offset;
  if (kk >= u_count) return;
  int k = int(kk);
  int id = int(texelFetch(u_order, k).r);
  vec3 mu = texelFetch(u_pos, id).xyz;
  vec3 p = u_W * mu + u_t;
  float z = p.z;
  if (!(z > 0.2)) { cull(k); return; }

  vec3 c0 = texelFetch(u_cov, 2 * id).xyz;
  vec3 c1 = texelFetch(u_cov, 2 * id + 1).xyz;
  mat3 V = mat3(c0.x, c0.y, c0.z,
                c0.y, c1.x, c1.y,
                c0.z, c1.y, c1.z);
  float tx = clamp(p.x / z, u_tan.x, u_tan.y) * z;
  float ty = clamp(p.y / z, u_tan.z, u_tan.w) * z;
  // J (2×3) as the first two columns of a column-major mat3 transposed: rows of J.
  vec3 j0 = vec3(u_intr.x / z, 0.0, -u_intr.x * tx / (z * z));
  vec3 j1 = vec3(0.0, u_intr.y / z, -u_intr.y * ty / (z * z));
  // T = J W: rows t0 = j0ᵀ W, t1 = j1ᵀ W (GLSL: vector * matrix = row vector times matrix).
  vec3 t0 = j0 * u_W;
  vec3 t1 = j1 * u_W;
  vec3 Vt0 = V * t0;
  vec3 Vt1 = V * t1;
  float a = dot(t0, Vt0) + 0.3;
  float b = dot(t0, Vt1);
  float c = dot(t1, Vt1) + 0.3;
  float det = a * c - b * b;
  if (!(det > 0.0)) { cull(k); return; }
  float o = 1.0 / (1.0 + exp(-texelFetch(u_logit, id).r));
  if (!(o * 255.0 > 1.0)) { cull(k); return; }
  float ext = sqrt(2.0 * log(255.0 * o));  // o·exp(-ext²/2) = 1/255

  float mid = 0.5 * (a + c);
  float rad = sqrt(max(0.25 * (a - c) * (a - c) + b * b, 0.0));
  float l1 = mid + rad;
  float l2 = max(det / l1, 0.0);
  float theta = 0.5 * atan(2.0 * b, a - c);
  vec2 e1 = vec2(cos(theta), sin(theta));
  vec2 ax0 = ext * sqrt(l1) * e1;
  vec2 ax1 = ext * sqrt(l2) * vec2(-e1.y, e1.x);
  vec2 center = vec2(u_intr.x * p.x / z + u_intr.z, u_intr.y * p.y / z + u_intr.w);
  vec2 half_box = abs(ax0) + abs(ax1);
  if (center.x + half_box.x < 0.0 || center.x - half_box.x > u_size.x ||
      center.y + half_box.y < 0.0 || center.y - half_box.y > u_size.y) { cull(k); return; }

  // SH colour along the viewing ray (world).
  vec3 d = normalize(mu - u_eye);
  if (u_has_sh_rotation != 0) {
    // R^T d = conj(q) d q (sh_frame_direction() on the CPU): d + w t + u x t, t = 2 u x d, u = -(x, y, z).
    vec4 q = texelFetch(u_sh_rot, id);
    float n2 = dot(q, q);
    if (n2 > 0.0) {
      q *= inversesqrt(n2);
      vec3 u = -q.yzw;
      vec3 t = 2.0 * cross(u, d);
      d = normalize(d + q.x * t + cross(u, t));
    }
  }
  vec3 col = C0 * texelFetch(u_dc, id).rgb;
  if (u_coeffs > 1) {
    int base = id * (u_coeffs - 1) - 1;  // texel of coefficient i is base + i
    float x = d.x, y = d.y, zz_ = d.z;
    col += -C1 * y * texelFetch(u_rest, base + 1).rgb + C1 * zz_ * texelFetch(u_rest, base + 2).rgb -
           C1 * x * texelFetch(u_rest, base + 3).rgb;
    if (u_coeffs > 4) {
      float xx = x * x, yy = y * y, zz = zz_ * zz_, xy = x * y, yz = y * zz_, xz = x * zz_;
      col += C2[0] * xy * texelFetch(u_rest, base + 4).rgb +
             C2[1] * yz * texelFetch(u_rest, base + 5).rgb +
             C2[2] * (2.0 * zz - xx - yy) * texelFetch(u_rest, base + 6).rgb +
             C2[3] * xz * texelFetch(u_rest, base + 7).rgb +
             C2[4] * (xx - yy) * texelFetch(u_rest, base + 8).rgb;
      if (u_coeffs > 9) {
        col += C3[0] * y * (3.0 * xx - yy) * texelFetch(u_rest, base + 9).rgb +
               C3[1] * xy * zz_ * texelFetch(u_rest, base + 10).rgb +
               C3[2] * y * (4.0 * zz - xx - yy) * texelFetch(u_rest, base + 11).rgb +
               C3[3] * zz_ * (2.0 * zz - 3.0 * xx - 3.0 * yy) * texelFetch(u_rest, base + 12).rgb +
               C3[4] * x * (4.0 * zz - xx - yy) * texelFetch(u_rest, base + 13).rgb +
               C3[5] * zz_ * (xx - yy) * texelFetch(u_rest, base + 14).rgb +
               C3[6] * x * (xx - 3.0 * yy) * texelFetch(u_rest, base + 15).rgb;
      }
    }
  }
  col = max(col + 0.5, vec3(0.0));

  float inv_det = 1.0 / det;
  imageStore(u_out, 4 * k, vec4(center, u_depth.x - u_depth.y / z, o));
  imageStore(u_out, 4 * k + 1, vec4(ax0, ax1));
  imageStore(u_out, 4 * k + 2, vec4(c * inv_det, -b * inv_det, a * inv_det, 0.0));
  imageStore(u_out, 4 * k + 3, vec4(col, 0.0));
}
)GLSL";

const char* const kSplatVertex = R"GLSL(
#version 450
layout(binding = 0) uniform samplerBuffer u_splats;  // 4 texels per splat, from the compute pass
uniform vec2 u_size;
flat out vec2 v_center;
flat out vec3 v_conic;
flat out vec4 v_color;  // rgb, opacity
void main() {
  int base = 4 * gl_InstanceID;
  vec4 o0 = texelFetch(u_splats, base);
  if (!(o0.w > 0.0)) {  // culled: outside the clip volume, no fragments
    gl_Position = vec4(2.0, 2.0, 2.0, 1.0);
    return;
  }
  vec4 o1 = texelFetch(u_splats, base + 1);
  vec2 corner = vec2((gl_VertexID & 1) != 0 ? 1.0 : -1.0, (gl_VertexID & 2) != 0 ? 1.0 : -1.0);
  vec2 p = o0.xy + corner.x * o1.xy + corner.y * o1.zw;
  gl_Position = vec4(2.0 * p.x / u_size.x - 1.0, 1.0 - 2.0 * p.y / u_size.y, o0.z, 1.0);
  v_center = o0.xy;
  v_conic = texelFetch(u_splats, base + 2).xyz;
  v_color = vec4(texelFetch(u_splats, base + 3).rgb, o0.w);
}
)GLSL";

const char* const kSplatFragment = R"GLSL(
#version 450
uniform vec2 u_size;
flat in vec2 v_center;
flat in vec3 v_conic;
flat in vec4 v_color;
layout(location = 0) out vec4 o_color;
void main() {
  // Image coordinates of this pixel's centre (row 0 at the top).
  vec2 d = vec2(gl_FragCoord.x, u_size.y - gl_FragCoord.y) - v_center;
  float power = -0.5 * (v_conic.x * d.x * d.x + v_conic.z * d.y * d.y) - v_conic.y * d.x * d.y;
  float alpha = min(0.99, v_color.w * exp(power));
  if (alpha < 1.0 / 255.0) discard;
  o_color = vec4(v_color.rgb * alpha, alpha);  // premultiplied; blend ONE, ONE_MINUS_SRC_ALPHA
}
)GLSL";

const char* const kSplatTiles = R"GLSL(
#version 450
layout(local_size_x = TILE_SIZE, local_size_y = TILE_SIZE) in;
layout(binding = 0) uniform samplerBuffer u_splats;    // 4 texels per sorted splat (projection pass)
layout(binding = 1) uniform usamplerBuffer u_offsets;  // tiles + 1 offsets into u_entries
layout(binding = 2) uniform usamplerBuffer u_entries;  // sorted splat indices, ascending = back to front
layout(binding = 3) uniform sampler2D u_depth;         // the meshes' window depth (GL rows)
layout(IMAGE_FORMAT, binding = 0) uniform image2D u_color;  // premultiplied colour (GL rows)
uniform ivec2 u_size;
uniform int u_tiles_x;
uniform int u_use_depth;

void main() {
  ivec2 pix = ivec2(gl_GlobalInvocationID.xy);  // image coordinates, row 0 at the top
  if (pix.x >= u_size.x || pix.y >= u_size.y) return;
  int tile = int(gl_WorkGroupID.y) * u_tiles_x + int(gl_WorkGroupID.x);
  int begin = int(texelFetch(u_offsets, tile).r);
  int end = int(texelFetch(u_offsets, tile + 1).r);
  ivec2 glpix = ivec2(pix.x, u_size.y - 1 - pix.y);
  float zbuf = u_use_depth != 0 ? texelFetch(u_depth, glpix, 0).r : 2.0;
  vec2 pc = vec2(pix) + 0.5;
  vec3 C = vec3(0.0);
  float T = 1.0;
  for (int e = end - 1; e >= begin; --e) {  // front to back
    int k = int(texelFetch(u_entries, e).r);
    vec4 o0 = texelFetch(u_splats, 4 * k);
    if (!(o0.w > 0.0) || 0.5 * o0.z + 0.5 >= zbuf) continue;  // culled, or behind the mesh
    vec2 d = pc - o0.xy;
    vec3 con = texelFetch(u_splats, 4 * k + 2).xyz;
    float power = -0.5 * (con.x * d.x * d.x + con.z * d.y * d.y) - con.y * d.x * d.y;
    float alpha = min(0.99, o0.w * exp(power));
    if (alpha < 1.0 / 255.0) continue;
    C += T * alpha * texelFetch(u_splats, 4 * k + 3).rgb;
    T *= 1.0 - alpha;
    if (T < 1e-4) break;  // what is left behind cannot change an 8-bit result
  }
  vec4 dst = imageLoad(u_color, glpix);  // the meshes (opaque) or nothing
  imageStore(u_color, glpix, vec4(C + T * dst.rgb, (1.0 - T) + T * dst.a));
}
)GLSL";

const char* const kMeshVertex = R"GLSL(
#version 450
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in vec4 a_color;
uniform mat3 u_W;
uniform vec3 u_t;
uniform mat4 u_proj;
out vec3 v_cam;
out vec3 v_normal;
out vec2 v_uv;
out vec4 v_color;
void main() {
  vec3 pc = u_W * a_pos + u_t;
  v_cam = pc;
  v_normal = u_W * a_normal;
  v_uv = a_uv;
  v_color = a_color;
  gl_Position = u_proj * vec4(pc, 1.0);
}
)GLSL";

const char* const kMeshFragment = R"GLSL(
#version 450
layout(binding = 0) uniform sampler2D u_tex;
uniform int u_has_tex;
uniform vec4 u_factor;
uniform int u_shading;
uniform float u_ambient;
uniform vec2 u_range;  // camera depth range [near, far]
in vec3 v_cam;
in vec3 v_normal;
in vec2 v_uv;
in vec4 v_color;
layout(location = 0) out vec4 o_color;
void main() {
  if (v_cam.z < u_range.x || v_cam.z > u_range.y) discard;
  vec4 albedo = v_color * u_factor;
  if (u_has_tex != 0) albedo *= texture(u_tex, vec2(v_uv.x, 1.0 - v_uv.y));
  if (albedo.a < 0.5) discard;
  float shade = 1.0;
  if (u_shading != 0) {
    vec3 n = v_normal;
    if (dot(n, n) < 1e-12) n = cross(dFdx(v_cam), dFdy(v_cam));  // no normal: the face's
    n = normalize(n);
    vec3 l = normalize(-v_cam);  // headlight: towards the camera centre
    shade = u_ambient + (1.0 - u_ambient) * abs(dot(n, l));
  }
  o_color = vec4(albedo.rgb * shade, 1.0);
}
)GLSL";

// GPU culling and depth keys of splats whose geometry lives on the GPU (update_splat_geometry_gpu).
// Mirrors update_splat_geometry_data (validity, the σ_max bound) and cull_splats (kept splats) in
// splat_geometry.cpp / splat_projection.cpp; keep them in step.
const char* const kSplatKeys = R"GLSL(
#version 450
layout(local_size_x = 256) in;

layout(binding = 0) uniform samplerBuffer u_pos;      // RGB32F: μ (world)
layout(binding = 1) uniform samplerBuffer u_cov;      // RGB32F, 2 texels: Σ xx xy xz | yy yz zz
layout(binding = 2) uniform samplerBuffer u_opacity;  // R32F: sigmoid(logit); -1: invalid attributes
layout(binding = 3) uniform samplerBuffer u_sh_rot;   // RGBA32F (w, x, y, z), with u_has_sh_rotation
layout(std430, binding = 0) writeonly buffer Items { uvec2 items[]; };  // (depth key, id) per splat
layout(std430, binding = 1) buffer Counters {
  uint visible;  // mode 1: splats kept
  uint invalid;  // mode 0: splats with a non-finite value or invalid attributes
  uint lo[3];    // mode 0: bounds of the valid centres as order keys
  uint hi[3];
};

uniform int u_mode;             // 0: validity and bounds (per geometry update), 1: keys (per draw)
uniform uint u_n;               // splats
uniform uint u_padded;          // items to fill (a power of two ≥ u_n): the rest sort last
uniform int u_has_sh_rotation;
uniform mat3 u_W;
uniform vec3 u_t;
uniform vec4 u_intr;            // fx, fy, cx, cy
uniform vec2 u_size;            // width, height
uniform vec2 u_z;               // kept camera depths: z > u_z.x and z <= u_z.y
uniform float u_gain;           // bound of |J row|·z (cull_splats)

uint order_key(float f) {
  uint b = floatBitsToUint(f);
  return (b & 0x80000000u) != 0u ? ~b : (b | 0x80000000u);
}
bool is_finite(vec4 v) { return !any(isnan(v)) && !any(isinf(v)); }

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= u_n) {
    if (u_mode == 1 && i < u_padded) items[i] = uvec2(0xFFFFFFFFu);
    return;
  }
  int id = int(i);
  vec3 mu = texelFetch(u_pos, id).xyz;
  vec3 c0 = texelFetch(u_cov, 2 * id).xyz;
  vec3 c1 = texelFetch(u_cov, 2 * id + 1).xyz;
  float o = texelFetch(u_opacity, id).r;
  bool valid = is_finite(vec4(mu, 0.0)) && is_finite(vec4(c0, 0.0)) && is_finite(vec4(c1, 0.0)) && o >= 0.0;
  if (u_has_sh_rotation != 0) valid = valid && is_finite(texelFetch(u_sh_rot, id));
  // Upper bound of sqrt(λ_max(Σ)) from the trace and the deviatoric norm (sigma_max_bound).
  float m = (c0.x + c1.x + c1.z) * (1.0 / 3.0);
  float a = c0.x - m, b = c1.x - m, d = c1.z - m;
  float dev2 = a * a + b * b + d * d + 2.0 * (c0.y * c0.y + c0.z * c0.z + c1.y * c1.y);
  float ext = sqrt(max(m + sqrt((2.0 / 3.0) * dev2), 0.0));
  valid = valid && !isnan(ext) && !isinf(ext);
  if (u_mode == 0) {
    if (!valid) {
      atomicAdd(invalid, 1u);
      return;
    }
    for (int c = 0; c < 3; ++c) {
      atomicMin(lo[c], order_key(mu[c]));
      atomicMax(hi[c], order_key(mu[c]));
    }
    return;
  }
  bool keep = valid && o * 255.0 > 1.0;
  vec3 p = u_W * mu + u_t;
  float z = p.z;
  keep = keep && z > u_z.x && z <= u_z.y;
  if (keep) {
    float u = u_intr.x * p.x / z + u_intr.z, v = u_intr.y * p.y / z + u_intr.w;
    float sigma_px = ext * u_gain / z;
    float r = 3.33 * sqrt(sigma_px * sigma_px + 0.3) + 1.0;
    keep = !(u + r < 0.0 || u - r > u_size.x || v + r < 0.0 || v - r > u_size.y);
  }
  if (keep) {
    items[i] = uvec2(~order_key(z), i);  // ascending key: farthest first; ties by id, as the CPU sort
    atomicAdd(visible, 1u);
  } else {
    items[i] = uvec2(0xFFFFFFFFu);
  }
}
)GLSL";

// Bitonic sort of (key, id) pairs, ascending by key then id, on 2^k ≥ 1024 items. Mode 0 sorts each
// block of 1024 in shared memory; mode 1 is one global compare-exchange step (u_k, u_j ≥ 1024);
// mode 2 finishes stage u_k in shared memory (steps j = 512 … 1).
const char* const kSplatSort = R"GLSL(
#version 450
layout(local_size_x = 512) in;
layout(std430, binding = 0) buffer Items { uvec2 items[]; };
uniform int u_mode;
uniform uint u_k, u_j;
shared uvec2 s[1024];

bool less(uvec2 a, uvec2 b) { return a.x < b.x || (a.x == b.x && a.y < b.y); }

void main() {
  uint t = gl_LocalInvocationID.x;
  if (u_mode == 1) {
    uint i = gl_GlobalInvocationID.x;
    uint lo = 2u * u_j * (i / u_j) + (i % u_j), hi = lo + u_j;
    bool up = (lo & u_k) == 0u;
    uvec2 a = items[lo], b = items[hi];
    if (less(b, a) == up) {
      items[lo] = b;
      items[hi] = a;
    }
    return;
  }
  uint base = gl_WorkGroupID.x * 1024u;
  s[t] = items[base + t];
  s[t + 512u] = items[base + t + 512u];
  barrier();
  uint k_first = u_mode == 0 ? 2u : u_k, k_last = u_mode == 0 ? 1024u : u_k;
  for (uint k = k_first; k <= k_last; k <<= 1) {
    for (uint j = min(k >> 1, 512u); j > 0u; j >>= 1) {
      uint lo = 2u * j * (t / j) + (t % j), hi = lo + j;
      bool up = ((base + lo) & k) == 0u;
      uvec2 a = s[lo], b = s[hi];
      if (less(b, a) == up) {
        s[lo] = b;
        s[hi] = a;
      }
      barrier();
    }
  }
  items[base + t] = s[t];
  items[base + t + 512u] = s[t + 512u];
}
)GLSL";

// The sorted ids of the kept splats into the order buffer that the projection pass reads.
const char* const kSplatOrder = R"GLSL(
#version 450
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Items { uvec2 items[]; };
layout(std430, binding = 1) writeonly buffer Order { uint order[]; };
uniform uint u_count;
void main() {
  uint k = gl_GlobalInvocationID.x;
  if (k < u_count) order[k] = items[k].y;
}
)GLSL";

}  // namespace anamorph::shaders
