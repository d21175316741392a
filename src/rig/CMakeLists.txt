# anamorph::rig — 2D rigs: silhouette, quality triangulation, bounded biharmonic weights, the
# piecewise-affine warp φ, rig files and handle scripts.
anamorph_module(rig
  SOURCES silhouette.cpp region.cpp part_select.cpp triangulate.cpp bbw.cpp rig.cpp rig_warp.cpp rig_warp_float.cpp point_location.cpp rig_io.cpp handle_script.cpp preview.cpp
  PUBLIC_DEPS anamorph::core
  PRIVATE_DEPS CGAL::CGAL opencv::core opencv::imgproc TBB::tbb nlohmann_json::nlohmann_json)
