# Benchmarks of anamorph::rig (the bear silhouette of the tests and the demo bunny's, 400×400).
anamorph_bench(rig SOURCES bench_rig.cpp DEPS anamorph::rig anamorph::model opencv::core opencv::imgproc TBB::tbb)
target_include_directories(bench_rig PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/rig)
