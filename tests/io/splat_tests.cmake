# Tests of the splat-file half of anamorph::io; paths relative to tests/.
list(APPEND IO_TEST_SOURCES
  io/test_splat_ply.cpp
  io/test_splat_ply_errors.cpp
  io/test_splat_formats.cpp
  io/test_splat_spz_write.cpp
  io/test_splat_bad_values.cpp
  io/test_splat_attrs.cpp
  io/test_splat_ksplat.cpp)
