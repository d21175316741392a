anamorph_module(project
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/project.cpp ${CMAKE_CURRENT_SOURCE_DIR}/pipeline.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/web_export.cpp ${CMAKE_CURRENT_SOURCE_DIR}/shot.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/mirror.cpp ${CMAKE_CURRENT_SOURCE_DIR}/layer_part.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/turn.cpp
  PUBLIC_DEPS anamorph::field anamorph::rig anamorph::model anamorph::apply anamorph::io anamorph::anim
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
