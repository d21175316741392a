# Mesh, image and model-dispatch tests of anamorph::io (paths relative to tests/).
list(APPEND IO_TEST_SOURCES io/test_mesh_io.cpp io/test_mesh_roundtrip.cpp io/test_mesh_gltf.cpp io/test_image_io.cpp io/test_model_io.cpp
  io/test_mesh_ply.cpp io/test_io_limits.cpp)
# shot.glb (src/io/shot_gltf.cpp), its own binary: it runs the Khronos glTF validator on node
# (tests/gltf/validate.mjs; skipped without node or web/node_modules, failed then under ANAMORPH_REQUIRE_ALL=1).
find_program(ANAMORPH_NODE node)
set(ANAMORPH_NODE_PATH "")
if(ANAMORPH_NODE)
  set(ANAMORPH_NODE_PATH ${ANAMORPH_NODE})
endif()
anamorph_test(shot_gltf SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_shot_gltf.cpp
  DEPS anamorph::io nlohmann_json::nlohmann_json)
target_compile_definitions(test_shot_gltf PRIVATE ANAMORPH_NODE="${ANAMORPH_NODE_PATH}")
# Skinned glTF (src/io/gltf_skin.cpp), its own binary: it runs the Khronos validator as shot_gltf does.
anamorph_test(gltf_skin SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_gltf_skin.cpp
  DEPS anamorph::io anamorph::anim nlohmann_json::nlohmann_json)
target_compile_definitions(test_gltf_skin PRIVATE ANAMORPH_NODE="${ANAMORPH_NODE_PATH}")
