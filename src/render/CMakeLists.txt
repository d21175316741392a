# anamorph::render — the OpenGL 4.5 renderer (EGL headless context, splats, meshes). depth_sort and
# splat_projection are GL-free parts (CPU culling, sorting, reference projection).
anamorph_module(render
  SOURCES depth_sort.cpp splat_projection.cpp surface_pick.cpp splat_geometry.cpp splat_reference.cpp gl_util.cpp shaders.cpp
          headless_context.cpp renderer.cpp splat_pass.cpp splat_gpu_sort.cpp mesh_pass.cpp field_shader.cpp gpu_field.cpp
          ${CMAKE_CURRENT_BINARY_DIR}/field_glsl.cpp
  PUBLIC_DEPS anamorph::model anamorph::field
  PRIVATE_DEPS PkgConfig::EPOXY PkgConfig::EGL TBB::tbb)
# The field shader's one source, compiled into the library as a string (field_glsl()); CMake re-runs
# when it changes.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/field.glsl)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/shaders/field.glsl ANAMORPH_FIELD_GLSL_TEXT)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/shaders/field_glsl.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/field_glsl.cpp @ONLY)
