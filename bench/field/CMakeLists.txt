# Benchmarks of the deformation field and of applying it to splats.
anamorph_bench(field
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_field.cpp
  DEPS anamorph::apply anamorph::rig opencv::core opencv::imgproc TBB::tbb)
target_include_directories(bench_field PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/rig)
# The field of a project on points read from a file (the C++ side of bench/python/bench_field_evaluate.py).
anamorph_bench(project_field
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_project_field.cpp
  DEPS anamorph::project TBB::tbb)
