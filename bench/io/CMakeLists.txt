# Benchmarks of anamorph::io.
anamorph_bench(io SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_splat_io.cpp DEPS anamorph::io)
