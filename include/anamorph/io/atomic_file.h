// Writing files so that a crash or an error never leaves a half-written file behind: everything goes
// to a temporary in the destination's folder, which is renamed over the destination only on success.
#pragma once

#include <filesystem>
#include <functional>
#include <string_view>

namespace anamorph {

// Calls write(tmp_path) and renames tmp_path to path when it returns; removes the temporary and
// rethrows when it throws. Throws IoError when the folder is not writable or the rename fails.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

// Convenience: writes bytes atomically.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace anamorph
