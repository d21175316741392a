# anamorph::view — drawing a model deformed by a field frame after frame (renderer + apply), and the
# headless facade (context + renderer + upload) of the CLI and the Python module.
anamorph_module(view
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/deformed_renderer.cpp ${CMAKE_CURRENT_SOURCE_DIR}/headless.cpp
          ${CMAKE_CURRENT_SOURCE_DIR}/gpu_character.cpp
  PUBLIC_DEPS anamorph::render anamorph::apply
  PRIVATE_DEPS)
