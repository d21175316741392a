# Tests of anamorph::view (GL: skipped with the reason when EGL gives no context).
anamorph_test(view
  SOURCES test_deformed_renderer.cpp test_field_paths.cpp test_gpu_character.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../render/gl_fixture.cpp
  DEPS anamorph::view anamorph::project)
target_include_directories(test_view PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../render)
anamorph_test_simd_levels(view)
