# anamorph-studio: the authoring GUI (GLFW + Dear ImGui from libimgui-dev + the GL renderer).
find_package(glfw3 3.3 REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
add_executable(anamorph-studio
  main.cpp
  app.cpp
  app_time.cpp
  views.cpp
  overlays.cpp
  app_actions.cpp
  panels.cpp
  file_dialog.cpp
  script_runner.cpp)
target_link_libraries(anamorph-studio PRIVATE
  anamorph::studio_doc anamorph::project anamorph::render anamorph::view anamorph::io anamorph::rig anamorph::version
  glfw PkgConfig::IMGUI PkgConfig::EPOXY CLI11::CLI11)
anamorph_warnings(anamorph-studio)
install(TARGETS anamorph-studio RUNTIME DESTINATION bin)
