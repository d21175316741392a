# Benchmarks of anamorph::io.
anamorph_bench(io SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/bench_splat_io.cpp DEPS anamorph::io)

# SOG render quality beside splat-transform's own SOG (PSNR; docs/performance.md): a plain program.
add_executable(sog_quality ${CMAKE_CURRENT_SOURCE_DIR}/sog_quality.cpp)
target_link_libraries(sog_quality PRIVATE anamorph::io anamorph::render anamorph::model)
anamorph_warnings(sog_quality)
