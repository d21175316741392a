anamorph_test(project SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_project.cpp DEPS anamorph::project anamorph::io)
