# One static library per module; anamorph::anamorph is the whole GL-free library.
anamorph_module(core
  SOURCES core/camera.cpp core/huge_pages.cpp core/simd.cpp core/warp2d.cpp
  PUBLIC_DEPS Eigen3::Eigen)

anamorph_module(model
  SOURCES model/splat_cloud.cpp model/splat_validity.cpp model/mesh.cpp model/model.cpp model/demo_model.cpp model/demo_edits.cpp model/framing.cpp
          model/sh_rotation.cpp model/up_axis.cpp model/skeleton.cpp model/demo_character.cpp model/splat_skin.cpp
  PUBLIC_DEPS anamorph::core
  PRIVATE_DEPS TBB::tbb)

# Every module is required: a missing folder is a configure error.
foreach(mod anim io rig field apply project render view studio)
  add_subdirectory(${mod})
endforeach()

add_library(anamorph_all INTERFACE)
add_library(anamorph::anamorph ALIAS anamorph_all)
target_link_libraries(anamorph_all INTERFACE anamorph::core anamorph::model anamorph::anim anamorph::io anamorph::rig
                      anamorph::field anamorph::apply anamorph::project)
