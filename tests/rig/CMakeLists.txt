anamorph_test(rig SOURCES test_silhouette_mesh.cpp test_rig_crossings.cpp test_bbw.cpp test_rig_warp.cpp test_rig_io.cpp test_handle_script.cpp
          test_preview.cpp test_lbs_conventions.cpp test_region.cpp test_rig_shapes.cpp DEPS anamorph::rig opencv::core opencv::imgproc nlohmann_json::nlohmann_json)
anamorph_test_simd_levels(rig)
