// The studio's files besides the project: the autosave kept beside a project (and the recovery offer
// at start), and the recent-files list in the user's configuration folder.
#pragma once

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "anamorph/studio/document.h"

namespace anamorph::studio {

// ~/.config/anamorph (or $XDG_CONFIG_HOME/anamorph); throws InputError when neither variable is set.
std::filesystem::path config_folder();

// Where a project's autosave goes: "NAME.anamorph.json" → "NAME.autosave.json" beside it (any other
// name: NAME + ".autosave.json"); an untitled project autosaves to config_folder()/untitled.autosave.json.
std::filesystem::path autosave_path(const std::filesystem::path& project_path);

// An autosave worth offering for recovery at start: it exists, parses as a project and is newer than
// the project file (or the project file is gone). nullopt otherwise.
std::optional<std::filesystem::path> recovery_candidate(const std::filesystem::path& project_path);

struct AutosaveOptions {
  double interval_s = 30.0;  // seconds between autosaves of a dirty document (> 0)
};

// Writes the document's project to its autosave path (atomically) every interval while it is dirty
// and has changed since the last autosave; the UI calls tick() once per frame.
class Autosaver {
 public:
  using Clock = std::chrono::steady_clock;
  explicit Autosaver(AutosaveOptions options = {});
  // Returns the path written, or nullopt when nothing was due. Throws IoError when writing fails.
  std::optional<std::filesystem::path> tick(const Document& doc, Clock::time_point now = Clock::now());
  // Removes the document's autosave (after a successful save or a clean exit).
  static void discard(const Document& doc);

 private:
  AutosaveOptions options_;
  Clock::time_point last_{};
  bool started_ = false;
  uint64_t last_revision_ = ~0ull;  // the document's field_revision() at the last autosave
};

// The most recently opened files, newest first, without duplicates, at most `capacity`.
// File: {"recent": ["/abs/path", ...]}; a missing file is an empty list, a malformed one throws
// FormatError naming it.
class RecentFiles {
 public:
  explicit RecentFiles(std::filesystem::path file, size_t capacity = 10);
  void load();
  void save() const;                          // atomic; creates the folder
  void add(const std::string& path_or_name);  // absolute paths for files, built-in names as they are
  void remove(const std::string& path);
  const std::vector<std::string>& entries() const { return entries_; }
  const std::filesystem::path& file() const { return file_; }

 private:
  std::filesystem::path file_;
  size_t capacity_;
  std::vector<std::string> entries_;
};

}  // namespace anamorph::studio
