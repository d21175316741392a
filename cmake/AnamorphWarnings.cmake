# Warnings for our own targets only (no global flags).
function(anamorph_warnings target)
  # -Wno-restrict: GCC 12 false positive on "literal" + std::string (GCC bug 105329).
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wshadow -Wno-unused-parameter -Wno-restrict)
endfunction()

# anamorph_module(NAME SOURCES... DEPS ...): one static library per module, exported as anamorph::NAME.
function(anamorph_module name)
  cmake_parse_arguments(M "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(anamorph_${name} STATIC ${M_SOURCES})
  add_library(anamorph::${name} ALIAS anamorph_${name})
  target_include_directories(anamorph_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_include_directories(anamorph_${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)  # internal headers
  target_compile_definitions(anamorph_${name} PRIVATE ANAMORPH_X86_SIMD=$<BOOL:${ANAMORPH_X86_SIMD}>)
  target_link_libraries(anamorph_${name} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  set_target_properties(anamorph_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  anamorph_warnings(anamorph_${name})
endfunction()

# anamorph_test(NAME SOURCES... DEPS ...): one GoogleTest executable per module, registered with CTest.
function(anamorph_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(test_${name} ${T_SOURCES})
  target_link_libraries(test_${name} PRIVATE ${T_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_${name} PRIVATE
    ANAMORPH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
    ANAMORPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  anamorph_warnings(test_${name})
  gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

# anamorph_test_simd_levels(NAME): runs test_NAME once more per lower vector level (ANAMORPH_SIMD=avx2,
# scalar; see anamorph/core/simd.h), so the paths this CPU would not pick are tested too.
function(anamorph_test_simd_levels name)
  foreach(level avx2 scalar)
    add_test(NAME ${name}_simd_${level} COMMAND test_${name})
    set_tests_properties(${name}_simd_${level} PROPERTIES ENVIRONMENT ANAMORPH_SIMD=${level} TIMEOUT 600)
  endforeach()
endfunction()
