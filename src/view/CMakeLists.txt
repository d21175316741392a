# anamorph::view — drawing a model deformed by a field frame after frame (renderer + apply).
anamorph_module(view
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/deformed_renderer.cpp
  PUBLIC_DEPS anamorph::render anamorph::apply
  PRIVATE_DEPS)
