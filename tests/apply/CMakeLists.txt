# Tests of anamorph::apply.
anamorph_test(apply
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/test_apply_splats.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/test_splat_deformer.cpp
  DEPS anamorph::apply)
target_include_directories(test_apply PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../field)  # test_helpers.h
anamorph_test_simd_levels(apply)
# Degenerate input on the bake path: singular Jacobians (normals), splat files with bad values.
anamorph_test(apply_bad_values SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_apply_bad_values.cpp DEPS anamorph::apply anamorph::io)
target_include_directories(test_apply_bad_values PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../field)  # test_helpers.h
anamorph_test_simd_levels(apply_bad_values)
# The field on a moving character: skinning ∘ field, anchors, the authoring pose (character_field.h).
anamorph_test(character_field SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_character_field.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_character_turn.cpp DEPS anamorph::apply anamorph::anim)
target_include_directories(test_character_field PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../field  # test_helpers.h
                           ${CMAKE_CURRENT_SOURCE_DIR}/../support)  # skin_test_helpers.h
anamorph_test_simd_levels(character_field)
# Splats bound to a skeleton: nearest-surface weights, posing (Σ' = MΣMᵀ, SH), the PLY round trip.
anamorph_test(bind_splats SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_bind_splats.cpp DEPS anamorph::apply anamorph::io)
