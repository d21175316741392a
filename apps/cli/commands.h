// The `anamorph` subcommands. Each lives in its own cmd_<name>.cpp and registers itself on the app.
#pragma once

namespace CLI {
class App;
}

namespace anamorph::cli {

void add_info_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_render_command(CLI::App& app);

}  // namespace anamorph::cli
