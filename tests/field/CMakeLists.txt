# Tests of anamorph::field.
anamorph_test(field
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/test_lift.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_view_basis.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_deformation_field.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_field_gpu_data.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_view_triangulation.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_vdg_field.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_field_camera.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_turn_layer.cpp
  DEPS anamorph::field anamorph::rig)
anamorph_test_simd_levels(field)
# No NaN in the field's outputs at any view on several projects (the demo's layers need anamorph::project).
anamorph_test(field_finite SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_field_finite.cpp DEPS anamorph::project anamorph::apply)
anamorph_test_simd_levels(field_finite)
