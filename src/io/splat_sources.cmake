# Splat-file half of anamorph::io (Inria PLY, .splat, compressed PLY, SPZ); paths relative to src/.
list(APPEND IO_SOURCES
  io/splat_io.cpp
  io/splat_ply_header.cpp
  io/ply_elements.cpp
  io/ply_extra_elements.cpp
  io/file_probe.cpp
  io/splat_ply.cpp
  io/splat_ply_write.cpp
  io/splat_dotsplat.cpp
  io/splat_compressed_ply.cpp
  io/splat_spz.cpp
  io/splat_spz_write.cpp
  io/splat_ksplat.cpp
  io/splat_gltf.cpp
  io/splat_gltf_write.cpp
  io/splat_sog.cpp
  io/splat_sog_write.cpp
  io/sog_codebook.cpp
  io/splat_character_ply.cpp)
