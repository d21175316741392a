# anamorph::field — view-dependent deformation fields: lifting 2D warps to 3D, view bases, blending.
anamorph_module(field
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/view_basis.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/field_view.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/lift.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/analytic_warps.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/grid_affine_warp.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/view_triangulation.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/vdg_identity_views.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/field_layer.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/turn_layer.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/deformation_field.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/field_gpu_data.cpp
  PUBLIC_DEPS anamorph::core
  PRIVATE_DEPS TBB::tbb)
# The hot loops are branch-free selects; without this GCC will not if-convert (and so not vectorise)
# them for fear of raising floating-point exceptions, which the library never inspects.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/deformation_field.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
