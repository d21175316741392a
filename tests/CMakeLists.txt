include(GoogleTest)
anamorph_test(core SOURCES core/test_camera.cpp model/test_splat_cloud.cpp model/test_demo_model.cpp DEPS anamorph::model)
# The model's own math: up axes and SH rotation (its vector kernels at every level).
anamorph_test(model SOURCES model/test_up_axis.cpp model/test_sh_rotation.cpp DEPS anamorph::model)
anamorph_test_simd_levels(model)
foreach(mod io rig field apply project render view cli studio)
  add_subdirectory(${mod})
endforeach()
add_subdirectory(install)
