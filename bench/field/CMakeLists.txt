# Benchmarks of the deformation field and of applying it to splats.
anamorph_bench(field
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_field.cpp
  DEPS anamorph::apply anamorph::rig opencv::core opencv::imgproc TBB::tbb)
target_include_directories(bench_field PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/rig)
