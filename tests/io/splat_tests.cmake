# Tests of the splat-file half of anamorph::io; paths relative to tests/.
list(APPEND IO_TEST_SOURCES
  io/test_splat_ply.cpp
  io/test_splat_ply_errors.cpp
  io/test_splat_formats.cpp
  io/test_splat_spz_write.cpp
  io/test_splat_bad_values.cpp
  io/test_splat_attrs.cpp
  io/test_splat_ksplat.cpp)
# glTF splats (KHR_gaussian_splatting): its own binary, as it runs node (the Khronos validator and the
# pinned splat-transform in web/node_modules; skipped without them, failed then under ANAMORPH_REQUIRE_ALL=1).
find_program(ANAMORPH_NODE node)
set(ANAMORPH_SPLAT_GLTF_NODE "")
if(ANAMORPH_NODE)
  set(ANAMORPH_SPLAT_GLTF_NODE ${ANAMORPH_NODE})
endif()
anamorph_test(splat_gltf SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_splat_gltf.cpp
  DEPS anamorph::io nlohmann_json::nlohmann_json)
target_compile_definitions(test_splat_gltf PRIVATE ANAMORPH_NODE="${ANAMORPH_SPLAT_GLTF_NODE}")
