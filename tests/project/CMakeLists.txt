anamorph_test(project SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_project.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_project_vdg.cpp DEPS anamorph::project anamorph::io)
