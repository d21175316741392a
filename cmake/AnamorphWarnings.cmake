# Build flags for our own targets only (no global flags): warnings, ANAMORPH_WERROR, ANAMORPH_SANITIZE.
# Every target of ours (modules, tests, apps, benchmarks, fuzz targets) goes through anamorph_warnings.

# ASan + UBSan. UBSan does not recover, so a finding aborts the program and fails its test; frame
# pointers keep the reports' stacks whole. The link flags are PUBLIC so that whatever links one of our
# static libraries (an app, a test, a consumer of the installed package) links the runtimes too.
set(ANAMORPH_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)

function(anamorph_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wshadow -Wno-unused-parameter)
  # -Wno-restrict: GCC 12 false positive on "literal" + std::string (GCC bug 105329); clang has no such
  # warning and would warn about the unknown option.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(ANAMORPH_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  # The fuzz targets need the sanitizers and libFuzzer's coverage hooks in the code they reach. The
  # hooks' callbacks have weak defaults in the sanitizer runtime, so the tests link without libFuzzer.
  if(ANAMORPH_SANITIZE OR ANAMORPH_BUILD_FUZZ)
    target_compile_options(${target} PRIVATE ${ANAMORPH_SANITIZER_FLAGS})
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
  if(ANAMORPH_BUILD_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

# anamorph_module(NAME SOURCES... DEPS ...): one static library per module, exported as anamorph::NAME.
function(anamorph_module name)
  cmake_parse_arguments(M "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(anamorph_${name} STATIC ${M_SOURCES})
  add_library(anamorph::${name} ALIAS anamorph_${name})
  target_include_directories(anamorph_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_include_directories(anamorph_${name} PRIVATE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>)  # internal headers
  target_compile_definitions(anamorph_${name} PRIVATE ANAMORPH_X86_SIMD=$<BOOL:${ANAMORPH_X86_SIMD}>)
  target_link_libraries(anamorph_${name} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  set_target_properties(anamorph_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME ${name})
  anamorph_warnings(anamorph_${name})
endfunction()

# anamorph_test(NAME SOURCES... DEPS ...): one GoogleTest executable per module, registered with CTest.
function(anamorph_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  # One main for every suite (tests/support/test_main.cpp): with ANAMORPH_REQUIRE_ALL=1 a skip fails.
  if(NOT TARGET anamorph_test_main)
    add_library(anamorph_test_main STATIC ${PROJECT_SOURCE_DIR}/tests/support/test_main.cpp)
    target_link_libraries(anamorph_test_main PUBLIC GTest::gtest)
    anamorph_warnings(anamorph_test_main)
  endif()
  add_executable(test_${name} ${T_SOURCES})
  target_link_libraries(test_${name} PRIVATE ${T_DEPS} GTest::gtest anamorph_test_main)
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
