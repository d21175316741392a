# Tests of anamorph::io; each part keeps its list in its own file (see src/io/CMakeLists.txt).
set(IO_TEST_SOURCES io/test_atomic_file.cpp io/test_video_io.cpp)
include(${CMAKE_CURRENT_SOURCE_DIR}/splat_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/mesh_tests.cmake)
list(TRANSFORM IO_TEST_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/../)
anamorph_test(io SOURCES ${IO_TEST_SOURCES} DEPS anamorph::io GIF::GIF opencv::videoio opencv::core)
