// The `anamorph` subcommands. Each lives in its own cmd_<name>.cpp and registers itself on the app.
#pragma once

namespace CLI {
class App;
}

namespace anamorph::cli {

void add_info_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_render_command(CLI::App& app);
void add_project_commands(CLI::App& app);  // new, edit, bake
void add_turntable_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_rig_command(CLI::App& app);   // cmd_rig.cpp
void add_warp_command(CLI::App& app);  // cmd_warp.cpp
void add_benchmark_command(CLI::App& app);
void add_export_web_command(CLI::App& app);  // cmd_export_web.cpp
void add_shot_command(CLI::App& app);        // cmd_shot.cpp
void add_bind_command(CLI::App& app);        // cmd_bind.cpp

}  // namespace anamorph::cli
