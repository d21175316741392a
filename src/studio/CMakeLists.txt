# The studio's GL-free document model: project + model + field, commands with undo, session files.
anamorph_module(studio_doc
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/commands.cpp ${CMAKE_CURRENT_SOURCE_DIR}/document.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/session_files.cpp ${CMAKE_CURRENT_SOURCE_DIR}/script.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/file_browser.cpp ${CMAKE_CURRENT_SOURCE_DIR}/shot_edit.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/timeline.cpp
  PUBLIC_DEPS anamorph::project anamorph::rig anamorph::field anamorph::model anamorph::anim
  PRIVATE_DEPS anamorph::io nlohmann_json::nlohmann_json)
