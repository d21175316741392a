# Tests of anamorph::io; each part keeps its list in its own file (see src/io/CMakeLists.txt).
set(IO_TEST_SOURCES io/test_atomic_file.cpp io/test_video_io.cpp)
include(${CMAKE_CURRENT_SOURCE_DIR}/splat_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mesh_tests.cmake)
list(TRANSFORM IO_TEST_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/../)
anamorph_test(io SOURCES ${IO_TEST_SOURCES} DEPS anamorph::io GIF::GIF opencv::videoio opencv::core)
# The mutation run forks a child per load: its own executable, so no other test's threads are live.
anamorph_test(ply_mutations SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_ply_mutations.cpp
  DEPS anamorph::io TBB::tbb ZLIB::ZLIB zstd::libzstd_shared)
# SOG (PlayCanvas) round trips, errors and the peer checks against splat-transform (node): its own binary.
anamorph_test(splat_sog SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_splat_sog.cpp
  DEPS anamorph::io PkgConfig::LIBZIP nlohmann_json::nlohmann_json)
