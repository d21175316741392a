# Tests of anamorph::render. The GL tests skip (with the reason) when no EGL context can be created.
# anamorph::apply only for the test of update_splat_geometry (SH rotation, covariance to scales).
anamorph_test(render
  SOURCES test_depth_sort.cpp test_splat_projection.cpp test_renderer_splats.cpp test_renderer_meshes.cpp
          test_renderer_reference.cpp test_splat_geometry_update.cpp gl_fixture.cpp
          test_gpu_geometry.cpp test_surface_pick.cpp
  DEPS anamorph::render anamorph::io anamorph::apply PkgConfig::EPOXY)
# The GPU field against the CPU field (projects authored through the pipeline, hence anamorph::project;
# EGL directly for the GLSL ES 3.00 compile check).
anamorph_test(gpu_field
  SOURCES test_gpu_field.cpp gl_fixture.cpp
  DEPS anamorph::render anamorph::project anamorph::io PkgConfig::EPOXY PkgConfig::EGL)
