// Mesh pass: upload (vertex arrays, textures) and drawing with the headlight shading.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "anamorph/core/error.h"
#include "renderer_impl.h"
#include "shaders.h"

namespace anamorph {

namespace {

void upload_texture(MeshAttributes& gm, const Image& img, const std::string& mesh_name) {
  if (img.empty()) return;
  const size_t expected = static_cast<size_t>(img.width) * img.height * img.channels;
  if (img.channels < 1 || img.channels > 4 || img.data.size() != expected)
    throw InputError("renderer: base-colour texture of mesh '" + mesh_name + "' is malformed (" +
                     std::to_string(img.width) + "x" + std::to_string(img.height) + "x" +
                     std::to_string(img.channels) + ", " + std::to_string(img.data.size()) + " bytes)");
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (img.width > max_size || img.height > max_size)
    throw InputError("renderer: texture of mesh '" + mesh_name + "' is larger than GL_MAX_TEXTURE_SIZE (" +
                     std::to_string(max_size) + ")");
  static constexpr GLenum kInternal[4] = {GL_R8, GL_RG8, GL_RGB8, GL_RGBA8};
  static constexpr GLenum kFormat[4] = {GL_RED, GL_RG, GL_RGB, GL_RGBA};
  gm.texture = gl::make_texture(GL_TEXTURE_2D);
  const GLuint tex = gm.texture.get();
  const int levels = 1 + static_cast<int>(std::floor(std::log2(std::max(img.width, img.height))));
  glTextureStorage2D(tex, levels, kInternal[img.channels - 1], img.width, img.height);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  // Image row 0 (top) goes to t = 0; sampling at (u, 1 − v) puts OBJ's v = 1 at the top.
  glTextureSubImage2D(tex, 0, 0, 0, img.width, img.height, kFormat[img.channels - 1], GL_UNSIGNED_BYTE,
                      img.data.data());
  if (img.channels == 1) {
    const GLint swz[4] = {GL_RED, GL_RED, GL_RED, GL_ONE};
    glTextureParameteriv(tex, GL_TEXTURE_SWIZZLE_RGBA, swz);
  } else if (img.channels == 2) {
    const GLint swz[4] = {GL_RED, GL_RED, GL_RED, GL_GREEN};
    glTextureParameteriv(tex, GL_TEXTURE_SWIZZLE_RGBA, swz);
  }
  glGenerateTextureMipmap(tex);
  glTextureParameteri(tex, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
  glTextureParameteri(tex, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_T, GL_REPEAT);
  gm.has_texture = true;
}

// Binds a float attribute array (comps floats per vertex) to the VAO at `location`.
void bind_attribute(GLuint vao, const gl::Buffer& buf, GLuint location, int comps) {
  glVertexArrayVertexBuffer(vao, location, buf.get(), 0, static_cast<GLsizei>(comps * sizeof(float)));
  glVertexArrayAttribFormat(vao, location, comps, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(vao, location, location);
  glEnableVertexArrayAttrib(vao, location);
}

// Makes a buffer holding count × comps floats (data may be null: storage only) and binds it.
void attach_attribute(GLuint vao, gl::Buffer& buf, GLuint location, int comps, const float* data,
                      size_t count) {
  buf = gl::make_buffer();
  glNamedBufferData(buf.get(), static_cast<GLsizeiptr>(count * comps * sizeof(float)), data, GL_STATIC_DRAW);
  bind_attribute(vao, buf, location, comps);
}

// A vertex array over gm's own positions and normals and its shared attributes.
void bind_mesh(GpuMesh& gm) {
  const GLuint vao = gm.vao.get();
  bind_attribute(vao, gm.positions, 0, 3);
  bind_attribute(vao, gm.normals, 1, 3);
  if (gm.shared->has_uvs) bind_attribute(vao, gm.shared->uvs, 2, 2);
  if (gm.shared->has_colors) bind_attribute(vao, gm.shared->colors, 3, 4);
  glVertexArrayElementBuffer(vao, gm.shared->indices.get());
}

}  // namespace

void Renderer::upload_meshes(const std::vector<TriMesh>& meshes) {
  const auto t0 = Clock::now();
  Impl& m = *impl_;
  m.meshes.clear();
  m.uploaded_vertex_counts.clear();
  m.gpu_mesh_of.clear();
  m.mesh_bounds = Bounds{};
  m.stats.mesh_triangles = 0;
  m.stats.mesh_faces_skipped = 0;
  for (const TriMesh& mesh : meshes) {
    m.uploaded_vertex_counts.push_back(mesh.vertices.rows());
    m.gpu_mesh_of.push_back(-1);
    if (mesh.empty() || mesh.faces.rows() == 0) continue;
    const Eigen::Index nv = mesh.vertices.rows();
    std::vector<uint32_t> idx;
    idx.reserve(static_cast<size_t>(mesh.faces.rows()) * 3);
    for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
      bool finite = true;
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.faces(f, k);
        if (v < 0 || v >= nv)
          throw InputError("renderer: mesh '" + mesh.name + "' face " + std::to_string(f) +
                           " refers to vertex " + std::to_string(v) + " of " + std::to_string(nv));
        finite = finite && mesh.vertices.row(v).allFinite();
      }
      if (!finite) {
        ++m.stats.mesh_faces_skipped;
        continue;
      }
      for (int k = 0; k < 3; ++k) {
        idx.push_back(static_cast<uint32_t>(mesh.faces(f, k)));
        m.mesh_bounds.extend(mesh.vertices.row(mesh.faces(f, k)).transpose());
      }
    }
    if (idx.empty()) continue;
    GpuMesh gm;
    auto shared = std::make_shared<MeshAttributes>();
    gm.vao = gl::make_vertex_array();
    const GLuint vao = gm.vao.get();
    const auto count = static_cast<size_t>(nv);
    gm.vertex_count = count;
    attach_attribute(vao, gm.positions, 0, 3, mesh.vertices.data(), count);
    if (mesh.normals.rows() == nv) {
      attach_attribute(vao, gm.normals, 1, 3, mesh.normals.data(), count);
    } else {
      const auto normals = compute_vertex_normals(mesh);
      attach_attribute(vao, gm.normals, 1, 3, normals.data(), count);
    }
    const bool has_uvs = mesh.uvs.rows() == nv;
    shared->has_uvs = has_uvs;
    if (has_uvs) attach_attribute(vao, shared->uvs, 2, 2, mesh.uvs.data(), count);
    shared->has_colors = mesh.colors.rows() == nv;
    if (shared->has_colors) attach_attribute(vao, shared->colors, 3, 4, mesh.colors.data(), count);
    shared->indices = gl::make_buffer();
    glNamedBufferData(shared->indices.get(), static_cast<GLsizeiptr>(idx.size() * sizeof(uint32_t)),
                      idx.data(), GL_STATIC_DRAW);
    glVertexArrayElementBuffer(vao, shared->indices.get());
    shared->index_count = static_cast<GLsizei>(idx.size());
    if (has_uvs) upload_texture(*shared, mesh.base_color_texture, mesh.name);
    shared->factor = mesh.base_color_factor;
    gm.shared = std::move(shared);
    m.stats.mesh_triangles += idx.size() / 3;
    m.gpu_mesh_of.back() = static_cast<int>(m.meshes.size());
    m.meshes.push_back(std::move(gm));
  }
  gl::check_error("uploading meshes");
  ++m.stats.mesh_uploads;
  m.stats.upload_ms = ms_since(t0);
}

void Renderer::Impl::share_meshes(const Impl& src) {
  meshes.clear();
  for (const GpuMesh& from : src.meshes) {
    GpuMesh gm;
    gm.vao = gl::make_vertex_array();
    gm.vertex_count = from.vertex_count;
    gm.positions = gl::copy_buffer(from.positions, from.vertex_count * 3 * sizeof(float));
    gm.normals = gl::copy_buffer(from.normals, from.vertex_count * 3 * sizeof(float));
    gm.shared = from.shared;
    bind_mesh(gm);
    meshes.push_back(std::move(gm));
  }
  uploaded_vertex_counts = src.uploaded_vertex_counts;
  gpu_mesh_of = src.gpu_mesh_of;
  mesh_bounds = src.mesh_bounds;
  stats.mesh_triangles = src.stats.mesh_triangles;
  stats.mesh_faces_skipped = src.stats.mesh_faces_skipped;
  gl::check_error("sharing meshes");
}

void Renderer::update_mesh_vertices(const std::vector<TriMesh>& meshes) {
  Impl& m = *impl_;
  bool same = meshes.size() == m.uploaded_vertex_counts.size();
  for (size_t i = 0; same && i < meshes.size(); ++i)
    same = meshes[i].vertices.rows() == m.uploaded_vertex_counts[i] && meshes[i].vertices.allFinite();
  if (!same) {  // other shapes or non-finite vertices (faces to re-filter): a full upload
    upload_meshes(meshes);
    return;
  }
  const auto t0 = Clock::now();
  m.mesh_bounds = Bounds{};
  for (size_t i = 0; i < meshes.size(); ++i) {
    if (m.gpu_mesh_of[i] < 0) continue;
    const TriMesh& mesh = meshes[i];
    GpuMesh& gm = m.meshes[static_cast<size_t>(m.gpu_mesh_of[i])];
    const auto bytes = static_cast<GLsizeiptr>(mesh.vertices.rows() * 3 * sizeof(float));
    glNamedBufferSubData(gm.positions.get(), 0, bytes, mesh.vertices.data());
    if (mesh.normals.rows() == mesh.vertices.rows()) {
      glNamedBufferSubData(gm.normals.get(), 0, bytes, mesh.normals.data());
    } else {
      const auto normals = compute_vertex_normals(mesh);
      glNamedBufferSubData(gm.normals.get(), 0, bytes, normals.data());
    }
    // Bounds over the vertices the faces use (unused vertices may lie anywhere: over all is safe).
    for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v)
      m.mesh_bounds.extend(mesh.vertices.row(v).transpose());
  }
  gl::check_error("updating mesh vertices");
  m.stats.upload_ms = ms_since(t0);
}

void Renderer::Impl::draw_meshes(const Camera& cam, const Eigen::Matrix4f& proj, const RenderOptions& opt,
                                 float z_lo, float z_hi) {
  const GLuint p = mesh_program.get();
  glUseProgram(p);
  const Eigen::Matrix3f W = cam.R.cast<float>();
  const Eigen::Vector3f t = cam.t.cast<float>();
  glUniformMatrix3fv(glGetUniformLocation(p, "u_W"), 1, GL_FALSE, W.data());
  glUniform3fv(glGetUniformLocation(p, "u_t"), 1, t.data());
  glUniformMatrix4fv(glGetUniformLocation(p, "u_proj"), 1, GL_FALSE, proj.data());
  glUniform1i(glGetUniformLocation(p, "u_shading"), opt.mesh_shading ? 1 : 0);
  glUniform1f(glGetUniformLocation(p, "u_ambient"), std::clamp(opt.ambient, 0.f, 1.f));
  glUniform2f(glGetUniformLocation(p, "u_range"), z_lo, z_hi);
  const GLint loc_has_tex = glGetUniformLocation(p, "u_has_tex");
  const GLint loc_factor = glGetUniformLocation(p, "u_factor");
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  for (const GpuMesh& mesh : meshes) {
    glBindVertexArray(mesh.vao.get());
    const MeshAttributes& gm = *mesh.shared;
    if (!gm.has_uvs) glVertexAttrib2f(2, 0.f, 0.f);
    if (!gm.has_colors) glVertexAttrib4f(3, 1.f, 1.f, 1.f, 1.f);
    glUniform1i(loc_has_tex, gm.has_texture ? 1 : 0);
    glUniform4fv(loc_factor, 1, gm.factor.data());
    if (gm.has_texture) glBindTextureUnit(0, gm.texture.get());
    glDrawElements(GL_TRIANGLES, gm.index_count, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
}

}  // namespace anamorph
