# The apps need the whole library and the renderer.
add_subdirectory(cli)
if(ANAMORPH_BUILD_STUDIO)
  add_subdirectory(studio)
endif()
