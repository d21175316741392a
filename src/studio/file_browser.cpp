// The in-window file browser's listing, filters, places and accept rules (GL-free).
#include "anamorph/studio/file_browser.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <system_error>

#include "anamorph/core/error.h"
#include "anamorph/io/builtin_models.h"

namespace anamorph::studio {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// Every format load_model reads (model_io.h): splats .ply .splat .spz .ksplat, SOG as .sog or a folder's
// meta.json (a whole name, see FileFilter::matches), glTF with KHR_gaussian_splatting; meshes .obj .ply
// .off .gltf .glb.
const std::vector<std::string> kSplatRead = {".ply", ".splat",    ".spz", ".ksplat",
                                             ".sog", "meta.json", ".glb", ".gltf"};
const std::vector<std::string> kMeshRead = {".obj", ".ply", ".off", ".gltf", ".glb"};
// What save_model writes: every splat format but .ksplat (read only); a SOG folder by its meta.json.
const std::vector<std::string> kSplatWrite = {".ply", ".spz", ".splat", ".sog", ".glb", ".gltf", "meta.json"};
const std::vector<std::string> kMeshWrite = {".obj", ".glb", ".gltf", ".ply", ".off"};
const std::string kProjectSuffix = ".anamorph.json";

}  // namespace

const char* browse_purpose_name(BrowsePurpose purpose) {
  switch (purpose) {
    case BrowsePurpose::kOpen:
      return "open";
    case BrowsePurpose::kSaveProject:
      return "save-as";
    case BrowsePurpose::kBake:
      return "bake";
    case BrowsePurpose::kExport:
      return "export";
    case BrowsePurpose::kReference:
      return "reference";
    case BrowsePurpose::kOpenPath:
      return "shot-open";
    case BrowsePurpose::kSavePath:
      return "shot-save";
    case BrowsePurpose::kSaveNerfstudio:
      return "shot-nerfstudio";
  }
  return "?";
}

BrowsePurpose parse_browse_purpose(const std::string& name) {
  for (const BrowsePurpose p : {BrowsePurpose::kOpen, BrowsePurpose::kSaveProject, BrowsePurpose::kBake,
                                BrowsePurpose::kExport, BrowsePurpose::kReference, BrowsePurpose::kOpenPath,
                                BrowsePurpose::kSavePath, BrowsePurpose::kSaveNerfstudio})
    if (name == browse_purpose_name(p)) return p;
  throw InputError("unknown file dialog '" + name +
                   "' (open, save-as, bake, export, reference, shot-open, shot-save or shot-nerfstudio)");
}

bool is_save_purpose(BrowsePurpose purpose) {
  return purpose == BrowsePurpose::kSaveProject || purpose == BrowsePurpose::kBake ||
         purpose == BrowsePurpose::kExport || purpose == BrowsePurpose::kSavePath ||
         purpose == BrowsePurpose::kSaveNerfstudio;
}

bool FileFilter::matches(const std::string& file_name) const {
  if (suffixes.empty()) return true;
  const std::string l = lower(file_name);
  // A suffix starting with '.' needs a name before it; any other (meta.json) is a whole file name.
  return std::any_of(suffixes.begin(), suffixes.end(), [&](const std::string& s) {
    return s.front() == '.' ? l.size() > s.size() && ends_with(l, s) : l == s;
  });
}

std::string FileFilter::description() const {
  if (suffixes.empty()) return label;
  std::string d = label + " (";
  for (size_t i = 0; i < suffixes.size(); ++i)
    d += std::string(i ? " " : "") + (suffixes[i].front() == '.' ? "*" : "") + suffixes[i];
  return d + ")";
}

std::vector<FileFilter> browse_filters(BrowsePurpose purpose, bool mesh_model) {
  const FileFilter all{"All files", {}};
  switch (purpose) {
    case BrowsePurpose::kOpen: {
      std::vector<std::string> every = {kProjectSuffix};
      for (const auto* list : {&kSplatRead, &kMeshRead})
        for (const std::string& s : *list)
          if (std::find(every.begin(), every.end(), s) == every.end()) every.push_back(s);
      return {{"Models and projects", every},
              {"Projects", {kProjectSuffix}},
              {"Splat models", kSplatRead},
              {"Mesh models", kMeshRead},
              all};
    }
    case BrowsePurpose::kSaveProject:
      return {{"Projects", {kProjectSuffix}}, all};
    case BrowsePurpose::kBake:
      return {mesh_model ? FileFilter{"Mesh models", kMeshWrite} : FileFilter{"Splat models", kSplatWrite},
              all};
    case BrowsePurpose::kExport:
      return {{"Videos", {".mp4", ".gif"}}, {"MP4 video", {".mp4"}}, {"Animated GIF", {".gif"}}, all};
    case BrowsePurpose::kReference:
      return {{"Images", {".png", ".jpg", ".jpeg"}}, all};
    case BrowsePurpose::kOpenPath:
      return {{"Camera paths", {".json", ".gltf", ".glb"}},
              {"JSON paths", {".json"}},
              {"glTF", {".gltf", ".glb"}},
              all};
    case BrowsePurpose::kSavePath:
      return {{"Keyframe files", {".json"}}, all};
    case BrowsePurpose::kSaveNerfstudio:
      return {{"nerfstudio camera paths", {".json"}}, all};
  }
  return {all};
}

FolderListing list_folder(const fs::path& folder, const FileFilter& filter, bool show_hidden) {
  FolderListing out;
  std::error_code ec;
  fs::path abs = fs::absolute(folder, ec);
  out.folder = (ec ? folder : abs).lexically_normal();
  if (out.folder.has_relative_path() && out.folder.filename().empty())
    out.folder = out.folder.parent_path();  // "/a/b/" → "/a/b"
  const fs::file_status st = fs::status(out.folder, ec);
  if (ec || !fs::exists(st)) {
    const bool missing = !ec || ec == std::errc::no_such_file_or_directory;
    out.error = missing ? "no folder " + quoted(out.folder)
                        : "cannot read folder " + quoted(out.folder) + ": " + ec.message();
    return out;
  }
  if (!fs::is_directory(st)) {
    out.error = quoted(out.folder) + " is not a folder";
    return out;
  }
  fs::directory_iterator it(out.folder, ec);
  for (; !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const fs::directory_entry& e = *it;
    BrowserEntry b;
    b.name = e.path().filename().string();
    if (!show_hidden && !b.name.empty() && b.name[0] == '.') {
      ++out.hidden;
      continue;
    }
    std::error_code ec2;
    b.folder = e.is_directory(ec2);  // follows links; a broken link is listed as a file
    if (!b.folder) {
      if (!filter.matches(b.name)) {
        ++out.filtered;
        continue;
      }
      if (e.is_regular_file(ec2)) b.size = e.file_size(ec2);
      if (ec2) b.size = 0;
    }
    out.entries.push_back(std::move(b));
  }
  if (ec) {
    out.entries.clear();
    out.hidden = out.filtered = 0;
    out.error = "cannot read folder " + quoted(out.folder) + ": " + ec.message();
    return out;
  }
  std::sort(out.entries.begin(), out.entries.end(), [](const BrowserEntry& a, const BrowserEntry& b) {
    if (a.folder != b.folder) return a.folder;
    const std::string la = lower(a.name), lb = lower(b.name);
    return la != lb ? la < lb : a.name < b.name;
  });
  return out;
}

std::optional<fs::path> home_folder() {
  const char* h = std::getenv("HOME");
  std::error_code ec;
  if (h == nullptr || *h == '\0' || !fs::is_directory(h, ec)) return std::nullopt;
  return fs::path(h).lexically_normal();
}

std::vector<BrowserPlace> browser_places(const std::vector<std::string>& recent) {
  std::vector<BrowserPlace> out;
  auto add = [&](const std::string& label, const fs::path& folder) {
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return;
    for (const BrowserPlace& p : out)
      if (p.folder == folder) return;
    out.push_back({label, folder});
  };
  if (const auto home = home_folder()) add("Home", *home);
  for (const std::string& r : recent) {
    if (r.empty() || is_builtin_model(r)) continue;
    std::error_code ec;
    const fs::path folder = fs::absolute(r, ec).lexically_normal().parent_path();
    if (ec || folder.empty()) continue;
    add(folder.filename().empty() ? folder.string() : folder.filename().string(), folder);
  }
  return out;
}

FileBrowser::FileBrowser(BrowsePurpose purpose, const fs::path& start, bool mesh_model)
    : purpose_(purpose), filters_(browse_filters(purpose, mesh_model)) {
  std::error_code ec;
  if (start.empty() || !list(start)) {
    const fs::path cwd = fs::current_path(ec);
    if (ec || !list(cwd)) listing_ = list_folder(start.empty() ? fs::path("/") : start, filters_[0]);
  }
  error_.clear();
}

bool FileBrowser::list(const fs::path& folder) {
  FolderListing l = list_folder(folder, filters_[filter_], show_hidden_);
  if (!l.error.empty()) {
    error_ = l.error;
    return false;
  }
  listing_ = std::move(l);
  error_.clear();
  return true;
}

void FileBrowser::set_filter(size_t index) {
  filter_ = std::min(index, filters_.size() - 1);
  refresh();
}

void FileBrowser::set_show_hidden(bool show) {
  show_hidden_ = show;
  refresh();
}

void FileBrowser::refresh() {
  const fs::path f = listing_.folder;
  if (!list(f)) {  // the folder went away or became unreadable: show why, with no entries
    listing_ = list_folder(f, filters_[filter_], show_hidden_);
    error_.clear();
  }
}

fs::path FileBrowser::resolve(const std::string& typed) const {
  fs::path p(typed);
  if (typed == "~" || typed.rfind("~/", 0) == 0) {
    if (const auto home = home_folder()) p = *home / typed.substr(typed.size() > 1 ? 2 : 1);
  }
  p = (p.is_absolute() ? p : listing_.folder / p).lexically_normal();
  if (p.has_relative_path() && p.filename().empty()) p = p.parent_path();  // "a/b/" → "a/b"
  return p;
}

bool FileBrowser::go_to(const std::string& folder) { return list(resolve(folder.empty() ? "." : folder)); }

bool FileBrowser::up() {
  const fs::path parent = listing_.folder.parent_path();
  if (parent.empty() || parent == listing_.folder) return false;
  return list(parent);
}

BrowseOutcome FileBrowser::accept(const std::string& typed) {
  using Kind = BrowseOutcome::Kind;
  auto fail = [](std::string m) { return BrowseOutcome{Kind::kError, {}, std::move(m)}; };
  if (typed.empty()) return fail(saving() ? "no file name given" : "no file picked");
  fs::path p = resolve(typed);
  std::error_code ec;
  if (purpose_ == BrowsePurpose::kOpen && is_builtin_model(typed) && !fs::exists(p, ec))
    return {Kind::kChosen, typed, ""};
  if (fs::is_directory(p, ec)) {
    if (go_to(p.string())) return {Kind::kEntered, listing_.folder, ""};
    return fail(error_);
  }
  if (!saving()) {
    if (fs::exists(p, ec)) return {Kind::kChosen, p, ""};
    return fail("no file " + quoted(p));
  }
  const fs::path parent = p.parent_path();
  if (!fs::is_directory(parent, ec)) return fail("no folder " + quoted(parent) + " to save in");
  if (purpose_ == BrowsePurpose::kExport && typed.back() == '/')
    return {Kind::kChosen, p / "", ""};  // a new folder for the frames (the writer creates it)
  std::string name = p.filename().string();
  const FileFilter& accepted = filters_[0];
  if (!accepted.matches(name)) {
    const std::string ext = fs::path(name).extension().string();
    if (purpose_ == BrowsePurpose::kSaveProject) {
      name += kProjectSuffix;
    } else if (ext.empty()) {
      const FileFilter& f = filters_[filter_].suffixes.empty() ? accepted : filters_[filter_];
      name += f.suffixes[0];
    } else {
      std::string list;
      for (const std::string& s : accepted.suffixes) list += " " + s;
      return fail("'" + ext + "' is not a format this can be written as (" + list.substr(1) +
                  (purpose_ == BrowsePurpose::kExport ? ", or a folder: NAME/" : "") + ")");
    }
  }
  p = parent / name;
  if (fs::is_directory(p, ec)) return fail(quoted(p) + " is a folder");
  if (fs::exists(p, ec)) return {Kind::kConfirmOverwrite, p, quoted(p) + " exists. Replace it?"};
  return {Kind::kChosen, p, ""};
}

BrowseOutcome FileBrowser::accept_current_folder() {
  using Kind = BrowseOutcome::Kind;
  if (purpose_ != BrowsePurpose::kExport)
    return {Kind::kError, {}, std::string("the ") + browse_purpose_name(purpose_) + " dialog takes a file"};
  const fs::path dir = listing_.folder / "";
  std::error_code ec;
  size_t frames = 0;
  for (fs::directory_iterator it(listing_.folder, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.rfind("frame_", 0) == 0 && ends_with(lower(n), ".png")) ++frames;
  }
  if (frames > 0)
    return {
        Kind::kConfirmOverwrite, dir,
        quoted(listing_.folder) + " holds " + std::to_string(frames) + " frame_*.png files. Replace them?"};
  return {Kind::kChosen, dir, ""};
}

}  // namespace anamorph::studio
