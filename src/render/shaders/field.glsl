// The view-dependent deformation field f_v and its Jacobian in GLSL: ONE source for the GL 4.5
// renderer (render/gpu_field.h) and WebGL2 (GLSL ES 3.00). The target adds only a preamble: the
// #version line, and for ES the precision qualifiers (field_shader_source() in C++ writes both).
// No SSBOs, images or compute: tables are 2D textures read with integer texelFetch.
//
// Data (anamorph/field/field_gpu_data.h describes the tables): per layer its camera, skirt box, grid,
// depth gate; per triangle its containment test and affine map. The CPU computes, per view, which
// layers act and their weights B_k(v) (uniforms). Per point, for each acting layer in stacking order
// (as DeformationField's float path, src/field/deformation_field.cpp):
//   project into the layer's camera, locate the rig triangle (uniform grid, barycentric tests; beyond
//   the skirt box phi(q) = phi(p) + q - p, p the closest box point), phi and Dphi, the lift Phi with its full
//   3x3 Jacobian, the depth gate g(z) with g'(z), then
//   composition: D_k = B_k Phi_k(D_{k-1}) + (1 - B_k) D_{k-1},  J_k = (I + B_k (DPhi_k - I)) J_{k-1}
//   VDG:         f = p + sum_k w_k (Phi_k(p) - p),                J = I + sum_k w_k (DPhi_k - I).
// A turn layer (docs/design.md, turn layers; composition only) instead turns its part rigidly about its
// pivot: D_k = T(D_{k-1}) = D + (R(sigma) - I)(D - pivot), J_k = DT J_{k-1}, sigma = B_k s(D), s the
// smooth falloff around the part's box, R from the view's drive angles (u_field_turn).
// Entry points (define one before including the source, or none for the library functions only):
//   ANAMORPH_FIELD_SPLATS  vertex main: mu', S' = JSJ^T (upper triangle), the polar rotation of J as a
//                          unit quaternion (w, x, y, z; w >= 0) -- outputs for transform feedback.
//   ANAMORPH_FIELD_MESH    vertex main: deformed vertex and its cofactor normal cof(J)*n, normalised.
//   ANAMORPH_FIELD_CHARACTER  vertex main of a skinned mesh (anamorph/apply/character_field.h): per layer
//                          group the field conjugated by the vertex's blended skinning transform at the
//                          group's authoring pose, then skinning at the current time, in one pass.

uniform highp sampler2D u_field_layers;    // RGBA32F, 8 texels per layer
uniform highp usampler2D u_field_uints;    // R32UI: layer headers, grid cell offsets, candidates
uniform highp sampler2D u_field_tri_rest;  // RGBA32F, 2 texels per triangle: p0, grad l1, grad l2
uniform highp sampler2D u_field_tri_map;   // RGBA32F, 2 texels per triangle: A - I, phi(p0) - p0
uniform int u_field_width_log2;            // log2 of the tables' width
uniform int u_field_count;                 // acting layers at this view (<= 64)
uniform ivec4 u_field_active[16];          // their indices, 4 per entry, in stacking order
uniform vec4 u_field_weight[16];           // their weights B_k(v) (or VDG weights)
uniform int u_field_vdg;                   // 1: the VDG blend, 0: composition
uniform vec4 u_field_turn[32];             // per acting layer 2 drive angles (alpha, beta), 2 layers per entry

ivec2 field_texel(int i) {
  return ivec2(i & ((1 << u_field_width_log2) - 1), i >> u_field_width_log2);
}
vec4 field_layer_texel(int i) { return texelFetch(u_field_layers, field_texel(i), 0); }
int field_uint(int i) { return int(texelFetch(u_field_uints, field_texel(i), 0).r); }

// phi(q) - q (du) and Dphi (jac: J00 J01 J10 J11) of layer l's rig at q (px).
void field_warp(int l, vec2 q, out vec2 du, out vec4 jac) {
  vec4 box = field_layer_texel(8 * l + 4);
  float inv_cell = field_layer_texel(8 * l + 5).x;
  int h = 8 * l;
  int cells = field_uint(h), index_base = field_uint(h + 1), tri_base = field_uint(h + 2);
  int nx = field_uint(h + 3), ny = field_uint(h + 4);
  vec2 c = clamp(q, box.xy, box.zw);
  int i = clamp(int((c.x - box.x) * inv_cell), 0, nx - 1);
  int j = clamp(int((c.y - box.y) * inv_cell), 0, ny - 1);
  int cell = cells + j * nx + i;
  int e0 = field_uint(cell), e1 = field_uint(cell + 1);
  // The containing candidate, else (a point in a numerical gap) the one nearest to containing it.
  int best = -1;
  float best_min = -3.0e38;
  for (int e = e0; e < e1; ++e) {
    int t = tri_base + field_uint(index_base + e);
    vec4 a = texelFetch(u_field_tri_rest, field_texel(2 * t), 0);
    vec2 g2 = texelFetch(u_field_tri_rest, field_texel(2 * t + 1), 0).xy;
    vec2 d = c - a.xy;
    float l1 = dot(a.zw, d), l2 = dot(g2, d);
    float mn = min(min(l1, l2), 1.0 - l1 - l2);
    if (mn > best_min) {
      best_min = mn;
      best = t;
    }
    if (mn >= 0.0) break;
  }
  if (best < 0) {  // a cell without triangles (cannot happen for a box the skirt covers)
    du = vec2(0.0);
    jac = vec4(1.0, 0.0, 0.0, 1.0);
    return;
  }
  vec2 p0 = texelFetch(u_field_tri_rest, field_texel(2 * best), 0).xy;
  vec4 m = texelFetch(u_field_tri_map, field_texel(2 * best), 0);
  vec2 o = texelFetch(u_field_tri_map, field_texel(2 * best + 1), 0).xy;
  vec2 d = c - p0;
  du = vec2(m.x * d.x + m.y * d.y, m.z * d.x + m.w * d.y) + o;
  // Beyond the box: Dphi = A*P + (I - P), P = diag(inside in x, inside in y).
  float px = (q.x >= box.x && q.x <= box.z) ? 1.0 : 0.0;
  float py = (q.y >= box.y && q.y <= box.w) ? 1.0 : 0.0;
  jac = vec4((m.x + 1.0) * px + (1.0 - px), m.y * py, m.z * px, (m.w + 1.0) * py + (1.0 - py));
}

float field_smooth(float t) { return t * t * (3.0 - 2.0 * t); }

// [a]x: [a]x v = a x v (columns a x e_i).
mat3 field_skew(vec3 a) { return mat3(0.0, a.z, -a.y, -a.z, 0.0, a.x, a.y, -a.x, 0.0); }
// Rot(a, phi) - I (Rodrigues): exactly zero at phi = 0.
mat3 field_rot_minus_identity(vec3 a, float phi) {
  mat3 k = field_skew(a);
  return sin(phi) * k + (1.0 - cos(phi)) * (k * k);
}

// Turn layer l with weight w and drive angles ang on the point d with Jacobian J (composition). As the
// CPU's float kernel: beyond the falloff nothing changes (bit for bit), inside the box sigma = w.
void field_turn(int l, float w, vec2 ang, inout vec3 d, inout mat3 J) {
  vec4 t0 = field_layer_texel(8 * l), t1 = field_layer_texel(8 * l + 1), t2 = field_layer_texel(8 * l + 2);
  vec4 t3 = field_layer_texel(8 * l + 3), t4 = field_layer_texel(8 * l + 4);
  vec3 x = d, c = x - t3.xyz;
  vec3 q = vec3(dot(t0.xyz, c), dot(t1.xyz, c), dot(t2.xyz, c));  // F (x - centre)
  vec3 e = max(abs(q) - t4.xyz, vec3(0.0));
  float d2 = dot(e, e);
  if (d2 >= t3.w) return;  // s = 0: T = identity, DT = I
  vec4 t5 = field_layer_texel(8 * l + 5), t6 = field_layer_texel(8 * l + 6);
  vec3 pivot = vec3(t0.w, t1.w, t2.w), axis_a = t5.xyz, axis_b = t6.xyz;
  bool fixed_axis = t6.w != 0.0;
  float inv_f = t4.w;
  float t = d2 == 0.0 ? 0.0 : sqrt(d2) * inv_f;
  float sig = d2 == 0.0 ? w : w * (1.0 - field_smooth(t));
  mat3 I = mat3(1.0), rmi, dr;
  if (fixed_axis) {
    rmi = field_rot_minus_identity(axis_a, sig * ang.x);
    dr = ang.x * field_skew(axis_a) * (I + rmi);
  } else {
    mat3 ry = field_rot_minus_identity(axis_a, sig * ang.x);
    mat3 rp = field_rot_minus_identity(axis_b, sig * ang.y);
    rmi = ry + rp + ry * rp;
    dr = ang.x * field_skew(axis_a) * (I + rmi) + ang.y * (I + ry) * field_skew(axis_b) * (I + rp);
  }
  vec3 r = x - pivot;
  mat3 dt = I + rmi;
  if (d2 > 0.0) {  // the shell: w grad s = w F^T g, g_i = -6 (1 - t) sign(q_i) e_i / f^2
    vec3 g = (-6.0 * (1.0 - t) * inv_f * inv_f) * vec3(q.x < 0.0 ? -e.x : e.x, q.y < 0.0 ? -e.y : e.y,
                                                     q.z < 0.0 ? -e.z : e.z);
    vec3 grad = w * (g.x * t0.xyz + g.y * t1.xyz + g.z * t2.xyz);
    dt += outerProduct(dr * r, grad);
  }
  d = x + rmi * r;
  J = dt * J;
}

// The acting layers a0 <= a < a1 (indices into u_field_active) applied to p, and their Jacobian J:
// field_eval below for all of them; the web player's character runs each layer group (layers with one
// authoring pose and anchor, anamorph/apply/character_field.h) as its own range.
vec3 field_eval_range(vec3 p, int a0, int a1, out mat3 J) {
  vec3 d = p;
  J = mat3(1.0);
  for (int a = a0; a < a1; ++a) {
    int l = u_field_active[a >> 2][a & 3];
    float blend = u_field_weight[a >> 2][a & 3];
    vec4 t5 = field_layer_texel(8 * l + 5);
    if (t5.w == 3.0) {  // a turn layer
      vec4 tv = u_field_turn[a >> 1];
      field_turn(l, blend, (a & 1) == 0 ? tv.xy : tv.zw, d, J);
      continue;
    }
    vec4 t0 = field_layer_texel(8 * l), t1 = field_layer_texel(8 * l + 1), t2 = field_layer_texel(8 * l + 2),
         t3 = field_layer_texel(8 * l + 3);
    vec3 r0 = t0.xyz, r1 = t1.xyz, r2 = t2.xyz;  // rows of R (world -> camera)
    float fx = t0.w, fy = t1.w, cx = t2.w, cy = t3.w;
    vec3 src = u_field_vdg != 0 ? p : d;
    float z = dot(r2, src) + t3.z;
    float min_depth = t5.y, inv_clip = t5.z;
    if (!(z > min_depth)) continue;  // g = g' = 0: the identity
    // Depth gate: the camera clip's ramp, then the optional range (hard or smooth).
    float tc = clamp((z - min_depth) * inv_clip, 0.0, 1.0);
    float g = field_smooth(tc), dgz = 6.0 * tc * (1.0 - tc) * inv_clip;
    if (t5.w == 1.0) {
      vec4 t6 = field_layer_texel(8 * l + 6);
      float gr = (z >= t6.x && z <= t6.y) ? 1.0 : 0.0;
      dgz *= gr;
      g *= gr;
    } else if (t5.w == 2.0) {
      vec4 t6 = field_layer_texel(8 * l + 6);
      float inv_rf = field_layer_texel(8 * l + 7).x;
      float sa = clamp((z - t6.z) * inv_rf, 0.0, 1.0), sc = clamp((t6.w - z) * inv_rf, 0.0, 1.0);
      float s1 = field_smooth(sa), s2 = field_smooth(sc);
      float dgr = (6.0 * sa * (1.0 - sa) * s2 - s1 * 6.0 * sc * (1.0 - sc)) * inv_rf;
      dgz = dgz * s1 * s2 + g * dgr;
      g *= s1 * s2;
    }
    if (g == 0.0 && dgz == 0.0) continue;
    float iz = 1.0 / z;
    vec2 q = vec2(fx * (dot(r0, src) + t3.x) * iz + cx, fy * (dot(r1, src) + t3.y) * iz + cy);
    vec2 du;
    vec4 A;
    field_warp(l, q, du, A);
    // Camera-space Phi - p = z*K^-1(u - q), in the depth plane; to world by R^T.
    float ddx = z * du.x / fx, ddy = z * du.y / fy;
    d += (blend * g) * (ddx * r0 + ddy * r1);
    // E = rows x, y of DPhi_g - I in camera space (row z is 0); DPhi_g,world - I = R^T[E; 0]R.
    vec2 qc = q - vec2(cx, cy), uc = du + qc;
    float e00 = g * (A.x - 1.0), e01 = g * A.y * fy / fx;
    float e02 = g * (uc.x - A.x * qc.x - A.y * qc.y) / fx + ddx * dgz;
    float e10 = g * A.z * fx / fy, e11 = g * (A.w - 1.0);
    float e12 = g * (uc.y - A.z * qc.x - A.w * qc.y) / fy + ddy * dgz;
    vec3 f0 = blend * (e00 * r0 + e01 * r1 + e02 * r2);
    vec3 f1 = blend * (e10 * r0 + e11 * r1 + e12 * r2);
    mat3 M = outerProduct(r0, f0) + outerProduct(r1, f1);  // B_k (DPhi_k - I), world
    if (u_field_vdg != 0)
      J += M;
    else
      J += M * J;
  }
  return d;
}

// f_v(p) and its Jacobian J (world units).
vec3 field_eval(vec3 p, out mat3 J) { return field_eval_range(p, 0, u_field_count, J); }

// ---- the rotation part of J (as SplatDeformer: Newton polar iteration, an SVD-like branch for folds)

// The closest rotation to J from the eigenvectors of J^TJ (Jacobi sweeps), for det J <= 0 or a nearly
// singular J: R = u1v1^T + u2v2^T + (u1xu2)(v1xv2)^T with the two largest singular pairs, which is
// U*diag(1, 1, +-1)*V^T of the SVD (the CPU's polar_rotation_float fallback).
void field_jacobi(inout mat3 S, inout mat3 V, int p, int q) {
  float spq = S[q][p];
  if (abs(spq) < 1e-30) return;
  float tau = (S[q][q] - S[p][p]) / (2.0 * spq);
  float t = (tau >= 0.0 ? 1.0 : -1.0) / (abs(tau) + sqrt(1.0 + tau * tau));
  float c = inversesqrt(1.0 + t * t), s = t * c;
  mat3 G = mat3(1.0);
  G[p][p] = c;
  G[q][q] = c;
  G[q][p] = s;   // row p, column q
  G[p][q] = -s;  // row q, column p
  S = transpose(G) * S * G;
  V = V * G;
}

mat3 field_rotation_svd(mat3 J) {
  mat3 S = transpose(J) * J, V = mat3(1.0);
  for (int sweep = 0; sweep < 10; ++sweep) {
    field_jacobi(S, V, 0, 1);
    field_jacobi(S, V, 0, 2);
    field_jacobi(S, V, 1, 2);
  }
  int i1 = 0;
  if (S[1][1] > S[i1][i1]) i1 = 1;
  if (S[2][2] > S[i1][i1]) i1 = 2;
  int i2 = i1 == 0 ? 1 : 0;
  for (int k = 0; k < 3; ++k)
    if (k != i1 && S[k][k] > S[i2][i2]) i2 = k;
  vec3 v1 = V[i1], v2 = V[i2];
  vec3 u1 = J * v1;
  if (!(dot(u1, u1) > 1e-30)) return mat3(1.0);
  u1 = normalize(u1);
  vec3 u2 = J * v2;
  u2 -= dot(u2, u1) * u1;
  if (!(dot(u2, u2) > 1e-30)) {  // rank 1: any unit vector orthogonal to u1
    u2 = abs(u1.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    u2 = normalize(u2 - dot(u2, u1) * u1);
  } else {
    u2 = normalize(u2);
  }
  return outerProduct(u1, v1) + outerProduct(u2, v2) + outerProduct(cross(u1, u2), cross(v1, v2));
}

// The rotation of the polar decomposition J = R*S: scaled Newton X <- (g X + X^-T / g) / 2.
mat3 field_polar_rotation(mat3 J) {
  // Rows of X (GLSL matrices are column-major: work on the transpose).
  mat3 X = transpose(J);
  float n2 = dot(X[0], X[0]) + dot(X[1], X[1]) + dot(X[2], X[2]);
  float scale2 = n2 / 3.0;
  float det = dot(X[0], cross(X[1], X[2]));
  if (!(det > 1e-9 * scale2 * sqrt(scale2))) return field_rotation_svd(J);
  for (int it = 0; it < 16; ++it) {
    mat3 C = mat3(cross(X[1], X[2]), cross(X[2], X[0]), cross(X[0], X[1]));  // rows of cof(X)
    det = dot(X[0], C[0]);
    float cn = dot(C[0], C[0]) + dot(C[1], C[1]) + dot(C[2], C[2]);
    float xn = dot(X[0], X[0]) + dot(X[1], X[1]) + dot(X[2], X[2]);
    float gam = sqrt(sqrt(cn / (xn * det * det)));
    float ca = 0.5 * gam, cb = 0.5 / (gam * det);
    mat3 N = mat3(ca * X[0] + cb * C[0], ca * X[1] + cb * C[1], ca * X[2] + cb * C[2]);
    vec3 ch = max(max(abs(N[0] - X[0]), abs(N[1] - X[1])), abs(N[2] - X[2]));
    X = N;
    if (max(max(ch.x, ch.y), ch.z) < 1e-4) break;
  }
  return transpose(X);
}

// Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method).
vec4 field_quaternion(mat3 R) {
  // r_ij = R[j][i]
  float r00 = R[0][0], r11 = R[1][1], r22 = R[2][2];
  float r01 = R[1][0], r02 = R[2][0], r10 = R[0][1], r12 = R[2][1], r20 = R[0][2], r21 = R[1][2];
  float t = r00 + r11 + r22;
  vec4 q;
  if (t >= r00 && t >= r11 && t >= r22) {
    float s = 2.0 * sqrt(max(1.0 + t, 1e-12));
    q = vec4(0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s);
  } else if (r00 >= r11 && r00 >= r22) {
    float s = 2.0 * sqrt(max(1.0 + r00 - r11 - r22, 1e-12));
    q = vec4((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s);
  } else if (r11 >= r22) {
    float s = 2.0 * sqrt(max(1.0 + r11 - r00 - r22, 1e-12));
    q = vec4((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s);
  } else {
    float s = 2.0 * sqrt(max(1.0 + r22 - r00 - r11, 1e-12));
    q = vec4((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s);
  }
  return (q.x < 0.0 ? -1.0 : 1.0) * normalize(q);
}

// A normal n carried by the field: cof(J) n = det(J) J^-T n, by cross products of J's columns (no
// division, as deform_mesh), normalised; where that is zero (a degenerate J) the zero vector.
vec3 field_normal(mat3 J, vec3 n) {
  mat3 cof = mat3(cross(J[1], J[2]), cross(J[2], J[0]), cross(J[0], J[1]));
  vec3 m = cof * n;
  float len = length(m);
  return len > 0.0 ? m / len : m;
}

#ifdef ANAMORPH_FIELD_SPLATS
in vec3 a_position;  // rest centre, world
in vec3 a_cov_a;     // rest S: xx xy xz
in vec3 a_cov_b;     //         yy yz zz
out vec3 v_position;
out float v_cov[6];  // S' = JSJ^T: xx xy xz yy yz zz
out vec4 v_rotation;
void main() {
  mat3 J;
  v_position = field_eval(a_position, J);
  mat3 S = mat3(a_cov_a.x, a_cov_a.y, a_cov_a.z, a_cov_a.y, a_cov_b.x, a_cov_b.y, a_cov_a.z, a_cov_b.y, a_cov_b.z);
  mat3 C = J * S * transpose(J);
  v_cov[0] = C[0][0];
  v_cov[1] = C[1][0];
  v_cov[2] = C[2][0];
  v_cov[3] = C[1][1];
  v_cov[4] = C[2][1];
  v_cov[5] = C[2][2];
  v_rotation = u_field_count > 0 ? field_quaternion(field_polar_rotation(J)) : vec4(1.0, 0.0, 0.0, 0.0);
  gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
#endif

#ifdef ANAMORPH_FIELD_MESH
in vec3 a_position;
in vec3 a_normal;
out vec3 v_position;
out vec3 v_normal;
void main() {
  mat3 J;
  v_position = field_eval(a_position, J);
  v_normal = field_normal(J, a_normal);
  gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
#endif

#ifdef ANAMORPH_FIELD_CHARACTER
// A character's mesh in bind space (CharacterMeshDeformer's float path on the GPU). Per layer group g
// (u_char_group[g]: its acting layers [x, y) of u_field_active, z = 1 where S_g = I on this mesh) with
// S_g = sum_k w_k K_j(t_g) = [L_g | c_g], the vertex's blended skinning transform at the group's
// authoring pose:  D_0 = p,  D_g = S_g^-1 f_g(S_g D_{g-1}),  x = S(t) D_n,
// J = A(t) prod_g L_g^-1 Df_g L_g, the normal cof(J) n. f_g is field_eval_range over the group's layers
// (weighed on the CPU at the view as the group's anchor sees it). A vertex whose S_g is singular is
// left alone by that group; an unskinned mesh (u_char_skinned = 0) is neither conjugated nor posed.
uniform highp sampler2D u_char_pose;  // RGBA32F: row 0 K_j(t) now, row 1 + g K_j(t_g); texel 3j + r = row r
uniform int u_char_skinned;
uniform int u_char_groups;
uniform ivec4 u_char_group[16];
in vec3 a_position;
in vec3 a_normal;
in ivec4 a_joints0;
in ivec4 a_joints1;
in vec4 a_weights0;
in vec4 a_weights1;
out vec3 v_position;
out vec3 v_normal;

// The blended transform of this vertex at pose row `row`: L (linear part) and c (translation).
void char_blend(int row, out mat3 L, out vec3 c) {
  vec4 r0 = vec4(0.0), r1 = vec4(0.0), r2 = vec4(0.0);
  for (int k = 0; k < 8; ++k) {
    float w = k < 4 ? a_weights0[k] : a_weights1[k - 4];
    if (w == 0.0) continue;
    int j = k < 4 ? a_joints0[k] : a_joints1[k - 4];
    r0 += w * texelFetch(u_char_pose, ivec2(3 * j, row), 0);
    r1 += w * texelFetch(u_char_pose, ivec2(3 * j + 1, row), 0);
    r2 += w * texelFetch(u_char_pose, ivec2(3 * j + 2, row), 0);
  }
  L = mat3(r0.x, r1.x, r2.x, r0.y, r1.y, r2.y, r0.z, r1.z, r2.z);
  c = vec3(r0.w, r1.w, r2.w);
}

void main() {
  vec3 d = a_position;
  mat3 J = mat3(1.0);
  bool moved = false;
  for (int g = 0; g < u_char_groups; ++g) {
    ivec4 gr = u_char_group[g];
    if (gr.x >= gr.y) continue;
    mat3 L = mat3(1.0);
    vec3 c = vec3(0.0);
    bool conj = u_char_skinned != 0 && gr.z == 0;
    if (conj) {
      char_blend(1 + g, L, c);
      if (!(abs(determinant(L)) >= 1e-12)) continue;
    }
    mat3 Jf;
    vec3 f = field_eval_range(conj ? L * d + c : d, gr.x, gr.y, Jf);
    if (conj) {
      mat3 Li = inverse(L);
      d = Li * (f - c);
      J = Li * Jf * L * J;
    } else {
      d = f;
      J = Jf * J;
    }
    moved = true;
  }
  vec3 n = a_normal;
  if (u_char_skinned != 0) {
    mat3 A;
    vec3 t;
    char_blend(0, A, t);
    d = A * d + t;
    J = A * J;
    moved = true;
  }
  v_position = d;
  v_normal = moved ? field_normal(J, n) : n;
  gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
#endif
