// The studio's in-window file browser (GL-free part): listing, filters, hidden files, going up and
// into folders, unreadable folders, places, and what Open / Save do with a name.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "anamorph/core/error.h"
#include "anamorph/studio/file_browser.h"
#include "anamorph/studio/script.h"
#include "scoped_temp_dir.h"

namespace anamorph::studio {
namespace {

namespace fs = std::filesystem;
using Kind = BrowseOutcome::Kind;

void touch(const fs::path& p, const std::string& bytes = "x") { std::ofstream(p, std::ios::binary) << bytes; }

// Names as the browser shows them: folders with a trailing '/'.
std::vector<std::string> names(const FolderListing& l) {
  std::vector<std::string> out;
  for (const BrowserEntry& e : l.entries) out.push_back(e.name + (e.folder ? "/" : ""));
  return out;
}

// A folder with files of several kinds, a hidden file and folder, and sub-folders.
void fill(const fs::path& d) {
  for (const char* f : {"zeta.PLY", "bunny.ply", "Alpha.spz", "scene.splat", "mesh.obj", "mesh.mtl",
                        "car.glb", "car.gltf", "cube.off", "shot.anamorph.json", "notes.txt", "photo.JPG",
                        "ref.png", "movie.mp4", "plain.json", ".hidden.ply"})
    touch(d / f);
  touch(d / "bunny.ply", std::string(1234, 'b'));
  for (const char* s : {"renders", "Assets", ".cache", "b_folder.ply"}) fs::create_directory(d / s);
}

TEST(FileBrowser, ListsFoldersFirstThenFilesByNameIgnoringCase) {
  const test::ScopedTempDir tmp("browse_list");
  fill(tmp.path());
  const FolderListing l = list_folder(tmp.path(), FileFilter{"All files", {}});
  EXPECT_TRUE(l.error.empty()) << l.error;
  EXPECT_EQ(l.folder, tmp.path());
  const std::vector<std::string> want = {
      "Assets/",   "b_folder.ply/", "renders/", "Alpha.spz",   "bunny.ply",          "car.glb",
      "car.gltf",  "cube.off",      "mesh.mtl", "mesh.obj",    "movie.mp4",          "notes.txt",
      "photo.JPG", "plain.json",    "ref.png",  "scene.splat", "shot.anamorph.json", "zeta.PLY"};
  EXPECT_EQ(names(l), want);
  EXPECT_EQ(l.hidden, 2u);  // .hidden.ply and .cache/
  EXPECT_EQ(l.filtered, 0u);
  for (const BrowserEntry& e : l.entries)
    if (e.name == "bunny.ply") {
      EXPECT_EQ(e.size, 1234u);
    }
  const FolderListing h = list_folder(tmp.path() / "", FileFilter{"All files", {}}, true);
  EXPECT_EQ(h.folder, tmp.path());  // a trailing separator is dropped
  EXPECT_EQ(h.hidden, 0u);
  EXPECT_EQ(h.entries.size(), want.size() + 2);
  EXPECT_EQ(names(h)[0], ".cache/");
}

TEST(FileBrowser, FiltersByTheFormatsEachDialogTakes) {
  const test::ScopedTempDir tmp("browse_filter");
  fill(tmp.path());
  auto listed = [&](BrowsePurpose p, size_t filter, bool mesh = false) {
    return names(list_folder(tmp.path(), browse_filters(p, mesh).at(filter)));
  };
  const std::vector<std::string> folders = {"Assets/", "b_folder.ply/", "renders/"};
  auto with_folders = [&](std::vector<std::string> files) {
    std::vector<std::string> v = folders;
    v.insert(v.end(), files.begin(), files.end());
    return v;
  };
  // Open: projects and every model format we read, extensions in any case; folders always.
  EXPECT_EQ(listed(BrowsePurpose::kOpen, 0),
            with_folders({"Alpha.spz", "bunny.ply", "car.glb", "car.gltf", "cube.off", "mesh.obj",
                          "scene.splat", "shot.anamorph.json", "zeta.PLY"}));
  EXPECT_EQ(listed(BrowsePurpose::kOpen, 1), with_folders({"shot.anamorph.json"}));
  EXPECT_EQ(listed(BrowsePurpose::kSaveProject, 0), with_folders({"shot.anamorph.json"}));
  EXPECT_EQ(listed(BrowsePurpose::kBake, 0),
            with_folders({"Alpha.spz", "bunny.ply", "car.glb", "car.gltf", "scene.splat", "zeta.PLY"}));
  EXPECT_EQ(listed(BrowsePurpose::kBake, 0, true),
            with_folders({"bunny.ply", "car.glb", "car.gltf", "cube.off", "mesh.obj", "zeta.PLY"}));
  EXPECT_EQ(listed(BrowsePurpose::kExport, 0), with_folders({"movie.mp4"}));
  EXPECT_EQ(listed(BrowsePurpose::kReference, 0), with_folders({"photo.JPG", "ref.png"}));
  const FolderListing l = list_folder(tmp.path(), browse_filters(BrowsePurpose::kReference)[0]);
  EXPECT_EQ(l.filtered, 13u);  // 15 visible files, 2 images
  // "All files" comes last everywhere.
  for (const BrowsePurpose p : {BrowsePurpose::kOpen, BrowsePurpose::kSaveProject, BrowsePurpose::kBake,
                                BrowsePurpose::kExport, BrowsePurpose::kReference}) {
    EXPECT_TRUE(browse_filters(p).back().suffixes.empty());
    EXPECT_EQ(parse_browse_purpose(browse_purpose_name(p)), p);
  }
  EXPECT_THROW(parse_browse_purpose("print"), InputError);
  EXPECT_EQ(browse_filters(BrowsePurpose::kReference)[0].description(), "Images (*.png *.jpg *.jpeg)");
  // A suffix alone is not a match (".ply" is a hidden file, not a PLY).
  EXPECT_FALSE((FileFilter{"x", {".ply"}}).matches(".ply"));
}

// Splat models in every format load_model reads: .sog, a SOG folder's meta.json, .ksplat and glTF
// (with KHR_gaussian_splatting); a SOG folder is entered and its meta.json chosen; bake writes them too.
TEST(FileBrowser, OffersEverySplatFormat) {
  const test::ScopedTempDir tmp("browse_splat_formats");
  for (const char* f : {"a.sog", "b.KSPLAT", "c.glb", "d.gltf", "e.spz", "notes.txt", "meta.json.txt"})
    touch(tmp.path() / f);
  fs::create_directory(tmp.path() / "scene");
  touch(tmp.path() / "scene" / "meta.json");
  touch(tmp.path() / "scene" / "means_l.webp");
  const std::vector<std::string> splats = {"scene/", "a.sog", "b.KSPLAT", "c.glb", "d.gltf", "e.spz"};
  for (size_t filter : {size_t{0}, size_t{2}}) {  // "Models and projects", "Splat models"
    SCOPED_TRACE(browse_filters(BrowsePurpose::kOpen).at(filter).label);
    EXPECT_EQ(names(list_folder(tmp.path(), browse_filters(BrowsePurpose::kOpen).at(filter))), splats);
    EXPECT_EQ(names(list_folder(tmp.path() / "scene", browse_filters(BrowsePurpose::kOpen).at(filter))),
              std::vector<std::string>{"meta.json"});
  }
  EXPECT_NE(browse_filters(BrowsePurpose::kOpen)[2].description().find("*.sog meta.json *.glb"),
            std::string::npos)
      << browse_filters(BrowsePurpose::kOpen)[2].description();
  FileBrowser b(BrowsePurpose::kOpen, tmp.path());
  EXPECT_EQ(b.accept("scene").kind, Kind::kEntered);
  const BrowseOutcome o = b.accept("meta.json");
  EXPECT_EQ(o.kind, Kind::kChosen);
  EXPECT_EQ(o.path, tmp.path() / "scene" / "meta.json");
  // Bake of a splat model: the formats save_model writes (not .ksplat, which is read only).
  EXPECT_EQ(names(list_folder(tmp.path(), browse_filters(BrowsePurpose::kBake, false).at(0))),
            (std::vector<std::string>{"scene/", "a.sog", "c.glb", "d.gltf", "e.spz"}));
  FileBrowser k(BrowsePurpose::kBake, tmp.path());
  EXPECT_EQ(k.accept("out.sog").kind, Kind::kChosen);
  EXPECT_EQ(k.accept("out.ksplat").kind, Kind::kError);
}

TEST(FileBrowser, GoesIntoAndUpAndKeepsItsPlaceOnAnUnreadableFolder) {
  const test::ScopedTempDir tmp("browse_nav");
  fill(tmp.path());
  touch(tmp.path() / "renders" / "frame_00000.png");
  FileBrowser b(BrowsePurpose::kOpen, tmp.path());
  EXPECT_EQ(b.folder(), tmp.path());
  EXPECT_TRUE(b.error().empty());
  EXPECT_TRUE(b.go_to("renders"));
  EXPECT_EQ(b.folder(), tmp.path() / "renders");
  EXPECT_TRUE(b.listing().entries.empty());  // a .png is not a model
  b.set_filter(b.filters().size() - 1);      // All files
  EXPECT_EQ(names(b.listing()), std::vector<std::string>{"frame_00000.png"});
  EXPECT_TRUE(b.up());
  EXPECT_EQ(b.folder(), tmp.path());
  EXPECT_TRUE(b.go_to("renders/../Assets"));
  EXPECT_EQ(b.folder(), tmp.path() / "Assets");
  EXPECT_TRUE(b.go_to(".."));
  EXPECT_EQ(b.folder(), tmp.path());
  // Missing, not a folder: a message, the browser stays.
  EXPECT_FALSE(b.go_to("nowhere"));
  EXPECT_EQ(b.error(), "no folder '" + (tmp.path() / "nowhere").string() + "'");
  EXPECT_EQ(b.folder(), tmp.path());
  EXPECT_EQ(b.listing().entries.size(), 18u);
  EXPECT_FALSE(b.go_to("notes.txt"));
  EXPECT_EQ(b.error(), "'" + (tmp.path() / "notes.txt").string() + "' is not a folder");
  EXPECT_TRUE(b.go_to(tmp.path().string()));
  EXPECT_TRUE(b.error().empty());
  // Unreadable (mode 000). Privileged users (root) read it anyway; then it lists like any folder.
  const fs::path locked = tmp.path() / "locked";
  fs::create_directory(locked);
  touch(locked / "inside.ply");
  fs::permissions(locked, fs::perms::none);
  const bool privileged = ::access(locked.c_str(), R_OK) == 0;
  const FolderListing l = list_folder(locked, FileFilter{"All files", {}});
  if (!privileged) {
    EXPECT_EQ(l.error, "cannot read folder '" + locked.string() + "': Permission denied");
    EXPECT_TRUE(l.entries.empty());
    EXPECT_FALSE(b.go_to("locked"));
    EXPECT_EQ(b.folder(), tmp.path());
    EXPECT_EQ(b.error(), l.error);
  } else {
    EXPECT_TRUE(l.error.empty());
    EXPECT_EQ(names(l), std::vector<std::string>{"inside.ply"});
  }
  fs::permissions(locked, fs::perms::owner_all);
  // A folder that goes away while shown: refresh says so and lists nothing.
  EXPECT_TRUE(b.go_to("renders"));
  fs::remove_all(tmp.path() / "renders");
  b.refresh();
  EXPECT_EQ(b.error(), "no folder '" + (tmp.path() / "renders").string() + "'");
  EXPECT_TRUE(b.listing().entries.empty());
  EXPECT_TRUE(b.up());
  // A start folder that cannot be read: the current folder.
  const FileBrowser c(BrowsePurpose::kOpen, tmp.path() / "nowhere");
  EXPECT_EQ(c.folder(), fs::current_path());
}

TEST(FileBrowser, HiddenEntriesOnlyWhenAskedFor) {
  const test::ScopedTempDir tmp("browse_hidden");
  fill(tmp.path());
  FileBrowser b(BrowsePurpose::kBake, tmp.path());
  EXPECT_EQ(b.listing().hidden, 2u);
  for (const BrowserEntry& e : b.listing().entries) EXPECT_NE(e.name[0], '.');
  b.set_show_hidden(true);
  const std::vector<std::string> n = names(b.listing());
  EXPECT_NE(std::find(n.begin(), n.end(), ".hidden.ply"), n.end());
  EXPECT_NE(std::find(n.begin(), n.end(), ".cache/"), n.end());
}

TEST(FileBrowser, OpenEntersFoldersAndChoosesExistingFiles) {
  const test::ScopedTempDir tmp("browse_open");
  fill(tmp.path());
  FileBrowser b(BrowsePurpose::kOpen, tmp.path());
  BrowseOutcome o = b.accept("renders");
  EXPECT_EQ(o.kind, Kind::kEntered);
  EXPECT_EQ(b.folder(), tmp.path() / "renders");
  o = b.accept("../bunny.ply");
  EXPECT_EQ(o.kind, Kind::kChosen);
  EXPECT_EQ(o.path, tmp.path() / "bunny.ply");
  o = b.accept((tmp.path() / "shot.anamorph.json").string());
  EXPECT_EQ(o.kind, Kind::kChosen);
  EXPECT_EQ(o.path, tmp.path() / "shot.anamorph.json");
  o = b.accept("missing.ply");
  EXPECT_EQ(o.kind, Kind::kError);
  EXPECT_EQ(o.message, "no file '" + (tmp.path() / "renders" / "missing.ply").string() + "'");
  o = b.accept("demo-mesh");  // a built-in model
  EXPECT_EQ(o.kind, Kind::kChosen);
  EXPECT_EQ(o.path, fs::path("demo-mesh"));
  EXPECT_EQ(b.accept("").kind, Kind::kError);
  // "~" is the home folder.
  const char* old_home = std::getenv("HOME");
  const std::string saved = old_home ? old_home : "";
  setenv("HOME", tmp.path().c_str(), 1);
  EXPECT_EQ(b.accept("~/Assets").kind, Kind::kEntered);
  EXPECT_EQ(b.folder(), tmp.path() / "Assets");
  EXPECT_EQ(b.accept("~").kind, Kind::kEntered);
  EXPECT_EQ(b.folder(), tmp.path());
  if (old_home)
    setenv("HOME", saved.c_str(), 1);
  else
    unsetenv("HOME");
}

TEST(FileBrowser, SaveCompletesTheNameAndAsksBeforeOverwriting) {
  const test::ScopedTempDir tmp("browse_save");
  fill(tmp.path());
  FileBrowser s(BrowsePurpose::kSaveProject, tmp.path());
  BrowseOutcome o = s.accept("new");
  EXPECT_EQ(o.kind, Kind::kChosen);
  EXPECT_EQ(o.path, tmp.path() / "new.anamorph.json");
  o = s.accept("v1.2");
  EXPECT_EQ(o.path, tmp.path() / "v1.2.anamorph.json");
  o = s.accept("shot");
  EXPECT_EQ(o.kind, Kind::kConfirmOverwrite);
  EXPECT_EQ(o.path, tmp.path() / "shot.anamorph.json");
  EXPECT_EQ(o.message, "'" + (tmp.path() / "shot.anamorph.json").string() + "' exists. Replace it?");
  EXPECT_EQ(s.accept("shot.anamorph.json").kind, Kind::kConfirmOverwrite);
  EXPECT_EQ(s.accept("renders").kind, Kind::kEntered);
  EXPECT_EQ(s.folder(), tmp.path() / "renders");
  o = s.accept("no/such/folder/x");
  EXPECT_EQ(o.kind, Kind::kError);
  EXPECT_NE(o.message.find("to save in"), std::string::npos);
  // Bake: the filter's first suffix; a foreign extension is refused; the model's kind decides.
  FileBrowser k(BrowsePurpose::kBake, tmp.path());
  EXPECT_EQ(k.accept("baked").path, tmp.path() / "baked.ply");
  EXPECT_EQ(k.accept("baked.SPZ").path, tmp.path() / "baked.SPZ");
  EXPECT_EQ(k.accept("bunny").kind, Kind::kConfirmOverwrite);
  o = k.accept("baked.obj");
  EXPECT_EQ(o.kind, Kind::kError);
  EXPECT_EQ(o.message,
            "'.obj' is not a format this can be written as (.ply .spz .splat .sog .glb .gltf meta.json)");
  FileBrowser km(BrowsePurpose::kBake, tmp.path(), true);
  EXPECT_EQ(km.accept("baked").path, tmp.path() / "baked.obj");
  EXPECT_EQ(km.accept("baked.glb").kind, Kind::kChosen);
  EXPECT_EQ(km.accept("car.glb").kind, Kind::kConfirmOverwrite);
  EXPECT_EQ(km.accept("baked.spz").kind, Kind::kError);
  // Export: .mp4 by default, the GIF filter gives .gif, "NAME/" is a new frames folder.
  FileBrowser e(BrowsePurpose::kExport, tmp.path());
  EXPECT_EQ(e.accept("spin").path, tmp.path() / "spin.mp4");
  e.set_filter(2);
  EXPECT_EQ(e.accept("spin").path, tmp.path() / "spin.gif");
  EXPECT_EQ(e.accept("movie.mp4").kind, Kind::kConfirmOverwrite);
  o = e.accept("frames/");
  EXPECT_EQ(o.kind, Kind::kChosen);
  EXPECT_EQ(o.path.string(), (tmp.path() / "frames").string() + "/");
  EXPECT_EQ(e.accept("spin.avi").kind, Kind::kError);
  // Export into the current folder: asks when frames are there already.
  o = e.accept_current_folder();
  EXPECT_EQ(o.kind, Kind::kChosen);
  EXPECT_EQ(o.path.string(), tmp.path().string() + "/");
  touch(tmp.path() / "frame_00003.png");
  o = e.accept_current_folder();
  EXPECT_EQ(o.kind, Kind::kConfirmOverwrite);
  EXPECT_EQ(o.message, "'" + tmp.path().string() + "' holds 1 frame_*.png files. Replace them?");
  EXPECT_EQ(s.accept_current_folder().kind, Kind::kError);
}

TEST(FileBrowser, PlacesAreHomeAndTheFoldersOfRecentFiles) {
  const test::ScopedTempDir tmp("browse_places");
  fs::create_directories(tmp.path() / "home");
  fs::create_directories(tmp.path() / "work" / "shots");
  const char* old_home = std::getenv("HOME");
  const std::string saved = old_home ? old_home : "";
  setenv("HOME", (tmp.path() / "home").c_str(), 1);
  const std::vector<std::string> recent = {(tmp.path() / "work" / "shots" / "a.anamorph.json").string(),
                                           "demo",
                                           (tmp.path() / "work" / "b.ply").string(),
                                           (tmp.path() / "work" / "shots" / "c.ply").string(),
                                           (tmp.path() / "gone" / "d.ply").string(),
                                           (tmp.path() / "home" / "e.ply").string()};
  const std::vector<BrowserPlace> p = browser_places(recent);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].label, "Home");
  EXPECT_EQ(p[0].folder, tmp.path() / "home");
  EXPECT_EQ(p[1].label, "shots");
  EXPECT_EQ(p[1].folder, tmp.path() / "work" / "shots");
  EXPECT_EQ(p[2].label, "work");
  EXPECT_EQ(p[2].folder, tmp.path() / "work");
  unsetenv("HOME");
  EXPECT_FALSE(home_folder());
  EXPECT_EQ(browser_places(recent).size(), 3u);  // the home folder of e.ply is a recent place now
  if (old_home) setenv("HOME", saved.c_str(), 1);
}

TEST(FileBrowser, ScriptCommandsAreChecked) {
  auto error_of = [](const std::string& text) {
    try {
      parse_script(text, "t");
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of("browse open\nbrowse-cd ..\nbrowse-pick a b.ply\n"),
            "t, line 3: browse-pick takes 1 arguments, got 2");
  EXPECT_EQ(
      error_of("browse export 4\nbrowse reference 0.3\nbrowse-here\nbrowse-confirm yes\n"
               "browse-filter 1\nbrowse-hidden on\nexpect-browse\nexpect-browse a/ b.ply\nbrowse-cancel\n"),
      "");
  EXPECT_EQ(error_of("browse print"),
            "t, line 1: unknown file dialog 'print' (open, save-as, bake, export, reference, shot-open, "
            "shot-save or shot-nerfstudio)");
  EXPECT_EQ(error_of("browse open 3"), "t, line 1: browse open takes no second argument");
  EXPECT_EQ(error_of("browse export 2.5"), "script, line 1: browse: '2.5' is not an index ≥ 0");
  EXPECT_EQ(error_of("browse-confirm maybe"), "t, line 1: browse-confirm takes yes or no, got 'maybe'");
  EXPECT_EQ(error_of("browse-hidden yes"), "t, line 1: browse-hidden takes on or off, got 'yes'");
  EXPECT_EQ(error_of("browse-filter x"), "t, line 1: browse-filter: 'x' is not a finite number");
}

}  // namespace
}  // namespace anamorph::studio
