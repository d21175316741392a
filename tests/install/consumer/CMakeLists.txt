# A project outside the Anamorph tree: it finds the installed package and links anamorph::anamorph.
# tests/install/run_consumer.cmake builds and runs it against a fresh `cmake --install` of the build.
cmake_minimum_required(VERSION 3.20)
project(anamorph_consumer LANGUAGES CXX C)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(anamorph 0.1 REQUIRED)

add_executable(anamorph_consumer main.cpp)
target_link_libraries(anamorph_consumer PRIVATE anamorph::anamorph anamorph::version)
# The version the package file reports, to compare with the header's.
target_compile_definitions(anamorph_consumer PRIVATE PACKAGE_VERSION="${anamorph_VERSION}")
