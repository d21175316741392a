// The GPU field pass: field.glsl through transform feedback (see anamorph/render/gpu_field.h).
#include "anamorph/render/gpu_field.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/render/field_shader.h"
#include "gl_util.h"

namespace anamorph {

struct GpuField::Impl {
  gl::Program splats, mesh;
  gl::Texture layers, uints, tri_rest, tri_map;
  int width_log2 = 12, width = 4096;
  int tri_rows = 0;
  size_t layer_count = 0;
  // The view's uniforms.
  int count = 0, vdg = 0;
  std::array<GLint, kFieldGpuMaxActive> active{};
  std::array<GLfloat, kFieldGpuMaxActive> weight{};
  std::array<GLfloat, 2 * kFieldGpuMaxActive> turn{};  // drive angles, 2 per acting layer
  // Splats: rest inputs and outputs; mesh points: inputs and outputs.
  gl::VertexArray splat_vao, mesh_vao;
  gl::GrowingBuffer in_pos, in_cov, out_pos, out_cov, out_rot;
  gl::GrowingBuffer mesh_in_pos, mesh_in_nrm, mesh_out_pos, mesh_out_nrm;
  size_t n = 0;
  GLint max_texture = 0;
  // A 1×1 framebuffer bound during the pass: drawing needs a complete one even with rasterisation
  // discarded, and a surfaceless context has no default framebuffer.
  gl::Framebuffer fbo;
  gl::Texture fbo_color;
  bool timing = false;
  double last_ms = 0;
  // Characters: the program (compiled on first use), the joints' texture, the uploaded bind meshes.
  struct CharacterMesh {
    gl::VertexArray vao;
    gl::GrowingBuffer pos, nrm, joints, weights, out_pos, out_nrm;
    size_t n = 0;
    bool skinned = false;
  };
  gl::Program character;
  gl::Texture char_pose;
  int char_joints = 0, char_groups = 0, char_width = 0, char_rows = 0;
  std::vector<std::unique_ptr<CharacterMesh>> char_meshes;

  void bind_tables(GLuint program) const;
  void set_uniforms(GLuint program) const;
  void run(GLuint program, GLuint vao, size_t count_points, std::initializer_list<GLuint> outputs,
           std::initializer_list<size_t> bytes_per_point);
};

namespace {

void delete_query(GLuint id) { glDeleteQueries(1, &id); }

gl::Texture make_table(GLenum internal, int width, int rows) {
  gl::Texture t = gl::make_texture(GL_TEXTURE_2D);
  glTextureStorage2D(t.get(), 1, internal, width, std::max(rows, 1));
  glTextureParameteri(t.get(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(t.get(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  return t;
}

}  // namespace

void GpuField::Impl::bind_tables(GLuint program) const {
  glUseProgram(program);
  const GLuint tex[4] = {layers.get(), uints.get(), tri_rest.get(), tri_map.get()};
  for (int i = 0; i < 4; ++i) glBindTextureUnit(static_cast<GLuint>(i), tex[i]);
}

void GpuField::Impl::set_uniforms(GLuint p) const {
  const char* names[4] = {"u_field_layers", "u_field_uints", "u_field_tri_rest", "u_field_tri_map"};
  for (int i = 0; i < 4; ++i) glProgramUniform1i(p, glGetUniformLocation(p, names[i]), i);
  glProgramUniform1i(p, glGetUniformLocation(p, "u_field_width_log2"), width_log2);
  glProgramUniform1i(p, glGetUniformLocation(p, "u_field_count"), count);
  glProgramUniform1i(p, glGetUniformLocation(p, "u_field_vdg"), vdg);
  glProgramUniform4iv(p, glGetUniformLocation(p, "u_field_active"), kFieldGpuMaxActive / 4, active.data());
  glProgramUniform4fv(p, glGetUniformLocation(p, "u_field_weight"), kFieldGpuMaxActive / 4, weight.data());
  glProgramUniform4fv(p, glGetUniformLocation(p, "u_field_turn"), kFieldGpuMaxActive / 2, turn.data());
}

void GpuField::Impl::run(GLuint program, GLuint vao, size_t points, std::initializer_list<GLuint> outputs,
                         std::initializer_list<size_t> bytes) {
  set_uniforms(program);
  bind_tables(program);
  GLint prev_fbo = 0;
  glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &prev_fbo);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, fbo.get());
  glBindVertexArray(vao);
  GLuint i = 0;
  auto b = bytes.begin();
  for (GLuint buf : outputs) {
    glBindBufferRange(GL_TRANSFORM_FEEDBACK_BUFFER, i++, buf, 0, static_cast<GLsizeiptr>(points * *b++));
  }
  GLuint query = 0;
  if (timing) {
    glGenQueries(1, &query);
    glBeginQuery(GL_TIME_ELAPSED, query);
  }
  glEnable(GL_RASTERIZER_DISCARD);
  glBeginTransformFeedback(GL_POINTS);
  glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(points));
  glEndTransformFeedback();
  glDisable(GL_RASTERIZER_DISCARD);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(prev_fbo));
  for (GLuint k = 0; k < i; ++k) glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, k, 0);
  glBindVertexArray(0);
  if (timing) {
    glEndQuery(GL_TIME_ELAPSED);
    GLuint64 ns = 0;
    glGetQueryObjectui64v(query, GL_QUERY_RESULT, &ns);
    delete_query(query);
    last_ms = static_cast<double>(ns) * 1e-6;
  }
  gl::check_error("GPU field pass");
}

GpuField::GpuField() : impl_(std::make_unique<Impl>()) {
  if (epoxy_gl_version() < 45) throw Error("GpuField: needs a current OpenGL 4.5 context");
  const std::string fs = field_null_fragment_shader(ShaderTarget::kGl450);
  const std::string vs_splats = field_vertex_shader(ShaderTarget::kGl450, FieldEntry::kSplats);
  const std::string vs_mesh = field_vertex_shader(ShaderTarget::kGl450, FieldEntry::kMesh);
  impl_->splats =
      gl::make_feedback_program("field splats", vs_splats.c_str(), fs.c_str(),
                                {"a_position", "a_cov_a", "a_cov_b"}, {"v_position", "v_cov", "v_rotation"});
  impl_->mesh = gl::make_feedback_program("field mesh", vs_mesh.c_str(), fs.c_str(),
                                          {"a_position", "a_normal"}, {"v_position", "v_normal"});
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &impl_->max_texture);
  impl_->splat_vao = gl::make_vertex_array();
  impl_->mesh_vao = gl::make_vertex_array();
  GLuint fb = 0;
  glCreateFramebuffers(1, &fb);
  impl_->fbo = gl::Framebuffer(fb);
  impl_->fbo_color = make_table(GL_RGBA8, 1, 1);
  glNamedFramebufferTexture(fb, GL_COLOR_ATTACHMENT0, impl_->fbo_color.get(), 0);
  set_field(pack_field_gpu(DeformationField{}, {.width = 64}));
}

GpuField::~GpuField() = default;

void GpuField::set_field(const FieldGpuData& d) {
  Impl& m = *impl_;
  const std::pair<const char*, int> rows[3] = {
      {"layers", d.layer_rows()}, {"uints", d.uint_rows()}, {"triangles", d.tri_rows()}};
  for (const auto& [name, r] : rows)
    if (r > m.max_texture || d.width > m.max_texture)
      throw InputError("GPU field: the " + std::string(name) + " table needs " + std::to_string(d.width) +
                       "x" + std::to_string(r) + " texels, above this GL's GL_MAX_TEXTURE_SIZE " +
                       std::to_string(m.max_texture));
  m.width = d.width;
  m.width_log2 = d.width_log2;
  m.layer_count = d.layer_count();
  m.tri_rows = d.tri_rows();
  m.layers = make_table(GL_RGBA32F, d.width, d.layer_rows());
  m.uints = make_table(GL_R32UI, d.width, d.uint_rows());
  m.tri_rest = make_table(GL_RGBA32F, d.width, d.tri_rows());
  m.tri_map = make_table(GL_RGBA32F, d.width, d.tri_rows());
  glTextureSubImage2D(m.layers.get(), 0, 0, 0, d.width, d.layer_rows(), GL_RGBA, GL_FLOAT, d.layers.data());
  glTextureSubImage2D(m.uints.get(), 0, 0, 0, d.width, d.uint_rows(), GL_RED_INTEGER, GL_UNSIGNED_INT,
                      d.uints.data());
  glTextureSubImage2D(m.tri_rest.get(), 0, 0, 0, d.width, d.tri_rows(), GL_RGBA, GL_FLOAT, d.tri_rest.data());
  glTextureSubImage2D(m.tri_map.get(), 0, 0, 0, d.width, d.tri_rows(), GL_RGBA, GL_FLOAT, d.tri_map.data());
  m.count = 0;  // the old view may name layers this field lacks
  gl::check_error("GpuField::set_field");
}

void GpuField::update_layer_maps(const FieldGpuData& d, std::pair<int, int> rows) {
  Impl& m = *impl_;
  if (d.width != m.width || d.tri_rows() != m.tri_rows || rows.first < 0 || rows.second < rows.first ||
      rows.second >= m.tri_rows)
    throw InputError("GpuField::update_layer_maps: rows " + std::to_string(rows.first) + ".." +
                     std::to_string(rows.second) +
                     " do not fit the uploaded field (re-upload it with set_field)");
  const size_t offset = static_cast<size_t>(rows.first) * 4 * static_cast<size_t>(d.width);
  glTextureSubImage2D(m.tri_map.get(), 0, 0, rows.first, d.width, rows.second - rows.first + 1, GL_RGBA,
                      GL_FLOAT, d.tri_map.data() + offset);
  gl::check_error("GpuField::update_layer_maps");
}

void GpuField::set_view(const FieldGpuView& v) {
  Impl& m = *impl_;
  if (v.layers.size() != v.weights.size() || v.layers.size() > static_cast<size_t>(kFieldGpuMaxActive) ||
      (!v.turn.empty() && v.turn.size() != 2 * v.layers.size()))
    throw InputError("GpuField::set_view: " + std::to_string(v.layers.size()) + " layers, " +
                     std::to_string(v.weights.size()) + " weights, " + std::to_string(v.turn.size()) +
                     " turn angles (at most " + std::to_string(kFieldGpuMaxActive) +
                     " layers, 2 angles each or none)");
  for (int l : v.layers)
    if (l < 0 || static_cast<size_t>(l) >= m.layer_count)
      throw InputError("GpuField::set_view: layer " + std::to_string(l) + " is not in the uploaded field (" +
                       std::to_string(m.layer_count) + " layers)");
  m.count = static_cast<int>(v.layers.size());
  m.vdg = v.vdg ? 1 : 0;
  m.active.fill(0);
  m.weight.fill(0.f);
  std::copy(v.layers.begin(), v.layers.end(), m.active.begin());
  std::copy(v.weights.begin(), v.weights.end(), m.weight.begin());
  m.turn.fill(0.f);
  std::copy(v.turn.begin(), v.turn.end(), m.turn.begin());
}

void GpuField::set_splats(const float* positions, const float* cov6, size_t n) {
  Impl& m = *impl_;
  if (n > 0 && (!positions || !cov6))
    throw InputError("GpuField::set_splats: null arrays for " + std::to_string(n) + " splats");
  m.n = n;
  m.in_pos.upload(positions, 12 * n);
  m.in_cov.upload(cov6, 24 * n);
  m.out_pos.upload(nullptr, 12 * n);
  m.out_cov.upload(nullptr, 24 * n);
  m.out_rot.upload(nullptr, 16 * n);
  const GLuint vao = m.splat_vao.get();
  glVertexArrayVertexBuffer(vao, 0, m.in_pos.get(), 0, 12);
  glVertexArrayVertexBuffer(vao, 1, m.in_cov.get(), 0, 24);
  for (GLuint a = 0; a < 3; ++a) {
    glEnableVertexArrayAttrib(vao, a);
    glVertexArrayAttribFormat(vao, a, 3, GL_FLOAT, GL_FALSE, a == 2 ? 12 : 0);
    glVertexArrayAttribBinding(vao, a, a == 0 ? 0 : 1);
  }
  gl::check_error("GpuField::set_splats");
}

size_t GpuField::splat_count() const { return impl_->n; }

void GpuField::deform_splats() {
  Impl& m = *impl_;
  if (m.n == 0) return;
  m.run(m.splats.get(), m.splat_vao.get(), m.n, {m.out_pos.get(), m.out_cov.get(), m.out_rot.get()},
        {12, 24, 16});
}

unsigned int GpuField::positions_buffer() const { return impl_->out_pos.get(); }
unsigned int GpuField::covariances_buffer() const { return impl_->out_cov.get(); }
unsigned int GpuField::rotations_buffer() const { return impl_->out_rot.get(); }

void GpuField::read_splats(float* positions, float* cov6, float* rotations) const {
  const Impl& m = *impl_;
  if (m.n == 0) return;
  if (positions) glGetNamedBufferSubData(m.out_pos.get(), 0, static_cast<GLsizeiptr>(12 * m.n), positions);
  if (cov6) glGetNamedBufferSubData(m.out_cov.get(), 0, static_cast<GLsizeiptr>(24 * m.n), cov6);
  if (rotations) glGetNamedBufferSubData(m.out_rot.get(), 0, static_cast<GLsizeiptr>(16 * m.n), rotations);
  gl::check_error("GpuField::read_splats");
}

void GpuField::deform_points(const float* positions, const float* normals, size_t n, float* out_positions,
                             float* out_normals) {
  Impl& m = *impl_;
  if (n == 0) return;
  if (!positions || !out_positions)
    throw InputError("GpuField::deform_points: null arrays for " + std::to_string(n) + " points");
  m.mesh_in_pos.upload(positions, 12 * n);
  if (normals) {
    m.mesh_in_nrm.upload(normals, 12 * n);
  } else {
    const std::vector<float> zero(3 * n, 0.f);
    m.mesh_in_nrm.upload(zero.data(), 12 * n);
  }
  m.mesh_out_pos.upload(nullptr, 12 * n);
  m.mesh_out_nrm.upload(nullptr, 12 * n);
  const GLuint vao = m.mesh_vao.get();
  glVertexArrayVertexBuffer(vao, 0, m.mesh_in_pos.get(), 0, 12);
  glVertexArrayVertexBuffer(vao, 1, m.mesh_in_nrm.get(), 0, 12);
  for (GLuint a = 0; a < 2; ++a) {
    glEnableVertexArrayAttrib(vao, a);
    glVertexArrayAttribFormat(vao, a, 3, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribBinding(vao, a, a);
  }
  m.run(m.mesh.get(), vao, n, {m.mesh_out_pos.get(), m.mesh_out_nrm.get()}, {12, 12});
  glGetNamedBufferSubData(m.mesh_out_pos.get(), 0, static_cast<GLsizeiptr>(12 * n), out_positions);
  if (out_normals)
    glGetNamedBufferSubData(m.mesh_out_nrm.get(), 0, static_cast<GLsizeiptr>(12 * n), out_normals);
  gl::check_error("GpuField::deform_points");
}

size_t GpuField::add_character_mesh(const float* positions, const float* normals, const int* joints,
                                    const float* weights, size_t n) {
  Impl& m = *impl_;
  if (n > 0 && !positions)
    throw InputError("GpuField::add_character_mesh: null positions for " + std::to_string(n) + " vertices");
  if ((joints == nullptr) != (weights == nullptr))
    throw InputError("GpuField::add_character_mesh: joints and weights go together");
  if (m.character.get() == 0) {
    const std::string fs = field_null_fragment_shader(ShaderTarget::kGl450);
    const std::string vs = field_vertex_shader(ShaderTarget::kGl450, FieldEntry::kCharacter);
    m.character = gl::make_feedback_program(
        "field character", vs.c_str(), fs.c_str(),
        {"a_position", "a_normal", "a_joints0", "a_joints1", "a_weights0", "a_weights1"},
        {"v_position", "v_normal"});
  }
  auto mesh = std::make_unique<Impl::CharacterMesh>();
  mesh->n = n;
  mesh->skinned = joints != nullptr;
  const size_t bytes = std::max<size_t>(n, 1);
  const std::vector<float> zero3(3 * bytes, 0.f);
  const std::vector<int> zero8(8 * bytes, 0);
  mesh->pos.upload(n > 0 ? positions : zero3.data(), 12 * bytes);
  mesh->nrm.upload(normals && n > 0 ? normals : zero3.data(), 12 * bytes);
  mesh->joints.upload(joints && n > 0 ? static_cast<const void*>(joints) : zero8.data(), 32 * bytes);
  mesh->weights.upload(weights && n > 0 ? static_cast<const void*>(weights) : zero8.data(), 32 * bytes);
  mesh->out_pos.upload(nullptr, 12 * bytes);
  mesh->out_nrm.upload(nullptr, 12 * bytes);
  mesh->vao = gl::make_vertex_array();
  const GLuint vao = mesh->vao.get();
  glVertexArrayVertexBuffer(vao, 0, mesh->pos.get(), 0, 12);
  glVertexArrayVertexBuffer(vao, 1, mesh->nrm.get(), 0, 12);
  glVertexArrayVertexBuffer(vao, 2, mesh->joints.get(), 0, 32);
  glVertexArrayVertexBuffer(vao, 3, mesh->weights.get(), 0, 32);
  for (GLuint a = 0; a < 6; ++a) glEnableVertexArrayAttrib(vao, a);
  glVertexArrayAttribFormat(vao, 0, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribFormat(vao, 1, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribIFormat(vao, 2, 4, GL_INT, 0);
  glVertexArrayAttribIFormat(vao, 3, 4, GL_INT, 16);
  glVertexArrayAttribFormat(vao, 4, 4, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribFormat(vao, 5, 4, GL_FLOAT, GL_FALSE, 16);
  const GLuint binding[6] = {0, 1, 2, 2, 3, 3};
  for (GLuint a = 0; a < 6; ++a) glVertexArrayAttribBinding(vao, a, binding[a]);
  gl::check_error("GpuField::add_character_mesh");
  m.char_meshes.push_back(std::move(mesh));
  return m.char_meshes.size() - 1;
}

void GpuField::set_character_pose(int joints, const float* now, const std::vector<const float*>& groups) {
  Impl& m = *impl_;
  if (groups.size() > static_cast<size_t>(kGpuCharacterMaxGroups))
    throw InputError(
        "GPU field: the character has " + std::to_string(groups.size()) +
        " layer groups (layers with one authoring pose and anchor); the GPU pass takes at most " +
        std::to_string(kGpuCharacterMaxGroups) + " (use --field cpu)");
  if (joints < 0 || 3 * static_cast<int64_t>(joints) > m.max_texture)
    throw InputError("GPU field: the character has " + std::to_string(joints) +
                     " joints; this GL's GL_MAX_TEXTURE_SIZE " + std::to_string(m.max_texture) +
                     " holds at most " + std::to_string(m.max_texture / 3) + " (use --field cpu)");
  if (!now) throw InputError("GpuField::set_character_pose: no skinning matrices for now");
  for (const float* g : groups)
    if (!g) throw InputError("GpuField::set_character_pose: a group without skinning matrices");
  const int width = std::max(3 * joints, 1), rows = 1 + static_cast<int>(groups.size());
  if (m.char_pose.get() == 0 || width != m.char_width || rows != m.char_rows) {
    m.char_pose = make_table(GL_RGBA32F, width, rows);
    m.char_width = width;
    m.char_rows = rows;
  }
  if (joints > 0) {
    glTextureSubImage2D(m.char_pose.get(), 0, 0, 0, 3 * joints, 1, GL_RGBA, GL_FLOAT, now);
    for (size_t g = 0; g < groups.size(); ++g)
      glTextureSubImage2D(m.char_pose.get(), 0, 0, static_cast<GLint>(1 + g), 3 * joints, 1, GL_RGBA,
                          GL_FLOAT, groups[g]);
  }
  m.char_joints = joints;
  m.char_groups = static_cast<int>(groups.size());
  gl::check_error("GpuField::set_character_pose");
}

void GpuField::deform_character(size_t id, const std::vector<std::pair<int, int>>& ranges,
                                const std::vector<char>& identity, float* out_positions, float* out_normals) {
  Impl& m = *impl_;
  if (id >= m.char_meshes.size())
    throw InputError("GpuField::deform_character: no character mesh " + std::to_string(id));
  if (m.char_pose.get() == 0) throw InputError("GpuField::deform_character: no pose (set_character_pose)");
  if (ranges.size() != static_cast<size_t>(m.char_groups) || identity.size() != ranges.size())
    throw InputError("GpuField::deform_character: " + std::to_string(ranges.size()) + " ranges and " +
                     std::to_string(identity.size()) + " identity flags for " +
                     std::to_string(m.char_groups) + " groups");
  for (const auto& [a, b] : ranges)
    if (a < 0 || b < a || b > m.count)
      throw InputError("GpuField::deform_character: layers " + std::to_string(a) + ".." + std::to_string(b) +
                       " are not in the view's " + std::to_string(m.count));
  Impl::CharacterMesh& mesh = *m.char_meshes[id];
  if (mesh.n == 0) return;
  if (!out_positions) throw InputError("GpuField::deform_character: null output");
  const GLuint p = m.character.get();
  std::array<GLint, 4 * kGpuCharacterMaxGroups> group{};
  for (size_t g = 0; g < ranges.size(); ++g) {
    group[4 * g] = ranges[g].first;
    group[4 * g + 1] = ranges[g].second;
    group[4 * g + 2] = identity[g] != 0 ? 1 : 0;
  }
  glProgramUniform1i(p, glGetUniformLocation(p, "u_char_pose"), 4);
  glProgramUniform1i(p, glGetUniformLocation(p, "u_char_skinned"), mesh.skinned ? 1 : 0);
  glProgramUniform1i(p, glGetUniformLocation(p, "u_char_groups"), m.char_groups);
  glProgramUniform4iv(p, glGetUniformLocation(p, "u_char_group"), kGpuCharacterMaxGroups, group.data());
  glBindTextureUnit(4, m.char_pose.get());
  m.run(p, mesh.vao.get(), mesh.n, {mesh.out_pos.get(), mesh.out_nrm.get()}, {12, 12});
  glBindTextureUnit(4, 0);
  glGetNamedBufferSubData(mesh.out_pos.get(), 0, static_cast<GLsizeiptr>(12 * mesh.n), out_positions);
  if (out_normals)
    glGetNamedBufferSubData(mesh.out_nrm.get(), 0, static_cast<GLsizeiptr>(12 * mesh.n), out_normals);
  gl::check_error("GpuField::deform_character");
}

void GpuField::set_timing(bool on) { impl_->timing = on; }
double GpuField::last_pass_ms() const { return impl_->last_ms; }

}  // namespace anamorph
