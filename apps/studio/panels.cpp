// Menus, the modal dialogs (unsaved changes, recovery, new layer, ...), the layers panel, the shot
// panel, the view-sphere widget and the status bar; the file dialog is file_dialog.cpp.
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

void App::draw_menu() {
  if (!ImGui::BeginMainMenuBar()) return;
  if (ImGui::BeginMenu("File")) {
    if (ImGui::MenuItem("Open...", "Ctrl+O")) open_file_dialog(BrowsePurpose::kOpen);
    if (ImGui::BeginMenu("Open recent", recent_ && !recent_->entries().empty())) {
      for (const std::string& e : recent_->entries())
        if (ImGui::MenuItem(e.c_str())) open(e);
      ImGui::EndMenu();
    }
    if (ImGui::MenuItem("Open demo")) open("demo");
    ImGui::Separator();
    if (ImGui::MenuItem("Save", "Ctrl+S")) save("");
    if (ImGui::MenuItem("Save as...", "Ctrl+Shift+S")) open_file_dialog(BrowsePurpose::kSaveProject);
    if (ImGui::MenuItem("Bake...", nullptr, false, !busy())) open_file_dialog(BrowsePurpose::kBake);
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip("The model as deformed from the free view's current position");
    if (ImGui::MenuItem("Export turntable...", nullptr, false, !busy()))
      open_file_dialog(BrowsePurpose::kExport);
    ImGui::Separator();
    if (ImGui::MenuItem("Quit", "Ctrl+Q")) request_quit();
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("Edit")) {
    const std::string u = "Undo " + doc_->undo_label(), r = "Redo " + doc_->redo_label();
    if (ImGui::MenuItem(u.c_str(), "Ctrl+Z", false, doc_->can_undo() && !busy())) undo();
    if (ImGui::MenuItem(r.c_str(), "Ctrl+Shift+Z", false, doc_->can_redo() && !busy())) redo();
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("Layer")) {
    if (ImGui::MenuItem("New layer here", "N", false, !busy())) new_layer_here("");
    const auto sel = doc_->selection().layer;
    if (ImGui::MenuItem("Go to layer's view", nullptr, false, sel.has_value())) go_to_layer_view(*sel);
    if (ImGui::MenuItem("Remove selected handle", "Del", false, sel && doc_->selection().handle && !busy()))
      remove_handle(*doc_->selection().handle);
    // A partner across the model's symmetry plane (projected into the layer's image), moving mirrored.
    if (ImGui::MenuItem("Mirror handle", nullptr, false, sel && doc_->selection().handle && !busy()))
      mirror_selected_handle(std::nullopt);
    if (ImGui::BeginMenu("Mirror layer", sel.has_value() && !busy())) {
      for (const char* plane : {"auto", "x", "y", "z"})
        if (ImGui::MenuItem(plane)) mirror_selected_layer(plane);
      ImGui::EndMenu();
    }
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("Model")) {
    const bool can = doc_->project().layers.empty() && !busy();
    if (ImGui::BeginMenu("Up axis")) {
      static const std::pair<UpAxis, const char*> axes[] = {
          {UpAxis::kPlusY, "+Y (Anamorph, most meshes)"},
          {UpAxis::kMinusY, "-Y (3DGS scenes from COLMAP poses)"},
          {UpAxis::kPlusZ, "+Z (CAD, Blender exports)"}};
      for (const auto& [axis, label] : axes)
        if (ImGui::MenuItem(label, nullptr, doc_->project().up == axis, can && doc_->project().up != axis))
          set_up_axis(axis);
      ImGui::EndMenu();
    }
    if (!can && ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
      ImGui::SetTooltip("The up axis can change only before the first layer");
    ImGui::EndMenu();
  }
  if (ImGui::BeginMenu("View")) {
    static const char* names[5] = {"Grid of four", "1 layer view + rig", "2 layer view", "3 free view",
                                   "4 original"};
    for (int i = 0; i <= 4; ++i)
      if (ImGui::MenuItem(names[i], i == 0 ? "Esc" : nullptr, maximized_ == i)) maximized_ = i;
    if (ImGui::MenuItem("Reset zoom")) set_zoom(1.0);
    if (ImGui::MenuItem("Frame region", "F", false, doc_->selection().layer.has_value())) frame_region();
    if (ImGui::MenuItem("Frame all", "Home")) frame_all();
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip("Double-click a point in pane 2, 3 or 4 to orbit about it (\"frame this\")");
    if (ImGui::MenuItem("Reference image...")) open_file_dialog(BrowsePurpose::kReference);
    if (ImGui::BeginMenu("Field")) {
      static const std::pair<FieldPath, const char*> paths[] = {
          {FieldPath::kAuto, "Auto (GPU on a hardware GL)"},
          {FieldPath::kCpu, "CPU"},
          {FieldPath::kGpu, "GPU shader"}};
      for (const auto& [path, label] : paths)
        if (ImGui::MenuItem(label, nullptr, options_.field == path) && options_.field != path)
          set_field_path(path);
      ImGui::EndMenu();
    }
    ImGui::EndMenu();
  }
  ImGui::EndMainMenuBar();
}

void App::draw_layers_panel() {
  const Project& p = doc_->project();
  const auto weights = doc_->weights(FieldView(free_view_, free_params()));  // at the timeline's time
  const bool locked = busy();
  if (locked) ImGui::BeginDisabled();
  if (ImGui::Button("New layer here")) new_layer_here("");
  ImGui::SameLine();
  ImGui::TextDisabled("at %.0f°, %.0f°", rad_to_deg(free_view_.azimuth), rad_to_deg(free_view_.polar));
  ImGui::Separator();
  auto try_exec = [&](std::unique_ptr<Command> c, bool merge = false) {
    try {
      doc_->execute(std::move(c), merge);
    } catch (const Error& e) {
      message(e.what(), true);
    }
  };
  std::optional<size_t> select;
  for (size_t i = 0; i < p.layers.size(); ++i) {
    const ProjectLayer& l = p.layers[i];
    ImGui::PushID(static_cast<int>(i));
    bool on = l.enabled;
    if (ImGui::Checkbox("##on", &on)) try_exec(make_set_layer_enabled(i, on));
    ImGui::SameLine();
    char label[160];
    std::snprintf(label, sizeof label, "%zu. %s   B=%.2f", i + 1, l.name.c_str(),
                  i < weights.size() ? weights[i] : 0.0);
    if (ImGui::Selectable(label, doc_->selection().layer == i)) select = i;
    ImGui::PopID();
  }
  if (select) select_layer(*select);
  const auto sel = doc_->selection().layer;
  if (sel && *sel < p.layers.size()) {
    const size_t i = *sel;
    const ProjectLayer& l = p.layers[i];
    ImGui::Separator();
    static std::string name;
    static size_t name_of = ~size_t{0};
    if (name_of != i || !ImGui::IsAnyItemActive()) name = l.name, name_of = i;
    if (ImGui::InputText("name", &name, ImGuiInputTextFlags_EnterReturnsTrue) && name != l.name)
      try_exec(make_rename_layer(i, name));
    if (ImGui::Button("Up") && i > 0) try_exec(make_move_layer(i, i - 1)), select_layer(i - 1);
    ImGui::SameLine();
    if (ImGui::Button("Down") && i + 1 < p.layers.size())
      try_exec(make_move_layer(i, i + 1)), select_layer(i + 1);
    ImGui::SameLine();
    if (ImGui::Button("Duplicate")) try_exec(make_duplicate_layer(i)), select_layer(i + 1);
    ImGui::SameLine();
    if (ImGui::Button("Delete")) {
      try_exec(make_remove_layer(i));
      select_layer(p.layers.empty() ? std::nullopt : std::optional<size_t>(std::min(i, p.layers.size() - 1)));
    }
    if (doc_->selection().layer != i) {  // the layer moved or went away
      if (locked) ImGui::EndDisabled();
      return;
    }
    if (ImGui::Button("Go to this layer's view")) go_to_layer_view(i);
    if (!l.rig.silhouette.region.empty()) {
      ImGui::SameLine();
      static float gain_az = 1.f, limit_az = 60.f;
      if (ImGui::Button("Turn toward camera")) {
        TurnRequest r;
        r.gain_azimuth = gain_az;
        r.limit_azimuth_deg = {-limit_az, limit_az};
        add_turn_layer(r);  // a new turn layer of this layer's region (pick part or lasso)
      }
      ImGui::SliderFloat("turn gain", &gain_az, 0.f, 2.f);
      ImGui::SliderFloat("turn limit (deg)", &limit_az, 0.f, 180.f);
    }
    if (l.turn) ImGui::TextUnformatted(("turn layer: " + describe_turn(*l.turn)).c_str());
    ImGui::Text("view %.1f°, %.1f°  weight here %.3f", rad_to_deg(l.rig.view.azimuth),
                rad_to_deg(l.rig.view.polar), i < weights.size() ? weights[i] : 0.0);
    if (doc_->has_character()) {
      // Where the layer sits on the character: its authoring pose, and the joint it sees the camera from.
      if (l.clip.empty())
        ImGui::TextDisabled("authored in the rest pose");
      else
        ImGui::TextDisabled("authored at %.3f s of '%s'", l.time, l.clip.c_str());
      const Skeleton& sk = doc_->model().character.skeleton;
      const std::string shown = l.anchor.empty() ? "root (default)" : l.anchor;
      ImGui::SetNextItemWidth(160);
      if (ImGui::BeginCombo("anchor joint", shown.c_str())) {
        if (ImGui::Selectable("root (default)", l.anchor.empty())) set_anchor("");
        for (const Joint& j : sk.joints)
          if (ImGui::Selectable(j.name.c_str(), l.anchor == j.name)) set_anchor(j.name);
        ImGui::EndCombo();
      }
      if (ImGui::IsItemHovered())
        ImGui::SetTooltip(
            "The layer's view is measured in this joint's frame: it holds while the joint turns");
      if (doc_->selection().layer != i) {
        if (locked) ImGui::EndDisabled();
        return;
      }
    }
    ImGui::Text("%zu handles, %ld vertices, %ld triangles", l.rig.handles.size(),
                static_cast<long>(l.rig.mesh.vertices.rows()),
                static_cast<long>(l.rig.mesh.triangles.rows()));
    ViewBasis b = l.basis;
    float wa = static_cast<float>(b.width_azimuth_deg), wp = static_cast<float>(b.width_polar_deg);
    bool geo = b.kind == BasisKind::kGeodesic;
    bool changed = ImGui::SliderFloat("azimuth width°", &wa, 1.f, 90.f, "%.1f");
    bool merge = changed && !ImGui::IsItemActivated();
    if (!geo) {
      const bool c2 = ImGui::SliderFloat("polar width°", &wp, 1.f, 90.f, "%.1f");
      merge = c2 ? !ImGui::IsItemActivated() : merge;
      changed |= c2;
    }
    if (ImGui::Checkbox("geodesic basis", &geo)) changed = true, merge = false;
    if (changed) {
      b.width_azimuth_deg = wa, b.width_polar_deg = wp;
      b.kind = geo ? BasisKind::kGeodesic : BasisKind::kSeparable;
      try_exec(make_set_basis(i, b), merge);
    }
    LayerDepth d = l.depth;
    bool dc = ImGui::Checkbox("depth range", &d.use_range);
    bool dmerge = false;
    if (d.use_range) {
      if (d.far <= d.near) d.near = 0.5 * l.rig.camera.radius, d.far = 1.5 * l.rig.camera.radius;
      float nf[2] = {static_cast<float>(d.near), static_cast<float>(d.far)};
      if (ImGui::DragFloat2("near, far", nf, 0.01f, 0.0f, 100.f, "%.2f")) {
        d.near = nf[0], d.far = std::max(nf[1], nf[0]);
        dc = true, dmerge = !ImGui::IsItemActivated();
      }
      float fo = static_cast<float>(d.falloff);
      if (ImGui::DragFloat("falloff", &fo, 0.005f, 0.f, 10.f, "%.3f"))
        d.falloff = fo, dc = true, dmerge = !ImGui::IsItemActivated();
    }
    if (dc) try_exec(make_set_depth(i, d), dmerge);
    ImGui::TextDisabled("click: handle, drag: move, Shift+drag: rotate, right-click: remove");
  }
  if (locked) ImGui::EndDisabled();
}

// Every key view as a point on an equirectangular map of the view sphere (azimuth across, elevation
// up), with its basis widths as an ellipse, and the free camera as a cross. Click to go there.
void App::draw_view_sphere() {
  ImGui::Separator();
  ImGui::TextUnformatted("View sphere (azimuth × elevation)");
  const float w = ImGui::GetContentRegionAvail().x, h = w / 2;
  const ImVec2 o = ImGui::GetCursorScreenPos();
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->AddRectFilled(o, ImVec2(o.x + w, o.y + h), IM_COL32(30, 34, 40, 255));
  auto at = [&](double az, double pol) {
    return ImVec2(o.x + static_cast<float>((az + M_PI) / (2 * M_PI)) * w,
                  o.y + static_cast<float>((M_PI / 2 - pol) / M_PI) * h);
  };
  for (int k = -2; k <= 2; ++k)
    dl->AddLine(at(k * M_PI / 2, M_PI / 2), at(k * M_PI / 2, -M_PI / 2), IM_COL32(70, 70, 80, 255));
  dl->AddLine(at(-M_PI, 0), at(M_PI, 0), IM_COL32(70, 70, 80, 255));
  const Project& p = doc_->project();
  for (size_t i = 0; i < p.layers.size(); ++i) {
    const ProjectLayer& l = p.layers[i];
    const ImVec2 c = at(l.rig.view.azimuth, l.rig.view.polar);
    const bool selected = doc_->selection().layer == i;
    const ImU32 col = !l.enabled ? IM_COL32(120, 120, 120, 255)
                      : selected ? IM_COL32(255, 200, 0, 255)
                                 : IM_COL32(90, 200, 255, 255);
    const float rx = static_cast<float>(l.basis.width_azimuth_deg / 360.0) * w;
    const float ry = static_cast<float>((l.basis.kind == BasisKind::kGeodesic ? l.basis.width_azimuth_deg
                                                                              : l.basis.width_polar_deg) /
                                        180.0) *
                     h;
    constexpr int kSegments = 32;
    ImVec2 pts[kSegments];
    for (int k = 0; k < kSegments; ++k)
      pts[k] = ImVec2(c.x + rx * std::cos(2 * M_PI * k / kSegments),
                      c.y + ry * std::sin(2 * M_PI * k / kSegments));
    dl->AddPolyline(pts, kSegments, (col & 0x00ffffff) | 0x80000000, ImDrawFlags_Closed, 1.f);
    dl->AddCircleFilled(c, 4.f, col);
  }
  const ImVec2 cam = at(free_view_.azimuth, free_view_.polar);
  dl->AddLine(ImVec2(cam.x - 6, cam.y), ImVec2(cam.x + 6, cam.y), IM_COL32(255, 80, 80, 255), 2.f);
  dl->AddLine(ImVec2(cam.x, cam.y - 6), ImVec2(cam.x, cam.y + 6), IM_COL32(255, 80, 80, 255), 2.f);
  // B_k of the selected layer follows the camera's direction about the layer's own target: where the
  // free camera stands as that layer sees it (a ring, when the free view orbits another point).
  // On a character: as the layer's anchor joint sees it, carried from the joint's frame now into its
  // frame when the layer was authored (docs/design.md §23), so the ring meets the layer's point whenever
  // the anchor faces the camera as it did then, whichever way the body has turned.
  std::string ring_note;  // below the map
  if (const auto sl = doc_->selection().layer; sl && *sl < p.layers.size()) {
    try {
      const OrbitView about = doc_->layer_sees(*sl, FieldView(free_view_, free_params()));
      if (std::abs(wrap_angle(about.azimuth - free_view_.azimuth)) +
              std::abs(about.polar - free_view_.polar) >
          deg_to_rad(0.5))
        dl->AddCircle(at(wrap_angle(about.azimuth), about.polar), 6.f, IM_COL32(255, 80, 80, 255), 0, 2.f);
      if (doc_->has_character()) {
        const std::string& anchor = p.layers[*sl].anchor;
        char text[160];
        std::snprintf(text, sizeof text, "ring: the camera as %s sees it (%.0f°, %.0f°)",
                      anchor.empty() ? "the root" : anchor.c_str(), rad_to_deg(wrap_angle(about.azimuth)),
                      rad_to_deg(about.polar));
        ring_note = text;
      }
    } catch (const Error& e) {
      ring_note = e.what();
    }
  }
  ImGui::InvisibleButton("sphere", ImVec2(w, h));
  if (!ring_note.empty()) ImGui::TextDisabled("%s", ring_note.c_str());
  if (ImGui::IsItemActive()) {
    const ImVec2 m = ImGui::GetIO().MousePos;
    set_free_view({(m.x - o.x) / w * 2 * M_PI - M_PI, M_PI / 2 - (m.y - o.y) / h * M_PI});
  }
}

// The Timeline panel (a skinned character): the clip, the time slider, play / pause / loop and the frame
// rate. The panes follow it; "new layer here" authors at it.
void App::draw_timeline_panel() {
  if (!doc_->has_character()) return;
  ImGui::Separator();
  if (!ImGui::CollapsingHeader("Timeline (character)", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const Character& c = doc_->model().character;
  Timeline& tl = doc_->timeline();
  const std::string current = tl.clip < 0 ? "rest pose" : doc_->clip_name();
  ImGui::SetNextItemWidth(180);
  if (ImGui::BeginCombo("clip", current.c_str())) {
    if (ImGui::Selectable("rest pose", tl.clip < 0)) timeline_clip("");
    for (size_t k = 0; k < c.clips.size(); ++k)
      if (ImGui::Selectable(c.clips[k].name.c_str(), tl.clip == static_cast<int>(k)))
        timeline_clip(c.clips[k].name);
    ImGui::EndCombo();
  }
  const double d = timeline_duration(tl, c);
  if (d <= 0) ImGui::BeginDisabled();
  if (ImGui::Button(tl.playing ? "Pause" : "Play")) timeline_play(!tl.playing);
  ImGui::SameLine();
  bool loop = tl.loop;
  if (ImGui::Checkbox("loop", &loop)) timeline_loop(loop);
  ImGui::SameLine();
  float fps = static_cast<float>(tl.fps);
  ImGui::SetNextItemWidth(90);
  if (ImGui::InputFloat("fps", &fps, 1.f, 10.f, "%.0f", ImGuiInputTextFlags_EnterReturnsTrue))
    timeline_fps(fps);
  float t = static_cast<float>(tl.time);
  ImGui::SetNextItemWidth(-1);
  if (ImGui::SliderFloat("##character time", &t, 0.f, static_cast<float>(std::max(d, 1e-3)), "%.3f s")) {
    tl.playing = false;  // scrubbing takes the time over
    timeline_time(t);
  }
  if (ImGui::Button("|<")) timeline_time(0);
  ImGui::SameLine();
  if (ImGui::Button("<")) timeline_time(std::max(0.0, (timeline_frame(tl) - 1) / tl.fps));
  ImGui::SameLine();
  if (ImGui::Button(">")) timeline_time((timeline_frame(tl) + 1) / tl.fps);
  ImGui::SameLine();
  ImGui::Text("frame %d of %d, %.2f of %.2f s", timeline_frame(tl), timeline_frame_count(tl, c), tl.time, d);
  if (d <= 0) ImGui::EndDisabled();
}

// The Shot panel: keys of the document's camera path, a scrubber and play/pause that fly panes 3 and 4
// along it, loading and saving path files. Every edit is one undo step.
void App::draw_shot_panel() {
  ImGui::Separator();
  if (!ImGui::CollapsingHeader("Shot (camera path)", ImGuiTreeNodeFlags_DefaultOpen)) return;
  const CameraPath& path = doc_->shot();
  if (shot_key_ && *shot_key_ >= path.keys.size()) shot_key_.reset();  // after an undo
  const bool locked = busy();
  if (locked) ImGui::BeginDisabled();
  if (ImGui::Button("Key the free camera")) shot_add_key();
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("The free view's camera becomes a key at the current time (a key there is replaced)");
  ImGui::SameLine();
  if (ImGui::Button(shot_playing_ ? "Pause" : "Play")) shot_play(!shot_playing_);
  ImGui::SameLine();
  bool fly = shot_view();
  if (ImGui::Checkbox("fly 3+4", &fly)) fly ? shot_set_time(shot_time_) : leave_shot_view();
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip(
        "Panes 3 and 4 show the shot's camera at the current time (orbiting by hand leaves it)");
  const double end = shot_end(path);
  float t = static_cast<float>(shot_time_);
  ImGui::SetNextItemWidth(-1);
  if (ImGui::SliderFloat("##shot time", &t, 0.f, static_cast<float>(std::max(end, 1e-3)), "%.2f s")) {
    if (shot_playing_) shot_play(false);  // scrubbing takes the time over
    shot_set_time(t);
  }
  if (path.keys.empty())
    ImGui::TextDisabled("no keys: orbit in pane 3, then key the free camera");
  else
    ImGui::Text("t %.2f of %.2f s, frame %d of %d at %.0f fps", shot_time_, end,
                static_cast<int>(std::floor(shot_time_ * path.fps + 1e-9)), path.frame_count(), path.fps);
  static const std::pair<PathInterpolation, const char*> kinds[] = {{PathInterpolation::kSmooth, "smooth"},
                                                                    {PathInterpolation::kLinear, "linear"},
                                                                    {PathInterpolation::kStep, "step"}};
  const char* current = "smooth";
  for (const auto& [k, name] : kinds)
    if (path.interpolation == k) current = name;
  ImGui::SetNextItemWidth(120);
  if (ImGui::BeginCombo("interpolation", current)) {
    for (const auto& [k, name] : kinds)
      if (ImGui::Selectable(name, path.interpolation == k)) shot_set_interpolation(k);
    ImGui::EndCombo();
  }
  std::optional<size_t> go;
  ImGui::BeginChild("keys", ImVec2(0, 6 * ImGui::GetTextLineHeightWithSpacing()), true);
  for (size_t i = 0; i < path.keys.size(); ++i) {
    const CameraKey& k = path.keys[i];
    char label[160];
    std::snprintf(label, sizeof label, "%zu   %.2f s   eye %.2f %.2f %.2f   fov %.0f°", i, k.t,
                  k.pose.eye.x(), k.pose.eye.y(), k.pose.eye.z(), rad_to_deg(k.pose.fov_y));
    ImGui::PushID(static_cast<int>(i));
    if (ImGui::Selectable(label, shot_key_ == i)) go = i;
    ImGui::PopID();
  }
  ImGui::EndChild();
  if (go) {
    if (shot_playing_) shot_play(false);
    shot_key_ = *go;
    shot_set_time(path.keys[*go].t);
  }
  if (shot_key_ && *shot_key_ < doc_->shot().keys.size()) {
    const size_t i = *shot_key_;
    float kt = static_cast<float>(doc_->shot().keys[i].t);
    ImGui::SetNextItemWidth(120);
    if (ImGui::DragFloat("key time", &kt, 0.01f, 0.f, 36000.f, "%.3f s"))
      shot_move_key(i, kt, !ImGui::IsItemActivated());  // one drag = one undo step
    ImGui::SameLine();
    if (ImGui::Button("Delete key")) shot_delete_key(i);
  }
  if (ImGui::Button("Load path...")) open_file_dialog(BrowsePurpose::kOpenPath);
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip(
        "Our keyframe .json, nerfstudio camera_path.json, SuperSplat settings/document .json, glTF");
  ImGui::SameLine();
  if (path.keys.empty()) ImGui::BeginDisabled();
  if (ImGui::Button("Save keys...")) open_file_dialog(BrowsePurpose::kSavePath);
  ImGui::SameLine();
  if (ImGui::Button("Save nerfstudio...")) open_file_dialog(BrowsePurpose::kSaveNerfstudio);
  if (path.keys.empty()) ImGui::EndDisabled();
  if (locked) ImGui::EndDisabled();
}

void App::draw_status_bar() {
  const ImGuiViewport* vp = ImGui::GetMainViewport();
  const float hgt = ImGui::GetFrameHeightWithSpacing() + 6;
  ImGui::SetNextWindowPos(ImVec2(vp->Pos.x, vp->Pos.y + vp->Size.y - hgt));
  ImGui::SetNextWindowSize(ImVec2(vp->Size.x, hgt));
  ImGui::Begin("status", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings);
  if (job_) {
    static const char spin[] = "|/-\\";
    ImGui::Text("%c %s...", spin[static_cast<int>(ImGui::GetTime() * 8) % 4], job_->label.c_str());
    ImGui::SameLine();
  }
  if (turntable_) {
    ImGui::ProgressBar(static_cast<float>(turntable_->done) / turntable_->frames, ImVec2(120, 0),
                       "turntable");
    ImGui::SameLine();
  }
  const Model& m = doc_->model();
  size_t verts = 0;
  for (const auto& mesh : m.meshes) verts += static_cast<size_t>(mesh.vertices.rows());
  ImGui::Text(
      "%.1f ms/frame | %zu splats, %zu mesh vertices | %s field: deform %.0f ms, upload %.0f ms, draw %.0f "
      "ms | last job %.0f ms%s%s | %s",
      frame_ms_, m.splats.size(), verts, field_path_name(layer_pane_.field_path),
      free_pane_.deform_ms + layer_pane_.deform_ms,
      free_pane_.upload_ms + layer_pane_.upload_ms + original_pane_.upload_ms,
      free_pane_.draw_ms + layer_pane_.draw_ms + original_pane_.draw_ms, last_job_ms_,
      doc_->dirty() ? " | modified" : "", folds_.empty() ? "" : " | FOLD-OVERS", status_.c_str());
  ImGui::End();
}

void App::draw_dialogs() {
  auto modal = [](const char* id, bool& flag) {
    if (flag) ImGui::OpenPopup(id), flag = false;
    return ImGui::BeginPopupModal(id, nullptr, ImGuiWindowFlags_AlwaysAutoResize);
  };
  draw_file_dialog();
  if (modal("Unsaved changes", ask_unsaved_)) {
    ImGui::TextUnformatted("The project has unsaved changes.");
    auto proceed = [this] {
      if (quit_requested_)
        quit_ = true;
      else if (!pending_open_.empty())
        open_now(pending_open_);
      quit_requested_ = false;
      pending_open_.clear();
    };
    if (ImGui::Button("Save")) {
      save("");
      if (!doc_->dirty()) proceed();
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Discard")) {
      Autosaver::discard(*doc_);
      proceed();
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Cancel")) quit_requested_ = false, pending_open_.clear(), ImGui::CloseCurrentPopup();
    ImGui::EndPopup();
  }
  if (script_) ask_recover_ = false;
  if (modal("Recover autosave", ask_recover_)) {
    ImGui::Text("An autosave newer than the project exists:\n%s", offer_recovery_->c_str());
    if (ImGui::Button("Recover")) {
      try {
        const Project rec = load_project(*offer_recovery_);
        doc_->execute(make_replace_layers(rec.layers));
        select_layer(rec.layers.empty() ? std::nullopt : std::optional<size_t>(0));
        message("recovered " + std::to_string(rec.layers.size()) +
                " layers from the autosave (not saved yet)");
      } catch (const Error& e) {
        message(std::string("recovery failed: ") + e.what(), true);
      }
      offer_recovery_.reset();
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Ignore")) offer_recovery_.reset(), ImGui::CloseCurrentPopup();
    ImGui::EndPopup();
  }
}

// ---- the file dialogs: the in-window browser (anamorph/studio/file_browser.h) ----

}  // namespace anamorph::studio
