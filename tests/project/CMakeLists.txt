anamorph_test(project SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_project.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_project_character.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_project_vdg.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_project_region.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_project_mirror.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_project_turn.cpp DEPS anamorph::project anamorph::io)
# Work is never lost: a child saving a project or a model is killed mid-write (test_never_lost.cpp).
add_executable(never_lost_writer ${CMAKE_CURRENT_SOURCE_DIR}/never_lost_writer.cpp)
target_link_libraries(never_lost_writer PRIVATE anamorph::project anamorph::io)
anamorph_warnings(never_lost_writer)
anamorph_test(never_lost SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_never_lost.cpp DEPS anamorph::project anamorph::io)
target_compile_definitions(test_never_lost PRIVATE NEVER_LOST_WRITER="$<TARGET_FILE:never_lost_writer>")
add_dependencies(test_never_lost never_lost_writer)
anamorph_test(web_export SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_web_export.cpp DEPS anamorph::project anamorph::io nlohmann_json::nlohmann_json)
