# The Python module's tests (pytest), one CTest test per file, run against the module in the build
# tree (PYTHONPATH=build/python) with the CLI next to it for the comparisons.
execute_process(COMMAND ${Python_EXECUTABLE} -c "import pytest" RESULT_VARIABLE _anamorph_pytest OUTPUT_QUIET ERROR_QUIET)
if(NOT _anamorph_pytest EQUAL 0)
  message(FATAL_ERROR "The Python tests need pytest for ${Python_EXECUTABLE} (Debian: apt-get install python3-pytest), "
                      "or configure with -DANAMORPH_BUILD_PYTHON=OFF")
endif()
set(ANAMORPH_PYTHON_TESTS test_models test_cloud_formats test_field test_rigs test_projects test_render test_errors test_quickstart test_api test_shot test_shot_dask test_character)
foreach(t ${ANAMORPH_PYTHON_TESTS})
  add_test(NAME python_${t}
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/${t}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(python_${t} PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;ANAMORPH_CLI=$<TARGET_FILE:anamorph>;ANAMORPH_DATA=${PROJECT_SOURCE_DIR}/../shared/data;ANAMORPH_SOURCE=${PROJECT_SOURCE_DIR}"
    LABELS python)
endforeach()

# `cmake --install` of the component "python" into a staging folder, then the package imported from there.
add_test(NAME python_install
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_check.sh ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR}
                 ${ANAMORPH_PYTHON_INSTALL_DIR} ${Python_EXECUTABLE}
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(python_install PROPERTIES LABELS python)
