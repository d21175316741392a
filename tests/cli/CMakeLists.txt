# End-to-end tests of the `anamorph` command line: they run the built program.
if(TARGET anamorph)
  anamorph_test(cli SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_bad_values.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_vdg.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_camera.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_region.cpp DEPS anamorph::io anamorph::project nlohmann_json::nlohmann_json)
  target_compile_definitions(test_cli PRIVATE ANAMORPH_CLI="$<TARGET_FILE:anamorph>")
  add_dependencies(test_cli anamorph)
  target_compile_definitions(test_cli PRIVATE ANAMORPH_CMAKE_VERSION="${PROJECT_VERSION}")
  if(TARGET anamorph-studio)  # its --version is checked too (it answers before opening a window)
    target_compile_definitions(test_cli PRIVATE ANAMORPH_STUDIO="$<TARGET_FILE:anamorph-studio>")
    add_dependencies(test_cli anamorph-studio)
  endif()
endif()
# Every glTF the command line writes, through the Khronos validator (tests/gltf/validate.mjs on node).
if(TARGET anamorph)
  find_program(ANAMORPH_NODE node)
  set(ANAMORPH_NODE_PATH "")
  if(ANAMORPH_NODE)
    set(ANAMORPH_NODE_PATH ${ANAMORPH_NODE})
  endif()
  anamorph_test(cli_gltf SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_gltf.cpp
    DEPS anamorph::io anamorph::project nlohmann_json::nlohmann_json)
  target_compile_definitions(test_cli_gltf PRIVATE ANAMORPH_CLI="$<TARGET_FILE:anamorph>"
    ANAMORPH_NODE="${ANAMORPH_NODE_PATH}")
  add_dependencies(test_cli_gltf anamorph)
endif()
