# Debian splits OpenCV into per-module -dev packages; OpenCVConfig.cmake only comes with the
# libopencv-dev meta package, which drags in Qt, VTK and MPI. We install just the modules we use and
# make imported targets opencv::<module> for them here.
# Also included by the installed anamorphConfig.cmake, hence the guard.
include_guard(GLOBAL)
find_path(OpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(comp core imgproc imgcodecs videoio)
  find_library(OpenCV_${comp}_LIBRARY opencv_${comp} REQUIRED)
  add_library(opencv::${comp} UNKNOWN IMPORTED)
  set_target_properties(opencv::${comp} PROPERTIES
    IMPORTED_LOCATION ${OpenCV_${comp}_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${OpenCV_INCLUDE_DIR})
endforeach()
