// Autosave, recovery and recent files.
#include "anamorph/studio/session_files.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"

namespace anamorph::studio {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path config_folder() {
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x) return fs::path(x) / "anamorph";
  if (const char* h = std::getenv("HOME"); h && *h) return fs::path(h) / ".config" / "anamorph";
  throw InputError("neither XDG_CONFIG_HOME nor HOME is set: no folder for the studio's settings");
}

fs::path autosave_path(const fs::path& project_path) {
  if (project_path.empty()) return config_folder() / "untitled.autosave.json";
  std::string name = project_path.filename().string();
  const std::string suffix = ".anamorph.json";
  if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
    name.resize(name.size() - suffix.size());
  return project_path.parent_path() / (name + ".autosave.json");
}

std::optional<fs::path> recovery_candidate(const fs::path& project_path) {
  std::error_code ec;
  const fs::path a = autosave_path(project_path);
  if (!fs::is_regular_file(a, ec)) return std::nullopt;
  if (!project_path.empty() && fs::exists(project_path, ec) &&
      fs::last_write_time(a, ec) <= fs::last_write_time(project_path, ec))
    return std::nullopt;
  try {
    load_project(a);
  } catch (const Error&) {
    return std::nullopt;  // a broken autosave is not worth offering
  }
  return a;
}

Autosaver::Autosaver(AutosaveOptions options) : options_(options) {
  if (!(options_.interval_s > 0))
    throw InputError("autosave interval must be positive, got " + std::to_string(options_.interval_s));
}

std::optional<fs::path> Autosaver::tick(const Document& doc, Clock::time_point now) {
  if (!started_) {
    started_ = true;
    last_ = now;
  }
  if (!doc.dirty() || doc.field_revision() == last_revision_) return std::nullopt;
  if (std::chrono::duration<double>(now - last_).count() < options_.interval_s) return std::nullopt;
  const fs::path target = autosave_path(doc.path());
  Project p = doc.project();
  // Beside the project the relative model path stays valid; elsewhere store it absolute.
  if (doc.path().empty()) p.model_path = resolve_model_path(p, fs::current_path() / "untitled.anamorph.json");
  fs::create_directories(target.parent_path());
  save_project(target, p);
  last_ = now;
  last_revision_ = doc.field_revision();
  return target;
}

void Autosaver::discard(const Document& doc) {
  std::error_code ec;
  fs::remove(autosave_path(doc.path()), ec);
}

RecentFiles::RecentFiles(fs::path file, size_t capacity) : file_(std::move(file)), capacity_(capacity) {
  if (capacity_ == 0) throw InputError("recent files: capacity must be at least 1");
}

void RecentFiles::load() {
  entries_.clear();
  std::ifstream in(file_);
  if (!in) return;
  std::stringstream ss;
  ss << in.rdbuf();
  json j;
  try {
    j = json::parse(ss.str());
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number beyond double
    throw FormatError("recent files '" + file_.string() + "': not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("recent") || !j["recent"].is_array())
    throw FormatError("recent files '" + file_.string() + "': expected {\"recent\": [...]}");
  for (const auto& e : j["recent"]) {
    if (!e.is_string()) throw FormatError("recent files '" + file_.string() + "': entries must be strings");
    if (entries_.size() < capacity_ && std::find(entries_.begin(), entries_.end(), e) == entries_.end())
      entries_.push_back(e.get<std::string>());
  }
}

void RecentFiles::save() const {
  fs::create_directories(file_.parent_path());
  json j;
  j["recent"] = entries_;
  write_file_atomically(file_, j.dump(2) + "\n");
}

void RecentFiles::add(const std::string& path_or_name) {
  const bool builtin = is_builtin_model(path_or_name);
  const std::string entry = builtin ? path_or_name : fs::absolute(path_or_name).lexically_normal().string();
  remove(entry);
  entries_.insert(entries_.begin(), entry);
  if (entries_.size() > capacity_) entries_.resize(capacity_);
}

void RecentFiles::remove(const std::string& path) {
  entries_.erase(std::remove(entries_.begin(), entries_.end(), path), entries_.end());
}

}  // namespace anamorph::studio
