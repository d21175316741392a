# libFuzzer targets, one per reader of untrusted bytes (ANAMORPH_BUILD_FUZZ, clang only; every target
# of ours is then built with ASan + UBSan and the fuzzer's coverage instrumentation, see
# cmake/AnamorphWarnings.cmake). scripts/fuzz.sh builds and runs them on the seeds in fuzz/corpus/.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "ANAMORPH_BUILD_FUZZ needs clang's libFuzzer; configure with "
                      "-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang (compiler here: "
                      "${CMAKE_CXX_COMPILER_ID})")
endif()

function(anamorph_fuzz name)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_${name} PRIVATE ${F_DEPS})
  anamorph_warnings(fuzz_${name})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

anamorph_fuzz(splat_ply DEPS anamorph::io)
anamorph_fuzz(splat_dotsplat DEPS anamorph::io)
anamorph_fuzz(splat_spz DEPS anamorph::io)
anamorph_fuzz(splat_ksplat DEPS anamorph::io)
anamorph_fuzz(splat_gltf DEPS anamorph::io)
anamorph_fuzz(splat_sog DEPS anamorph::io)
anamorph_fuzz(compressed_ply DEPS anamorph::io)
anamorph_fuzz(mesh DEPS anamorph::io)
# The PLY element reader both of those go through, in memory (an internal header of src/io).
anamorph_fuzz(ply_elements DEPS anamorph::io)
target_include_directories(fuzz_ply_elements PRIVATE ${PROJECT_SOURCE_DIR}/src/io)
anamorph_fuzz(rig DEPS anamorph::rig)
anamorph_fuzz(project DEPS anamorph::project)
anamorph_fuzz(handle_script DEPS anamorph::rig)
anamorph_fuzz(image DEPS anamorph::io)
anamorph_fuzz(camera_path DEPS anamorph::anim)
# The skinned glTF reader in memory (an internal header of src/io), and the skinning of what it read.
anamorph_fuzz(gltf_skin DEPS anamorph::io anamorph::anim)
target_include_directories(fuzz_gltf_skin PRIVATE ${PROJECT_SOURCE_DIR}/src/io)

# Writes the generated seeds (fuzz/corpus/*/gen-*) with the library's own writers.
add_executable(fuzz_make_corpus ${CMAKE_CURRENT_SOURCE_DIR}/make_corpus.cpp)
target_link_libraries(fuzz_make_corpus PRIVATE anamorph::io anamorph::rig anamorph::project ZLIB::ZLIB
                      zstd::libzstd_shared)
anamorph_warnings(fuzz_make_corpus)
