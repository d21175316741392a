# anamorph::render — the OpenGL 4.5 renderer (EGL headless context, splats, meshes). depth_sort and
# splat_projection are GL-free parts (CPU culling, sorting, reference projection).
anamorph_module(render
  SOURCES depth_sort.cpp splat_projection.cpp splat_geometry.cpp splat_reference.cpp gl_util.cpp shaders.cpp
          headless_context.cpp renderer.cpp splat_pass.cpp mesh_pass.cpp
  PUBLIC_DEPS anamorph::model
  PRIVATE_DEPS PkgConfig::EPOXY PkgConfig::EGL TBB::tbb)
