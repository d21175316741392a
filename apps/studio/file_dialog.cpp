// The in-window file dialog of File > Open, Save as, Bake, Export turntable, View > Reference image and
// the Shot panel's path files: its drawing and what accepting it does (the listing, filters and rules
// are the GL-free FileBrowser, anamorph/studio/file_browser.h).
#include <imgui.h>
#include <imgui_stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "anamorph/core/error.h"
#include "anamorph/io/builtin_models.h"
#include "anamorph/io/model_io.h"
#include "anamorph/studio/shot_edit.h"
#include "app.h"

namespace anamorph::studio {

namespace {

const char* dialog_title(BrowsePurpose p) {
  switch (p) {
    case BrowsePurpose::kOpen:
      return "Open a model or project###file dialog";
    case BrowsePurpose::kSaveProject:
      return "Save the project as###file dialog";
    case BrowsePurpose::kBake:
      return "Bake the model as deformed from the free view###file dialog";
    case BrowsePurpose::kExport:
      return "Export a turntable around the free view###file dialog";
    case BrowsePurpose::kReference:
      return "Reference image over panes 1 and 2###file dialog";
    case BrowsePurpose::kOpenPath:
      return "Load a camera path into the shot###file dialog";
    case BrowsePurpose::kSavePath:
      return "Save the shot as a keyframe file###file dialog";
    case BrowsePurpose::kSaveNerfstudio:
      return "Save the shot as a nerfstudio camera_path.json###file dialog";
  }
  return "###file dialog";
}

const char* accept_label(BrowsePurpose p) {
  switch (p) {
    case BrowsePurpose::kOpen:
      return "Open";
    case BrowsePurpose::kSaveProject:
      return "Save";
    case BrowsePurpose::kBake:
      return "Bake";
    case BrowsePurpose::kExport:
      return "Export";
    case BrowsePurpose::kReference:
      return "Show";
    case BrowsePurpose::kOpenPath:
      return "Load";
    case BrowsePurpose::kSavePath:
    case BrowsePurpose::kSaveNerfstudio:
      return "Save";
  }
  return "OK";
}

std::string size_text(std::uintmax_t bytes) {
  char b[32];
  if (bytes < 1024)
    std::snprintf(b, sizeof b, "%ju B", bytes);
  else if (bytes < 1024 * 1024)
    std::snprintf(b, sizeof b, "%.1f KB", static_cast<double>(bytes) / 1024);
  else if (bytes < std::uintmax_t{1} << 30)
    std::snprintf(b, sizeof b, "%.1f MB", static_cast<double>(bytes) / (1024 * 1024));
  else
    std::snprintf(b, sizeof b, "%.2f GB", static_cast<double>(bytes) / (1024.0 * 1024 * 1024));
  return b;
}

}  // namespace

void App::open_file_dialog(BrowsePurpose purpose) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path start;
  for (const auto& [p, folder] : dialog_folders_)
    if (p == purpose) start = folder;
  if (start.empty() && purpose == BrowsePurpose::kReference && !reference_path_.empty())
    start = fs::absolute(reference_path_, ec).parent_path();
  if (start.empty() && !doc_->path().empty()) start = fs::absolute(doc_->path(), ec).parent_path();
  const bool mesh = !doc_->model().has_splats() && doc_->model().has_meshes();
  FileDialog d(FileBrowser(purpose, start, mesh));
  d.places = browser_places(recent_ ? recent_->entries() : std::vector<std::string>{});
  const std::string model = doc_->project().model_path;
  const std::string stem = is_builtin_model(model) ? std::string("demo") : fs::path(model).stem().string();
  switch (purpose) {
    case BrowsePurpose::kSaveProject:
      d.browser.file_name = doc_->path().empty() ? stem + ".anamorph.json" : doc_->path().filename().string();
      break;
    case BrowsePurpose::kBake:
      d.browser.file_name = stem + "_baked" + (mesh ? ".obj" : ".ply");
      break;
    case BrowsePurpose::kExport:
      d.browser.file_name = "turntable.mp4";
      break;
    case BrowsePurpose::kSavePath:
      d.browser.file_name = stem + "_shot.json";
      break;
    case BrowsePurpose::kSaveNerfstudio:
      d.browser.file_name = "camera_path.json";
      break;
    case BrowsePurpose::kOpen:
    case BrowsePurpose::kReference:
    case BrowsePurpose::kOpenPath:
      break;
  }
  d.opacity = reference_opacity_;
  dialog_.emplace(std::move(d));
}

BrowseOutcome::Kind App::file_dialog_accept(const std::string& typed) {
  if (!dialog_ || dialog_->close) return BrowseOutcome::Kind::kError;
  FileDialog& d = *dialog_;
  d.confirm.reset();
  const BrowseOutcome o = d.browser.accept(typed);
  switch (o.kind) {
    case BrowseOutcome::Kind::kEntered:
      d.error.clear(), d.selected.clear();
      break;
    case BrowseOutcome::Kind::kChosen:
      d.error.clear();
      finish_file_dialog(o.path);
      break;
    case BrowseOutcome::Kind::kConfirmOverwrite:
      d.error.clear(), d.confirm = o.path, d.question = o.message;
      break;
    case BrowseOutcome::Kind::kError:
      d.error = o.message;
      break;
  }
  return o.kind;
}

BrowseOutcome::Kind App::file_dialog_accept_folder() {
  if (!dialog_ || dialog_->close) return BrowseOutcome::Kind::kError;
  FileDialog& d = *dialog_;
  const BrowseOutcome o = d.browser.accept_current_folder();
  if (o.kind == BrowseOutcome::Kind::kChosen) finish_file_dialog(o.path);
  if (o.kind == BrowseOutcome::Kind::kConfirmOverwrite) d.confirm = o.path, d.question = o.message;
  if (o.kind == BrowseOutcome::Kind::kError) d.error = o.message;
  return o.kind;
}

void App::file_dialog_confirm(bool replace) {
  if (!dialog_ || !dialog_->confirm) return;
  const std::filesystem::path p = *dialog_->confirm;
  dialog_->confirm.reset();
  if (replace) finish_file_dialog(p);
}

void App::file_dialog_cancel() {
  if (!dialog_) return;
  dialog_->close = true;
  if (!dialog_->opened) dialog_.reset();
}

void App::finish_file_dialog(const std::filesystem::path& path) {
  FileDialog& d = *dialog_;
  const BrowsePurpose purpose = d.browser.purpose();
  dialog_folders_.erase(std::remove_if(dialog_folders_.begin(), dialog_folders_.end(),
                                       [&](const auto& e) { return e.first == purpose; }),
                        dialog_folders_.end());
  dialog_folders_.emplace_back(purpose, d.browser.folder());
  d.close = true;
  const std::string s = path.string();
  switch (purpose) {
    case BrowsePurpose::kOpen:
      open(s);
      break;
    case BrowsePurpose::kSaveProject:
      save(s);
      break;
    case BrowsePurpose::kBake:
      bake(s);
      break;
    case BrowsePurpose::kExport:
      start_turntable(s, d.frames);
      break;
    case BrowsePurpose::kReference:
      set_reference(s, d.opacity);
      break;
    case BrowsePurpose::kOpenPath:
      shot_load(s);
      break;
    case BrowsePurpose::kSavePath:
      shot_save(s, false);
      break;
    case BrowsePurpose::kSaveNerfstudio:
      shot_save(s, true);
      break;
  }
}

void App::draw_file_dialog() {
  if (!dialog_) return;
  FileDialog& d = *dialog_;
  const char* id = dialog_title(d.browser.purpose());
  if (!d.opened) ImGui::OpenPopup(id), d.opened = true;
  const ImGuiViewport* vp = ImGui::GetMainViewport();
  ImGui::SetNextWindowSize(ImVec2(std::min(860.f, vp->Size.x - 40), std::min(560.f, vp->Size.y - 40)),
                           ImGuiCond_Appearing);
  ImGui::SetNextWindowPos(ImVec2(vp->Pos.x + vp->Size.x / 2, vp->Pos.y + vp->Size.y / 2), ImGuiCond_Appearing,
                          ImVec2(0.5f, 0.5f));
  if (!ImGui::BeginPopupModal(id, nullptr, ImGuiWindowFlags_NoSavedSettings)) {
    dialog_.reset();  // closed from outside
    return;
  }
  FileBrowser& b = d.browser;
  const BrowsePurpose purpose = b.purpose();
  const ImVec4 red(1.f, 0.45f, 0.4f, 1.f), yellow(1.f, 0.85f, 0.3f, 1.f),
      folder_colour(0.55f, 0.8f, 1.f, 1.f);
  if (d.shown != b.folder()) d.path_field = b.folder().string(), d.shown = b.folder();
  if (ImGui::Button("Up")) {
    if (b.up()) d.error.clear(), d.selected.clear();
  }
  ImGui::SameLine();
  ImGui::SetNextItemWidth(-1);
  if (ImGui::InputText("##path", &d.path_field, ImGuiInputTextFlags_EnterReturnsTrue))
    file_dialog_accept(d.path_field);  // a folder goes there, a file is taken
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("Type a folder or a file and press Enter (~ is the home folder)");
  // The footer: status line, filter row, name row (save dialogs), the dialog's own row, the buttons.
  const int rows = 3 + (b.saving() ? 1 : 0) +
                   (purpose == BrowsePurpose::kExport || purpose == BrowsePurpose::kReference ? 1 : 0);
  const float footer = ImGui::GetFrameHeightWithSpacing() * static_cast<float>(rows) + 4;
  std::optional<std::string> go, pick;
  ImGui::BeginChild("places", ImVec2(190, -footer), true);
  ImGui::TextDisabled("Places");
  for (const BrowserPlace& place : d.places) {
    ImGui::PushID(place.folder.c_str());
    if (ImGui::Selectable(place.label.c_str(), b.folder() == place.folder)) go = place.folder.string();
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", place.folder.c_str());
    ImGui::PopID();
  }
  if (d.places.empty()) ImGui::TextDisabled("(no home, no recent files)");
  if (purpose == BrowsePurpose::kOpen) {
    ImGui::Separator();
    ImGui::TextDisabled("Built-in models");
    for (const char* name : {"demo", "demo-mesh"})
      if (ImGui::Selectable(name)) pick = name;
  }
  ImGui::EndChild();
  ImGui::SameLine();
  ImGui::BeginChild("entries", ImVec2(0, -footer), true);
  if (!b.listing().error.empty()) ImGui::TextColored(red, "%s", b.listing().error.c_str());
  if (ImGui::BeginTable("files", 2, ImGuiTableFlags_RowBg)) {
    ImGui::TableSetupColumn("name", ImGuiTableColumnFlags_WidthStretch);
    ImGui::TableSetupColumn("size", ImGuiTableColumnFlags_WidthFixed, 80.f);
    for (const BrowserEntry& e : b.listing().entries) {
      ImGui::TableNextRow();
      ImGui::TableSetColumnIndex(0);
      const std::string label = e.folder ? e.name + "/" : e.name;
      if (e.folder) ImGui::PushStyleColor(ImGuiCol_Text, folder_colour);
      const bool clicked =
          ImGui::Selectable(label.c_str(), d.selected == e.name,
                            ImGuiSelectableFlags_SpanAllColumns | ImGuiSelectableFlags_AllowDoubleClick);
      if (e.folder) ImGui::PopStyleColor();
      if (clicked) {
        d.selected = e.name;
        if (!e.folder && b.saving()) b.file_name = e.name;
        if (ImGui::IsMouseDoubleClicked(0)) pick = e.name;  // a folder is entered, a file taken
      }
      ImGui::TableSetColumnIndex(1);
      if (!e.folder) ImGui::TextDisabled("%s", size_text(e.size).c_str());
    }
    ImGui::EndTable();
  }
  if (b.listing().entries.empty() && b.listing().error.empty()) ImGui::TextDisabled("(nothing to show here)");
  ImGui::EndChild();
  // Status: the last problem, else what the listing leaves out.
  if (!d.error.empty())
    ImGui::TextColored(red, "%s", d.error.c_str());
  else
    ImGui::TextDisabled("%zu entries; %zu hidden, %zu not shown by the format filter",
                        b.listing().entries.size(), b.listing().hidden, b.listing().filtered);
  ImGui::SetNextItemWidth(420);
  if (ImGui::BeginCombo("format", b.filters()[b.filter()].description().c_str())) {
    for (size_t i = 0; i < b.filters().size(); ++i)
      if (ImGui::Selectable(b.filters()[i].description().c_str(), i == b.filter())) b.set_filter(i);
    ImGui::EndCombo();
  }
  ImGui::SameLine();
  bool hidden = b.show_hidden();
  if (ImGui::Checkbox("hidden files", &hidden)) b.set_show_hidden(hidden);
  if (b.saving()) {
    if (ImGui::IsWindowAppearing()) ImGui::SetKeyboardFocusHere();
    ImGui::SetNextItemWidth(420);
    if (ImGui::InputText("file name", &b.file_name, ImGuiInputTextFlags_EnterReturnsTrue)) pick = b.file_name;
    if (purpose == BrowsePurpose::kExport && ImGui::IsItemHovered())
      ImGui::SetTooltip("NAME.mp4, NAME.gif, or NAME/ for a folder of numbered PNGs");
  }
  if (purpose == BrowsePurpose::kExport) {
    ImGui::SetNextItemWidth(420);
    ImGui::SliderInt("frames", &d.frames, 8, 360);
  }
  if (purpose == BrowsePurpose::kReference) {
    ImGui::SetNextItemWidth(420);
    ImGui::SliderFloat("opacity", &d.opacity, 0.f, 1.f);
  }
  if (d.confirm) {
    ImGui::TextColored(yellow, "%s", d.question.c_str());
    ImGui::SameLine();
    if (ImGui::Button("Replace")) file_dialog_confirm(true);
    ImGui::SameLine();
    if (ImGui::Button("Keep it")) file_dialog_confirm(false);
  } else {
    if (ImGui::Button(accept_label(purpose)))
      pick = b.saving() ? b.file_name : !d.selected.empty() ? d.selected : d.path_field;
    if (purpose == BrowsePurpose::kExport) {
      ImGui::SameLine();
      if (ImGui::Button("Frames into this folder")) file_dialog_accept_folder();
    }
    if (purpose == BrowsePurpose::kReference && !reference_path_.empty()) {
      ImGui::SameLine();
      if (ImGui::Button("No reference")) set_reference("", d.opacity), d.close = true;
    }
    ImGui::SameLine();
    if (ImGui::Button("Cancel") || ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Escape), false))
      file_dialog_cancel();
  }
  if (go && !d.close) {
    if (b.go_to(*go))
      d.error.clear(), d.selected.clear();
    else
      d.error = b.error();
  }
  if (pick && !d.close) file_dialog_accept(*pick);
  const bool close = d.close;
  if (close) ImGui::CloseCurrentPopup();
  ImGui::EndPopup();
  if (close) dialog_.reset();
}

}  // namespace anamorph::studio
