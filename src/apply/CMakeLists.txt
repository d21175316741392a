# anamorph::apply — applying deformation fields to splats (μ, Σ, SH) and meshes.
anamorph_module(apply
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/apply_splats.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/splat_deformer.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/apply_mesh.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/character_field.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/character_lanes.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/bind_splats.cpp
  PUBLIC_DEPS anamorph::field anamorph::model anamorph::anim
  PRIVATE_DEPS TBB::tbb)
