# One static library per module; anamorph::anamorph is the whole GL-free library.
anamorph_module(core
  SOURCES core/camera.cpp core/simd.cpp core/warp2d.cpp
  PUBLIC_DEPS Eigen3::Eigen)

anamorph_module(model
  SOURCES model/splat_cloud.cpp model/splat_validity.cpp model/mesh.cpp model/model.cpp model/demo_model.cpp
  PUBLIC_DEPS anamorph::core
  PRIVATE_DEPS TBB::tbb)

# Modules below are added by their owners as they land (io, rig, field, apply, render).
foreach(mod io rig field apply project render view studio)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${mod}/CMakeLists.txt)
    add_subdirectory(${mod})
  endif()
endforeach()

add_library(anamorph_all INTERFACE)
add_library(anamorph::anamorph ALIAS anamorph_all)
target_link_libraries(anamorph_all INTERFACE anamorph::core anamorph::model)
foreach(mod io rig field apply project)
  if(TARGET anamorph_${mod})
    target_link_libraries(anamorph_all INTERFACE anamorph::${mod})
  endif()
endforeach()
