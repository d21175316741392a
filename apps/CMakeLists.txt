# The apps need the whole library and the renderer.
if(TARGET anamorph_io AND TARGET anamorph_render AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/CMakeLists.txt)
  add_subdirectory(cli)
endif()
if(ANAMORPH_BUILD_STUDIO AND TARGET anamorph_render AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/studio/CMakeLists.txt)
  add_subdirectory(studio)
endif()
