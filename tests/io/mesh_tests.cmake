# Mesh, image and model-dispatch tests of anamorph::io (paths relative to tests/).
list(APPEND IO_TEST_SOURCES io/test_mesh_io.cpp io/test_mesh_roundtrip.cpp io/test_mesh_gltf.cpp io/test_image_io.cpp io/test_model_io.cpp
  io/test_mesh_ply.cpp io/test_io_limits.cpp)
