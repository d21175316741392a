# End-to-end tests of the `anamorph` command line: they run the built program.
if(TARGET anamorph)
  anamorph_test(cli SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_vdg.cpp DEPS anamorph::io anamorph::project nlohmann_json::nlohmann_json)
  target_compile_definitions(test_cli PRIVATE ANAMORPH_CLI="$<TARGET_FILE:anamorph>")
  add_dependencies(test_cli anamorph)
endif()
