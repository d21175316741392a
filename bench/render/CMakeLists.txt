# Benchmarks of anamorph::render: depth sort (radix vs std::sort), upload, draw + read-back.
anamorph_bench(render SOURCES bench_render.cpp DEPS anamorph::render TBB::tbb)
target_include_directories(bench_render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../tests/render)  # random_splats.h
