// Internal GL helpers of the renderer.
#include "gl_util.h"

#include <algorithm>
#include <functional>
#include <vector>

#include "anamorph/core/error.h"

namespace anamorph::gl {

void delete_buffer(GLuint id) { glDeleteBuffers(1, &id); }
void delete_texture(GLuint id) { glDeleteTextures(1, &id); }
void delete_framebuffer(GLuint id) { glDeleteFramebuffers(1, &id); }
void delete_vertex_array(GLuint id) { glDeleteVertexArrays(1, &id); }
void delete_program(GLuint id) { glDeleteProgram(id); }

Buffer make_buffer() {
  GLuint id = 0;
  glCreateBuffers(1, &id);
  return Buffer(id);
}

Texture make_texture(GLenum target) {
  GLuint id = 0;
  glCreateTextures(target, 1, &id);
  return Texture(id);
}

VertexArray make_vertex_array() {
  GLuint id = 0;
  glCreateVertexArrays(1, &id);
  return VertexArray(id);
}

namespace {

GLuint compile(const char* name, GLenum type, const char* src) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetShaderiv(s, GL_INFO_LOG_LENGTH, &len);
    std::vector<char> log(static_cast<size_t>(std::max(len, 1)));
    glGetShaderInfoLog(s, len, nullptr, log.data());
    glDeleteShader(s);
    throw Error(std::string("renderer: compiling shader '") + name + "' failed: " + log.data());
  }
  return s;
}

Program link(const char* name, std::initializer_list<GLuint> shaders,
             const std::function<void(GLuint)>& before_link = {}) {
  const GLuint p = glCreateProgram();
  for (GLuint s : shaders) glAttachShader(p, s);
  if (before_link) before_link(p);
  glLinkProgram(p);
  for (GLuint s : shaders) {
    glDetachShader(p, s);
    glDeleteShader(s);
  }
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetProgramiv(p, GL_INFO_LOG_LENGTH, &len);
    std::vector<char> log(static_cast<size_t>(std::max(len, 1)));
    glGetProgramInfoLog(p, len, nullptr, log.data());
    glDeleteProgram(p);
    throw Error(std::string("renderer: linking program '") + name + "' failed: " + log.data());
  }
  return Program(p);
}

}  // namespace

Program make_program(const char* name, const char* vertex_src, const char* fragment_src) {
  const GLuint vs = compile(name, GL_VERTEX_SHADER, vertex_src);
  const GLuint fs = compile(name, GL_FRAGMENT_SHADER, fragment_src);
  return link(name, {vs, fs});
}

Program make_feedback_program(const char* name, const char* vertex_src, const char* fragment_src,
                              const std::vector<const char*>& inputs,
                              const std::vector<const char*>& varyings) {
  const GLuint vs = compile(name, GL_VERTEX_SHADER, vertex_src);
  const GLuint fs = compile(name, GL_FRAGMENT_SHADER, fragment_src);
  return link(name, {vs, fs}, [&](GLuint p) {
    for (size_t i = 0; i < inputs.size(); ++i) glBindAttribLocation(p, static_cast<GLuint>(i), inputs[i]);
    glTransformFeedbackVaryings(p, static_cast<GLsizei>(varyings.size()), varyings.data(),
                                GL_SEPARATE_ATTRIBS);
  });
}

Program make_compute_program(const char* name, const char* compute_src) {
  return link(name, {compile(name, GL_COMPUTE_SHADER, compute_src)});
}

void check_error(const char* where) {
  const GLenum e = glGetError();
  if (e == GL_NO_ERROR) return;
  while (glGetError() != GL_NO_ERROR) {
  }
  std::string what = e == GL_OUT_OF_MEMORY ? "GL_OUT_OF_MEMORY" : "GL error " + std::to_string(e);
  throw Error(std::string("renderer: ") + where + ": " + what);
}

bool GrowingBuffer::upload(const void* data, size_t bytes) {
  bool realloc = false;
  if (!buffer_.get()) buffer_ = make_buffer();
  if (bytes > capacity_ || capacity_ == 0) {
    // Re-specify the storage; round up so that slowly growing uploads do not re-allocate each time.
    const size_t cap = std::max<size_t>(std::max<size_t>(bytes, 64), capacity_ + capacity_ / 4);
    glNamedBufferData(buffer_.get(), static_cast<GLsizeiptr>(cap), nullptr, GL_DYNAMIC_DRAW);
    capacity_ = cap;
    realloc = true;
  }
  if (data && bytes > 0) glNamedBufferSubData(buffer_.get(), 0, static_cast<GLsizeiptr>(bytes), data);
  return realloc;
}

void BufferTexture::upload(const void* data, size_t bytes) {
  const bool realloc = buffer_.upload(data, bytes);
  if (!texture_.get()) texture_ = make_texture(GL_TEXTURE_BUFFER);
  if (realloc) glTextureBuffer(texture_.get(), format_, buffer_.get());
}

void BufferTexture::copy_from_buffer(GLuint src, size_t bytes) {
  upload(nullptr, bytes);
  if (bytes > 0) glCopyNamedBufferSubData(src, buffer(), 0, 0, static_cast<GLsizeiptr>(bytes));
}

Buffer copy_buffer(const Buffer& src, size_t bytes) {
  Buffer b = make_buffer();
  glNamedBufferData(b.get(), static_cast<GLsizeiptr>(bytes), nullptr, GL_STATIC_DRAW);
  if (bytes > 0) glCopyNamedBufferSubData(src.get(), b.get(), 0, 0, static_cast<GLsizeiptr>(bytes));
  return b;
}

}  // namespace anamorph::gl
