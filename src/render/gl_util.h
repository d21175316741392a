// Internal GL helpers of the renderer: owning handles and shader compilation (not a public header).
#pragma once

#include <epoxy/gl.h>

#include <string>
#include <utility>
#include <vector>

namespace anamorph::gl {

// Owns one GL object name; Deleter is a function deleting one name.
template <void (*Deleter)(GLuint)>  // NOLINT(readability-identifier-naming): reads as the type it is
class Handle {
 public:
  Handle() = default;
  explicit Handle(GLuint id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, 0);
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  GLuint get() const { return id_; }
  void reset() {
    if (id_) Deleter(id_);
    id_ = 0;
  }

 private:
  GLuint id_ = 0;
};

void delete_buffer(GLuint id);
void delete_texture(GLuint id);
void delete_framebuffer(GLuint id);
void delete_vertex_array(GLuint id);
void delete_program(GLuint id);

using Buffer = Handle<delete_buffer>;
using Texture = Handle<delete_texture>;
using Framebuffer = Handle<delete_framebuffer>;
using VertexArray = Handle<delete_vertex_array>;
using Program = Handle<delete_program>;

Buffer make_buffer();
Texture make_texture(GLenum target);
VertexArray make_vertex_array();

// Compiles and links; throws anamorph::Error with the info log on failure. `name` labels messages.
Program make_program(const char* name, const char* vertex_src, const char* fragment_src);
Program make_compute_program(const char* name, const char* compute_src);
// A transform-feedback program: vertex inputs bound to locations 0, 1, … in order, the varyings
// captured into separate buffers (binding i ← varyings[i]).
Program make_feedback_program(const char* name, const char* vertex_src, const char* fragment_src,
                              const std::vector<const char*>& inputs,
                              const std::vector<const char*>& varyings);

// A new buffer holding a copy of the first `bytes` bytes of src, copied on the GPU.
Buffer copy_buffer(const Buffer& src, size_t bytes);

// Throws anamorph::Error naming `where` if glGetError reports an error (out of memory etc.).
void check_error(const char* where);

// A buffer that grows but never shrinks, re-specified with glNamedBufferData only when too small.
class GrowingBuffer {
 public:
  // Uploads `bytes` bytes (data may be null: storage only). Returns true if the storage was
  // re-allocated (textures viewing it must be re-attached).
  bool upload(const void* data, size_t bytes);
  GLuint get() const { return buffer_.get(); }
  size_t capacity() const { return capacity_; }

 private:
  Buffer buffer_;
  size_t capacity_ = 0;
};

// A buffer texture (samplerBuffer/imageBuffer) over a GrowingBuffer, with one texel format.
class BufferTexture {
 public:
  explicit BufferTexture(GLenum format) : format_(format) {}
  void upload(const void* data, size_t bytes);
  // The first `bytes` bytes of src, copied on the GPU (no transfer from the CPU).
  void copy_from(const BufferTexture& src, size_t bytes) { copy_from_buffer(src.buffer(), bytes); }
  void copy_from_buffer(GLuint src, size_t bytes);
  GLuint texture() const { return texture_.get(); }
  GLuint buffer() const { return buffer_.get(); }
  GLenum format() const { return format_; }

 private:
  GLenum format_;
  GrowingBuffer buffer_;
  Texture texture_;
};

}  // namespace anamorph::gl
