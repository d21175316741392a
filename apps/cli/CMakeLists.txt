# The `anamorph` command line: one file per subcommand.
add_executable(anamorph
  main.cpp
  cli_util.cpp
  character_view.cpp
  cmd_info.cpp
  cmd_convert.cpp
  cmd_render.cpp
  cmd_project.cpp
  cmd_turntable.cpp
  cmd_demo.cpp
  cmd_rig.cpp
  cmd_warp.cpp
  cmd_benchmark.cpp
  cmd_export_web.cpp
  cmd_shot.cpp
  cmd_bind.cpp
  cmd_turn.cpp
  turntable.cpp)
target_link_libraries(anamorph PRIVATE anamorph::anamorph anamorph::version anamorph::project anamorph::render anamorph::view CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb)
anamorph_warnings(anamorph)
# export-web's default runtime folder (the player and web/node_modules after `npm ci`).
target_compile_definitions(anamorph PRIVATE ANAMORPH_WEB_DIR="${PROJECT_SOURCE_DIR}/web")
install(TARGETS anamorph RUNTIME DESTINATION bin)
