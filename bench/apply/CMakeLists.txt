# Skinning and the field on a moving character against the field alone (docs/design.md §23).
anamorph_bench(character_field
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_character_field.cpp
  DEPS anamorph::apply anamorph::anim anamorph::rig opencv::core opencv::imgproc TBB::tbb)
target_include_directories(bench_character_field PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/rig)
