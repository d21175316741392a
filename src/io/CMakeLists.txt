# anamorph::io — model, image and project files. The splat formats and the mesh/image formats are
# written by different people: each keeps its source list in its own .cmake file beside this one.
set(IO_SOURCES io/atomic_file.cpp io/video_io.cpp io/builtin_models.cpp)
include(${CMAKE_CURRENT_SOURCE_DIR}/splat_sources.cmake)  # appends to IO_SOURCES
include(${CMAKE_CURRENT_SOURCE_DIR}/mesh_sources.cmake)   # appends to IO_SOURCES
list(TRANSFORM IO_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/../)
anamorph_module(io
  SOURCES ${IO_SOURCES}
  PUBLIC_DEPS anamorph::model
  PRIVATE_DEPS ZLIB::ZLIB zstd::libzstd_shared assimp::assimp opencv::core opencv::imgproc opencv::imgcodecs opencv::videoio GIF::GIF TBB::tbb
               nlohmann_json::nlohmann_json)
target_include_directories(anamorph_io PRIVATE ${ANAMORPH_TINYGLTF_INCLUDE})
