# The Python module `anamorph` (pybind11 + NumPy): the library on NumPy arrays. It is built into
# build/python/anamorph/ (import it with PYTHONPATH=build/python) and installed by `cmake --install`
# (component "python") into the site-packages of the Python it was built for.
#
# The Python: -DPython_EXECUTABLE=..., else the first python3 on PATH that can import NumPy (a pyenv
# or virtualenv interpreter without NumPy is passed over), else the system's /usr/bin/python3.
if(NOT DEFINED Python_EXECUTABLE)
  string(REPLACE ":" ";" _anamorph_path "$ENV{PATH}")
  foreach(dir IN LISTS _anamorph_path ITEMS /usr/bin)
    if(EXISTS "${dir}/python3")
      execute_process(COMMAND "${dir}/python3" -c "import numpy" RESULT_VARIABLE _anamorph_numpy
                      OUTPUT_QUIET ERROR_QUIET)
      if(_anamorph_numpy EQUAL 0)
        set(Python_EXECUTABLE "${dir}/python3" CACHE FILEPATH "The Python the anamorph module is built for")
        break()
      endif()
    endif()
  endforeach()
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(FATAL_ERROR "ANAMORPH_BUILD_PYTHON is ON but pybind11 or the Python headers were not found "
                      "(Debian: apt-get install pybind11-dev python3-dev python3-numpy), or configure with "
                      "-DANAMORPH_BUILD_PYTHON=OFF")
endif()

set(ANAMORPH_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR}/anamorph)
pybind11_add_module(anamorph_python MODULE
  src/module.cpp
  src/convert.cpp
  src/handles.cpp
  src/models.cpp
  src/character.cpp
  src/field.cpp
  src/rigs.cpp
  src/projects.cpp
  src/render.cpp)
set_target_properties(anamorph_python PROPERTIES OUTPUT_NAME _anamorph LIBRARY_OUTPUT_DIRECTORY ${ANAMORPH_PYTHON_DIR})
target_link_libraries(anamorph_python PRIVATE anamorph::anamorph anamorph::version anamorph::render anamorph::view TBB::tbb)
anamorph_warnings(anamorph_python)

# The pure-Python part beside the extension, so that build/python is an importable tree.
set(ANAMORPH_PYTHON_FILES __init__.py _anamorph.pyi py.typed)
foreach(f ${ANAMORPH_PYTHON_FILES})
  configure_file(anamorph/${f} ${ANAMORPH_PYTHON_DIR}/${f} COPYONLY)
endforeach()

# Installed where the interpreter installs packages (sysconfig's platlib, e.g.
# /usr/local/lib/python3.11/dist-packages on Debian); ANAMORPH_PYTHON_INSTALL_DIR overrides it
# (a relative path is taken below CMAKE_INSTALL_PREFIX).
execute_process(COMMAND ${Python_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
                OUTPUT_VARIABLE _anamorph_platlib OUTPUT_STRIP_TRAILING_WHITESPACE)
set(ANAMORPH_PYTHON_INSTALL_DIR "${_anamorph_platlib}" CACHE PATH "Where `cmake --install` puts the anamorph package")
install(TARGETS anamorph_python LIBRARY DESTINATION ${ANAMORPH_PYTHON_INSTALL_DIR}/anamorph COMPONENT python)
foreach(f ${ANAMORPH_PYTHON_FILES})
  install(FILES ${ANAMORPH_PYTHON_DIR}/${f} DESTINATION ${ANAMORPH_PYTHON_INSTALL_DIR}/anamorph COMPONENT python)
endforeach()
