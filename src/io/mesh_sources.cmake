# Mesh, image and model-dispatch sources of anamorph::io (paths relative to src/).
list(APPEND IO_SOURCES io/mesh_io.cpp io/gltf_skin.cpp io/gltf_anim.cpp io/gltf_skin_write.cpp io/shot_gltf.cpp io/mesh_file_checks.cpp io/mesh_ply.cpp io/image_io.cpp io/model_io.cpp)
