// The studio's in-window file browser, GL-free (the ImGui drawing is in apps/studio/panels.cpp): a
// folder's entries (folders first, then files, each by name), the files filtered by the formats the
// dialog accepts, hidden entries (names starting with '.') left out unless asked for, going up and into
// folders, a path that can be typed, the places beside the list (the home folder and the folders of the
// recent files), and what "Open" / "Save" does with a typed or picked name: a folder is entered, a file
// is chosen, and a save dialog completes the name with the format's suffix and asks before it
// overwrites a file. A folder that cannot be read gives a message and leaves the browser where it was.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace anamorph::studio {

// What the dialog is for; it decides the filters and whether the name may be new.
enum class BrowsePurpose {
  kOpen,            // a model (every format we read) or a project; built-in names (demo, demo-mesh) too
  kSaveProject,     // a project file (.anamorph.json)
  kBake,            // a model file the deformed model can be written to (splat or mesh formats)
  kExport,          // a turntable: .mp4, .gif, or a folder of numbered PNGs
  kReference,       // a reference image (.png, .jpg)
  kOpenPath,        // a camera path for the Shot panel (.json: ours, nerfstudio, SuperSplat; .gltf, .glb)
  kSavePath,        // the shot as our keyframe file (.json)
  kSaveNerfstudio,  // the shot as a nerfstudio camera_path.json
};
// "open", "save-as", "bake", "export", "reference", "shot-open", "shot-save", "shot-nerfstudio"
const char* browse_purpose_name(BrowsePurpose purpose);
// Parses the names above; throws InputError listing them.
BrowsePurpose parse_browse_purpose(const std::string& name);
bool is_save_purpose(BrowsePurpose purpose);  // the name may be new (save as, bake, export, shot saves)

struct FileFilter {
  std::string label;  // "Models and projects"
  // Lower case, with the dot (".anamorph.json"), or a whole file name ("meta.json"); empty: every file.
  std::vector<std::string> suffixes;
  // Whether the file name ends with one of the suffixes, ignoring case (always, without suffixes).
  bool matches(const std::string& file_name) const;
  std::string description() const;  // "Models and projects (*.anamorph.json *.ply ...)"
};

// The filters a dialog offers: the default one first, narrower ones after it, "All files" last.
// kBake lists the formats the model can be written to: mesh_model picks the mesh formats (.obj .ply
// .off .gltf .glb), else the splat formats (.ply .splat .spz).
std::vector<FileFilter> browse_filters(BrowsePurpose purpose, bool mesh_model = false);

struct BrowserEntry {
  std::string name;         // the file name in the folder
  bool folder = false;      // a folder, or a link to one
  std::uintmax_t size = 0;  // bytes, for files (0 when unknown)
};

struct FolderListing {
  std::filesystem::path folder;       // as listed (absolute, normal)
  std::vector<BrowserEntry> entries;  // folders first, then files; each by name, ignoring case
  std::string error;                  // why the folder could not be read, naming it ("" when it was)
  size_t hidden = 0;                  // entries left out because their names start with '.'
  size_t filtered = 0;                // files left out by the filter
};

// Lists a folder: every sub-folder (the filter does not apply to folders) and the files that the
// filter matches. Never throws for a missing, unreadable or non-folder path: the listing has an error.
FolderListing list_folder(const std::filesystem::path& folder, const FileFilter& filter,
                          bool show_hidden = false);

// $HOME when it is set and names a folder.
std::optional<std::filesystem::path> home_folder();

struct BrowserPlace {
  std::string label;  // "Home", or the folder's own name
  std::filesystem::path folder;
};
// The places shown beside the list: the home folder first, then the folders holding the recent files
// (RecentFiles::entries(), newest first; built-in model names skipped), each once and only while it
// exists.
std::vector<BrowserPlace> browser_places(const std::vector<std::string>& recent);

// What accepting a name did.
struct BrowseOutcome {
  enum class Kind {
    kEntered,           // it named a folder: the browser now lists it
    kChosen,            // path is the answer (a file; for kExport a folder path ends with '/')
    kConfirmOverwrite,  // a save dialog's file exists: ask, then confirm_overwrite() or not
    kError,             // message says why (nothing chosen)
  };
  Kind kind = Kind::kError;
  std::filesystem::path path;
  std::string message;
};

class FileBrowser {
 public:
  // Starts in `start` (the current folder when it is empty or cannot be read).
  FileBrowser(BrowsePurpose purpose, const std::filesystem::path& start, bool mesh_model = false);

  BrowsePurpose purpose() const { return purpose_; }
  bool saving() const { return is_save_purpose(purpose_); }
  const std::filesystem::path& folder() const { return listing_.folder; }
  const FolderListing& listing() const { return listing_; }
  const std::vector<FileFilter>& filters() const { return filters_; }
  size_t filter() const { return filter_; }
  void set_filter(size_t index);  // clamped to the filters; re-lists
  bool show_hidden() const { return show_hidden_; }
  void set_show_hidden(bool show);  // re-lists

  // Goes to a folder (absolute, "~/…", or relative to the current one; ".." is up). A folder that
  // cannot be read leaves the browser where it was and returns false with error() saying why.
  bool go_to(const std::string& folder);
  bool up();       // the parent folder (false at the root)
  void refresh();  // lists the current folder again
  // The last navigation's problem ("" after a successful one), else the listing's.
  const std::string& error() const { return error_.empty() ? listing_.error : error_; }

  // Accepts a typed path or a picked entry's name (absolute, "~/…", or relative to the current folder):
  // - a folder is entered (kEntered; for kExport a name ending in '/' that does not exist yet is the
  //   answer: a new folder for the frames);
  // - open dialogs choose an existing file (kOpen also a built-in model name), anything else is an error;
  // - save dialogs complete a name that has no suffix of theirs (project: ".anamorph.json" added to
  //   any other name; bake/export: the current filter's first suffix added to a name without an
  //   extension, a name with a foreign extension refused) and ask before overwriting (kConfirmOverwrite).
  BrowseOutcome accept(const std::string& typed);
  // kExport: the frames go into the current folder (kConfirmOverwrite when it already holds
  // frame_*.png files). Other purposes: an error.
  BrowseOutcome accept_current_folder();

  std::string file_name;  // save dialogs: the name field (the drawing and the script edit it)

 private:
  std::filesystem::path resolve(const std::string& typed) const;
  bool list(const std::filesystem::path& folder);

  BrowsePurpose purpose_;
  std::vector<FileFilter> filters_;
  size_t filter_ = 0;
  bool show_hidden_ = false;
  FolderListing listing_;
  std::string error_;
};

}  // namespace anamorph::studio
