# Benchmarks of anamorph::render: depth sort (radix vs std::sort), upload, draw + read-back.
anamorph_bench(render SOURCES bench_render.cpp DEPS anamorph::render TBB::tbb)
