# Tests of anamorph::anim: camera paths, their interpolation and every reader and writer.
anamorph_test(anim
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_camera_path.cpp ${CMAKE_CURRENT_SOURCE_DIR}/test_camera_path_io.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/test_skinning.cpp
  DEPS anamorph::anim nlohmann_json::nlohmann_json)
target_include_directories(test_anim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../support)  # skin_test_helpers.h
