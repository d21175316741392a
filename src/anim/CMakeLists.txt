# anamorph::anim — the time axis: camera paths and their readers (and, later, clips of skinned characters).
anamorph_module(anim
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/camera_path.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/camera_path_io.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/gltf_camera_path.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/skinning.cpp
  PUBLIC_DEPS anamorph::core anamorph::model
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
