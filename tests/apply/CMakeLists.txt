# Tests of anamorph::apply.
anamorph_test(apply
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/test_sh_rotation.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_apply_splats.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_splat_deformer.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_orient.cpp
  DEPS anamorph::apply)
target_include_directories(test_apply PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../field)  # test_helpers.h
anamorph_test_simd_levels(apply)
