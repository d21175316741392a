anamorph_test(rig SOURCES test_silhouette_mesh.cpp DEPS anamorph::rig opencv::core opencv::imgproc)
