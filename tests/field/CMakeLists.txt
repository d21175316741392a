# Tests of anamorph::field.
anamorph_test(field
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/test_lift.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_view_basis.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_deformation_field.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_view_triangulation.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_vdg_field.cpp
  DEPS anamorph::field)
anamorph_test_simd_levels(field)
