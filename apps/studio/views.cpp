// The four panes: (1) the layer's view with its 2D mesh and handles, (2) the same without overlays,
// (3) the free orbit view of the deformed model, (4) the undeformed model from the free view.
// Each renders with its own Renderer into the renderer's FBO only when its inputs changed; ImGui
// shows the FBO's colour texture (premultiplied, GL rows bottom-up: UVs flipped).
#include <epoxy/gl.h>
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/project/layer_part.h"
#include "anamorph/project/shot.h"
#include "anamorph/render/surface_pick.h"
#include "anamorph/rig/part_select.h"
#include "anamorph/rig/preview.h"
#include "anamorph/studio/shot_edit.h"
#include "app.h"
#include "script_runner.h"

namespace anamorph::studio {

namespace {

uint64_t mix(uint64_t h, uint64_t v) { return (h ^ v) * 1099511628211ull + 0x9e3779b97f4a7c15ull; }
uint64_t mix(uint64_t h, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  return mix(h, bits);
}

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

void premultiplied_blend(const ImDrawList*, const ImDrawCmd*) {
  glBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
}

// The view and camera of pane 1/2: the selected layer's, or (no layer yet) where a new one would go.
struct LayerView {
  OrbitView view;
  OrbitParams camera;
  const Rig* rig = nullptr;
  size_t layer = 0;
};

}  // namespace

OrbitParams App::free_params_at(int size) const {
  OrbitParams p = framing_;
  p.target = free_target_;
  p.radius *= free_radius_scale_;
  p.width = p.height = size;
  return p;
}

OrbitParams App::free_params() const {
  // A maximised free pane renders at twice the size (it is shown about that large).
  return free_params_at(maximized_ >= 3 ? std::min(2 * options_.pane_size, 2048) : options_.pane_size);
}

// No layer selected: panes 1 and 2 show where a new layer would go (the free camera at rig size).
static LayerView layer_view_of(const Document& doc, const OrbitView& free_view, const OrbitParams& framing) {
  LayerView lv{free_view, framing, nullptr, 0};
  if (const auto l = doc.selection().layer; l && *l < doc.project().layers.size()) {
    const Rig& rig = doc.project().layers[*l].rig;
    lv = {rig.view, rig.camera, &rig, *l};
  }
  return lv;
}

DeformedRenderer* App::model_holder(bool preview) {
  for (PaneRender* p : {&layer_pane_, &free_pane_, &original_pane_}) {
    if (preview && p->preview && p->preview_gen == preview_gen_) return p->preview.get();
    if (!preview && p->full && p->full_gen == model_gen_) return p->full.get();
  }
  return nullptr;
}

void App::update_renders() {
  // Interactive quality: while a handle or the camera moves, large models (more splats than
  // --preview-splats) are drawn from their preview (every k-th splat) at 1/--preview-downscale of the
  // panes' size; full quality comes back once nothing has changed for 0.3 s.
  if (doc_->field_revision() != seen_revision_ || free_view_.azimuth != seen_view_.azimuth ||
      free_view_.polar != seen_view_.polar || drag_) {
    last_change_ = Clock::now();
    seen_revision_ = doc_->field_revision();
    seen_view_ = free_view_;
  }
  // Scripts get full renders (deterministic screenshots), except while they time frames.
  const bool preview = preview_.has_splats() && (!script_ || script_->timing()) &&
                       std::chrono::duration<double>(Clock::now() - last_change_).count() < 0.3;
  if (!preview && interactive_frame_) adapt_preview();  // the interaction ended
  interactive_frame_ = preview;
  const Model& source = preview ? preview_ : doc_->model();
  const int downscale = preview ? std::max(1, options_.preview_downscale) : 1;
  // One pane: the field at view `fv`, drawn through `cam` (at the preview's size while interactive);
  // display_width is the pane's full size.
  auto update = [&](PaneRender& p, const FieldView& fv, const Camera& cam, int display_width, bool deform) {
    if (doc_->has_character()) {
      update_character_pane(p, fv, cam, display_width, deform);
      return;
    }
    const bool identity = !deform || doc_->field().is_identity(fv);
    const Eigen::Vector3d eye = fv.eye.value_or(Eigen::Vector3d::Zero());
    const uint64_t model_key = mix(
        identity
            ? 1
            : mix(mix(mix(mix(mix(mix(7, doc_->field_revision()), fv.view.azimuth), fv.view.polar), eye.x()),
                      eye.y()),
                  eye.z()),
        uint64_t(preview));
    uint64_t draw_key = mix(mix(mix(model_key, cam.fx), cam.cx), uint64_t(cam.width));
    for (int k = 0; k < 9; ++k) draw_key = mix(draw_key, cam.R(k / 3, k % 3));
    draw_key = mix(mix(mix(mix(draw_key, cam.t.x()), cam.t.y()), cam.t.z()), uint64_t(cam.height));
    try {
      if (preview && !p.preview) {
        p.preview_renderer = std::make_unique<Renderer>();
        p.preview_renderer->set_default_splat_rasterizer(options_.rasterizer);
        p.preview = std::make_unique<DeformedRenderer>(*p.preview_renderer);
        p.preview->set_field_path(options_.field);
      }
      DeformedRenderer& dr = preview ? *p.preview : *p.full;
      uint64_t& gen = preview ? p.preview_gen : p.full_gen;
      const uint64_t want = preview ? preview_gen_ : model_gen_;
      if (gen != want) {  // a newly opened model (or preview): uploaded once, shared by the other panes
        if (DeformedRenderer* from = model_holder(preview))
          dr.share_model(*from);
        else
          dr.set_model(source);
        gen = want;
        p.uploaded_key = ~0ull;
      }
      if (p.uploaded_key != model_key) {
        if (identity)
          dr.update_rest();
        else
          dr.update(doc_->field(), fv);
        p.deform_ms = dr.stats().deform_ms;
        p.upload_ms = dr.stats().update_ms;
        p.readback_ms = dr.stats().readback_ms;
        if (!identity) p.field_path = dr.stats().path;
        p.uploaded_key = model_key;
        p.drawn_key = ~0ull;
      }
      if (p.drawn_key != draw_key) {
        p.camera = cam;
        p.display_width = display_width;
        const auto t = Clock::now();
        dr.renderer().draw(p.camera);
        p.draw_ms = ms_since(t);
        p.drawn_key = draw_key;
        p.shown = &dr.renderer();
      }
    } catch (const Error& e) {
      message(std::string("render: ") + e.what(), true);
      p.uploaded_key = p.drawn_key = model_key;  // do not retry every frame
    }
  };
  // An orbit camera: B_k follows the camera's direction about each layer's own target (FieldView with
  // the eye); drawn at 1/downscale of its size while interactive.
  auto orbit = [&](PaneRender& p, const OrbitView& v, const OrbitParams& full_params, bool deform) {
    OrbitParams params = full_params;
    params.width = std::max(1, full_params.width / downscale);
    params.height = std::max(1, full_params.height / downscale);
    Camera cam;
    try {
      cam = make_orbit_camera(v, params);
    } catch (const Error& e) {
      message(std::string("render: ") + e.what(), true);
      return;
    }
    update(p, FieldView(v, full_params), cam, full_params.width, deform);
  };
  const LayerView lv = layer_view_of(*doc_, free_view_, free_params_at(options_.rig_size));
  orbit(layer_pane_, lv.view, lv.camera, true);
  const OrbitParams fp = free_params();
  if (shot_view()) {
    // Panes 3 and 4 fly along the shot: its camera at the shot time, the field evaluated for it as
    // `anamorph shot` does (project/shot.h); the free orbit follows, for a hand orbit to start there.
    try {
      const CameraPose pose = doc_->shot().pose_at(shot_time_);
      const Camera full = camera_at(pose, fp.width, fp.height);
      const FieldView fv = shot_field_view(pose, full, framing_.target);
      const Camera cam = downscale > 1 ? camera_at(pose, std::max(1, fp.width / downscale),
                                                   std::max(1, fp.height / downscale))
                                       : full;
      const PoseOrbit o = orbit_of_pose(pose, (framing_.target - pose.eye).norm());
      free_view_.azimuth = wrap_angle(o.view.azimuth);
      free_view_.polar = std::clamp(o.view.polar, -1.55, 1.55);
      free_target_ = o.target;
      if (o.radius > 0) free_radius_scale_ = o.radius / framing_.radius;
      share_free_ = false;
      update(free_pane_, fv, cam, fp.width, true);
      update(original_pane_, fv, cam, fp.width, false);
    } catch (const Error& e) {
      message(std::string("shot: ") + e.what(), true);
      leave_shot_view();
    }
    return;
  }
  // The free view often sits exactly at the layer's view (right after "new layer here"): then pane 3
  // shows pane 2's render instead of deforming and drawing the same thing again.
  share_free_ = lv.view.azimuth == free_view_.azimuth && lv.view.polar == free_view_.polar &&
                lv.camera.width == fp.width && lv.camera.height == fp.height &&
                lv.camera.radius == fp.radius && lv.camera.fov_y == fp.fov_y && lv.camera.target == fp.target;
  if (!share_free_)
    orbit(free_pane_, free_view_, fp, true);
  else
    free_pane_.deform_ms = free_pane_.upload_ms = free_pane_.draw_ms = 0;
  orbit(original_pane_, free_view_, fp, false);
}

void App::update_character_pane(PaneRender& p, const FieldView& fv, const Camera& cam, int display_width,
                                bool deform) {
  // The layers weigh themselves by the camera's eye (as `render -p` does for a character).
  const FieldView seen = fv.eye ? fv : FieldView(fv.view, cam.eye());
  const CharacterTime now = doc_->now();
  const Eigen::Vector3d eye = *seen.eye;
  uint64_t key = mix(uint64_t{11}, deform ? doc_->field_revision() : uint64_t{0});
  for (double x : {seen.view.azimuth, seen.view.polar, eye.x(), eye.y(), eye.z(), now.time})
    key = mix(key, x);
  key = mix(mix(key, static_cast<uint64_t>(now.clip) + 1), uint64_t(deform));
  uint64_t draw_key = mix(mix(mix(key, cam.fx), cam.cx), uint64_t(cam.width));
  for (int k = 0; k < 9; ++k) draw_key = mix(draw_key, cam.R(k / 3, k % 3));
  draw_key = mix(mix(mix(mix(draw_key, cam.t.x()), cam.t.y()), cam.t.z()), uint64_t(cam.height));
  try {
    Renderer& r = *p.renderer;
    if (p.character_gen != model_gen_ || p.character_key != key) {
      const CharacterField& field = deform ? *doc_->character_field() : *doc_->rest_character_field();
      const auto t0 = Clock::now();
      const Model posed = deform_character_model(field, seen, now, doc_->model());
      p.deform_ms = ms_since(t0);
      const auto t1 = Clock::now();
      if (p.character_gen != model_gen_) {
        r.upload(posed);  // the model's first draw in this pane: everything
        p.character_gen = model_gen_;
        p.full_gen = 0;  // the pane's DeformedRenderer no longer holds what the renderer draws
      } else {
        r.update_mesh_vertices(posed.meshes);  // the same meshes, new vertices and normals
        if (posed.has_splats()) r.upload_splats(posed.splats);
      }
      p.upload_ms = ms_since(t1);
      p.readback_ms = 0;
      p.field_path = FieldPath::kCpu;
      p.character_key = key;
      p.drawn_key = ~0ull;
    }
    if (p.drawn_key != draw_key) {
      p.camera = cam;
      p.display_width = display_width;
      const auto t = Clock::now();
      r.draw(p.camera);
      p.draw_ms = ms_since(t);
      p.drawn_key = draw_key;
      p.shown = &r;
    }
  } catch (const Error& e) {
    message(std::string("render: ") + e.what(), true);
    p.character_key = key, p.drawn_key = draw_key;  // do not retry every frame
  }
}

void App::draw_panes() {
  static const char* titles[4] = {"1  layer view + rig", "2  layer view", "3  free view (deformed)",
                                  "4  free view (original)"};
  const ImVec2 avail = ImGui::GetContentRegionAvail();
  if (maximized_ > 0) {
    draw_pane(maximized_, titles[maximized_ - 1], avail.x, avail.y);
    return;
  }
  const float w = (avail.x - ImGui::GetStyle().ItemSpacing.x) / 2,
              h = (avail.y - ImGui::GetStyle().ItemSpacing.y) / 2;
  for (int pane = 1; pane <= 4; ++pane) {
    draw_pane(pane, titles[pane - 1], w, h);
    if (pane % 2 == 1) ImGui::SameLine();
  }
}

void App::draw_pane(int pane, const char* title, float w, float h) {
  ImGui::PushID(pane);
  ImGui::BeginChild("pane", ImVec2(w, h), true,
                    ImGuiWindowFlags_NoScrollbar | ImGuiWindowFlags_NoScrollWithMouse);
  ImGui::TextUnformatted(title);
  if (pane == 1) {  // what a left click does: handles, or the layer's region (a lasso, a picked part)
    int tool = static_cast<int>(tool_);
    ImGui::SameLine();
    ImGui::RadioButton("handles", &tool, 0);
    ImGui::SameLine();
    ImGui::RadioButton("lasso", &tool, 1);
    ImGui::SameLine();
    ImGui::RadioButton("pick part", &tool, 2);
    ImGui::SameLine();
    bool grabcut = select_mode_ == SelectMode::kGrabCut;  // pick by colour and depth, or connected
    if (ImGui::Checkbox("GrabCut", &grabcut))
      select_mode_ = grabcut ? SelectMode::kGrabCut : SelectMode::kConnected;
    ImGui::SameLine();
    ImGui::RadioButton("bone", &tool, 3);
    ImGui::SameLine();
    ImGui::RadioButton("cage", &tool, 4);
    ImGui::SameLine();
    ImGui::RadioButton("cut", &tool, 5);
    if (static_cast<PaneTool>(tool) != tool_) poly_.clear();
    tool_ = static_cast<PaneTool>(tool);
    const auto l = doc_->selection().layer;
    if (l && *l < doc_->project().layers.size() &&
        !doc_->project().layers[*l].rig.silhouette.region.empty()) {
      ImGui::SameLine();
      if (ImGui::SmallButton("clear region")) set_region(RegionRequest{});
    }
  }
  ImGui::SameLine(ImGui::GetContentRegionAvail().x - 70 + ImGui::GetCursorPosX());
  if (ImGui::SmallButton(maximized_ == pane ? "restore" : "maximise"))
    maximized_ = maximized_ == pane ? 0 : pane;
  PaneRender& p = pane <= 2 || (pane == 3 && share_free_) ? layer_pane_
                  : pane == 3                             ? free_pane_
                                                          : original_pane_;
  const ImVec2 avail = ImGui::GetContentRegionAvail();
  const float aspect = static_cast<float>(p.camera.width) / std::max(1, p.camera.height);
  float dw = avail.x, dh = avail.x / aspect;
  if (dh > avail.y) dh = avail.y, dw = avail.y * aspect;
  const ImVec2 pos = ImGui::GetCursorScreenPos();
  const ImVec2 origin(pos.x + (avail.x - dw) / 2, pos.y);
  ImDrawList* dl = ImGui::GetWindowDrawList();
  dl->AddRectFilled(origin, ImVec2(origin.x + dw, origin.y + dh), IM_COL32_WHITE);
  if (p.camera.width > 0) {
    dl->AddCallback(premultiplied_blend, nullptr);
    dl->AddImage(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(p.shown->color_texture())), origin,
                 ImVec2(origin.x + dw, origin.y + dh), ImVec2(0, 1), ImVec2(1, 0));
    dl->AddCallback(ImDrawCallback_ResetRenderState, nullptr);
  }
  if (pane <= 2 && reference_texture_)
    dl->AddImage(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(reference_texture_)), origin,
                 ImVec2(origin.x + dw, origin.y + dh), ImVec2(0, 0), ImVec2(1, 1),
                 IM_COL32(255, 255, 255, static_cast<int>(255 * reference_opacity_)));
  ImGui::SetCursorScreenPos(origin);
  ImGui::InvisibleButton("image", ImVec2(std::max(dw, 1.f), std::max(dh, 1.f)),
                         ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonRight);
  // Screen px per image px of the pane's full size (overlays and clicks are in those px).
  const float scale = p.display_width > 0 ? dw / p.display_width : 1.f;
  if (pane == 1) draw_layer_overlay(Eigen::Vector2f(origin.x, origin.y), scale);
  pane_input(pane, Eigen::Vector2f(origin.x, origin.y), scale);
  ImGui::EndChild();
  ImGui::PopID();
}

void App::draw_layer_overlay(const Eigen::Vector2f& origin, float scale) {
  const LayerView lv = layer_view_of(*doc_, free_view_, free_params_at(options_.rig_size));
  ImDrawList* dl = ImGui::GetWindowDrawList();
  auto to_screen = [&](const Eigen::Vector2d& q) {
    return ImVec2(origin.x() + static_cast<float>(q.x()) * scale,
                  origin.y() + static_cast<float>(q.y()) * scale);
  };
  if (!lv.rig) {
    dl->AddText(ImVec2(origin.x() + 8, origin.y() + 8), IM_COL32(60, 60, 60, 255),
                "no layer: orbit in pane 3, then Layer > New layer here (N)");
    return;
  }
  const Rig& rig = *lv.rig;
  if (doc_->has_character()) {  // the rig sits on the character as posed when the layer was made
    const ProjectLayer& l = doc_->project().layers[lv.layer];
    if (l.clip != doc_->clip_name() || (!l.clip.empty() && l.time != doc_->timeline().time)) {
      char text[200];
      if (l.clip.empty())
        std::snprintf(text, sizeof text, "rig made in the rest pose: \"Go to this layer's view\" goes there");
      else
        std::snprintf(text, sizeof text, "rig made at %.3f s of '%s': \"Go to this layer's view\" goes there",
                      l.time, l.clip.c_str());
      dl->AddText(ImVec2(origin.x() + 8, origin.y() + 8), IM_COL32(200, 60, 0, 255), text);
    }
  }
  const Eigen::MatrixX2d V = deformed_vertices(rig);
  const Eigen::MatrixX3i& F = rig.mesh.triangles;
  for (long t = 0; t < F.rows(); ++t)
    for (int e = 0; e < 3; ++e) {
      const int a = F(t, e), b = F(t, (e + 1) % 3);
      dl->AddLine(to_screen(V.row(a)), to_screen(V.row(b)), IM_COL32(40, 90, 200, 90));
    }
  for (int t : folds_) {
    dl->AddTriangleFilled(to_screen(V.row(F(t, 0))), to_screen(V.row(F(t, 1))), to_screen(V.row(F(t, 2))),
                          IM_COL32(230, 30, 30, 140));
  }
  // The region (at rest: its border is fixed) and the lasso being drawn, in orange.
  for (const Outline& o : rig.silhouette.region.outlines) {
    std::vector<ImVec2> pts;
    for (long i = 0; i < o.points.rows(); ++i) pts.push_back(to_screen(o.points.row(i).transpose()));
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), IM_COL32(255, 140, 0, 230), ImDrawFlags_Closed,
                    2.f);
  }
  if (rig.silhouette.region.kind == "pick")
    dl->AddCircle(to_screen(rig.silhouette.region.pick), 6.f, IM_COL32(255, 140, 0, 230), 0, 2.f);
  if (lasso_.size() > 1) {
    std::vector<ImVec2> pts;
    for (const Eigen::Vector2d& q : lasso_) pts.push_back(to_screen(q));
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), IM_COL32(255, 140, 0, 255), ImDrawFlags_None,
                    1.5f);
  }
  // Bones (violet), cages (teal) as their handles pose them; cuts (black on white) at rest; the shape
  // being drawn.
  const std::vector<HandlePose> poses = handle_poses(rig);
  for (const RigCut& cut : rig.cuts) {
    std::vector<ImVec2> pts;
    for (const Eigen::Vector2d& q : cut.points) pts.push_back(to_screen(q));
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), IM_COL32(255, 255, 255, 230), ImDrawFlags_None,
                    4.f);
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), IM_COL32(0, 0, 0, 255), ImDrawFlags_None, 2.f);
  }
  for (const RigCage& cage : rig.cages) {
    std::vector<ImVec2> pts;
    for (size_t k = 0; k < cage.corners.size(); ++k)
      pts.push_back(to_screen(poses[static_cast<size_t>(cage.handles[k])](cage.corners[k])));
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), IM_COL32(0, 150, 150, 255), ImDrawFlags_Closed,
                    2.f);
  }
  for (const RigBone& bone : rig.bones) {
    const HandlePose& p = poses[static_cast<size_t>(bone.handle)];
    dl->AddLine(to_screen(p(bone.from)), to_screen(p(bone.to)), IM_COL32(150, 40, 200, 255), 4.f);
    dl->AddCircle(to_screen(p(bone.to)), 6.f, IM_COL32(150, 40, 200, 255), 0, 2.f);
  }
  if (!poly_.empty()) {
    std::vector<ImVec2> pts;
    for (const Eigen::Vector2d& q : poly_) pts.push_back(to_screen(q));
    if (tool_ == PaneTool::kBone) pts.push_back(ImGui::GetMousePos());
    dl->AddPolyline(pts.data(), static_cast<int>(pts.size()), IM_COL32(150, 40, 200, 200), ImDrawFlags_None,
                    2.f);
    for (const ImVec2& q : pts) dl->AddCircleFilled(q, 3.f, IM_COL32(150, 40, 200, 200));
  }
  const auto sel = doc_->selection().handle;
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    const RigHandle& h = rig.handles[j];
    const ImVec2 rest = to_screen(h.rest), now = to_screen(poses[j](h.rest));
    dl->AddLine(rest, now, IM_COL32(120, 120, 120, 200), 1.5f);
    const ImU32 c = sel && *sel == j ? IM_COL32(255, 200, 0, 255) : IM_COL32(220, 30, 30, 255);
    dl->AddCircleFilled(now, 5.f, c);
    const float r = 11.f;  // rotation tick
    dl->AddLine(now,
                ImVec2(now.x + r * std::cos(static_cast<float>(h.rotation)),
                       now.y + r * std::sin(static_cast<float>(h.rotation))),
                c, 2.f);
  }
}

std::optional<size_t> App::handle_near(const Eigen::Vector2d& px, double radius_px) const {
  const auto l = doc_->selection().layer;
  if (!l) return std::nullopt;
  const Rig& rig = doc_->project().layers[*l].rig;
  std::optional<size_t> best;
  double bd = radius_px;
  for (size_t j = 0; j < rig.handles.size(); ++j) {
    const double d = (rig.handles[j].rest + rig.handles[j].translation - px).norm();
    if (d <= bd) bd = d, best = j;
  }
  return best;
}

void App::pane_input(int pane, const Eigen::Vector2f& origin, float scale) {
  ImGuiIO& io = ImGui::GetIO();
  const Eigen::Vector2d mouse_px((io.MousePos.x - origin.x()) / scale, (io.MousePos.y - origin.y()) / scale);
  if (ImGui::IsItemHovered() && pane >= 3 && io.MouseWheel != 0)
    set_zoom(free_radius_scale_ * std::pow(0.9, io.MouseWheel));
  if (pane >= 3 && ImGui::IsItemActive() && ImGui::IsMouseDragging(ImGuiMouseButton_Left, 0.f)) {
    set_free_view({free_view_.azimuth - 0.01 * io.MouseDelta.x, free_view_.polar + 0.01 * io.MouseDelta.y});
  }
  // "Frame this": orbit about the point under a double-click (pane 1's clicks are the tools').
  if (pane >= 2 && ImGui::IsItemHovered() && ImGui::IsMouseDoubleClicked(ImGuiMouseButton_Left))
    frame_point(pane, mouse_px);
  if (pane != 1 || busy()) return;
  if (tool_ == PaneTool::kLasso) {  // press, drag around the part, release
    if (ImGui::IsItemActive() && ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
      const Eigen::Vector2d q = mouse_px.cwiseMax(0.0).cwiseMin(
          Eigen::Vector2d(layer_pane_.camera.width, layer_pane_.camera.height));
      if (lasso_.empty() || (q - lasso_.back()).norm() * scale >= 4.0) lasso_.push_back(q);
    } else if (!lasso_.empty()) {
      std::vector<Eigen::Vector2d> polygon = std::move(lasso_);
      lasso_.clear();
      lasso_region(std::move(polygon));
    }
    return;
  }
  if (tool_ == PaneTool::kPick) {
    if (ImGui::IsItemClicked(ImGuiMouseButton_Left)) pick_part(mouse_px);
    return;
  }
  if (tool_ == PaneTool::kBone) {  // drag from the first point to the tip; drag a tip to turn its bone
    const auto l = doc_->selection().layer;
    if (ImGui::IsItemClicked(ImGuiMouseButton_Left) && l) {
      const Rig& rig = doc_->project().layers[*l].rig;
      const std::vector<HandlePose> poses = handle_poses(rig);
      tip_bone_.reset();
      for (size_t b = 0; b < rig.bones.size() && !tip_bone_; ++b)
        if ((poses[static_cast<size_t>(rig.bones[b].handle)](rig.bones[b].to) - mouse_px).norm() * scale <
            8.0)
          tip_bone_ = b;
      poly_.clear();
      if (!tip_bone_) poly_.push_back(mouse_px);
    }
    if (tip_bone_ && ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
      if (!drag_) begin_drag(static_cast<size_t>(doc_->project().layers[*l].rig.bones[*tip_bone_].handle));
      drag_bone_tip(*tip_bone_, mouse_px);
    } else if (tip_bone_) {
      end_drag();
      tip_bone_.reset();
    } else if (poly_.size() == 1 && !ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
      const Eigen::Vector2d from = poly_[0];
      poly_.clear();
      if ((mouse_px - from).norm() * scale >= 4.0) {
        RigShapes s;
        RigBone bone;
        bone.from = from;
        bone.to = mouse_px;
        s.bones.push_back(bone);
        add_rig_shapes(std::move(s));
      }
    }
    return;
  }
  if (tool_ == PaneTool::kCage || tool_ == PaneTool::kCut) {  // click the points; right-click ends
    if (ImGui::IsItemClicked(ImGuiMouseButton_Left)) poly_.push_back(mouse_px);
    if (ImGui::IsItemClicked(ImGuiMouseButton_Right)) {
      RigShapes s;
      if (tool_ == PaneTool::kCage && poly_.size() >= 3) {
        RigCage c;
        c.corners = poly_;
        s.cages.push_back(std::move(c));
      } else if (tool_ == PaneTool::kCut && poly_.size() >= 2) {
        s.cuts.push_back({poly_});
      }
      poly_.clear();
      if (!s.empty()) add_rig_shapes(std::move(s));
    }
    return;
  }
  if (ImGui::IsItemClicked(ImGuiMouseButton_Left)) {
    if (const auto h = handle_near(mouse_px, 8.0 / scale))
      begin_drag(*h);
    else
      add_handle_at_screen(mouse_px);
  }
  if (ImGui::IsItemClicked(ImGuiMouseButton_Right)) {
    if (const auto h = handle_near(mouse_px, 8.0 / scale)) remove_handle(*h);
  }
  if (drag_ && ImGui::IsItemActive() && ImGui::IsMouseDragging(ImGuiMouseButton_Left, 1.f)) {
    const ImVec2 d = ImGui::GetMouseDragDelta(ImGuiMouseButton_Left, 0.f);
    if (io.KeyShift)
      update_drag(Eigen::Vector2d::Zero(), 0.01 * d.x);  // Shift+drag rotates
    else
      update_drag(Eigen::Vector2d(d.x / scale, d.y / scale), 0.0);
  }
  if (drag_ && !ImGui::IsMouseDown(ImGuiMouseButton_Left)) end_drag();
}

void App::add_handle_at_screen(const Eigen::Vector2d& px) {
  if (busy()) return;
  const auto l = doc_->selection().layer;
  if (!l) {
    message("no layer to add a handle to: create one first (Layer > New layer here)", true);
    return;
  }
  const Rig& rig = doc_->project().layers[*l].rig;
  // The click is on the deformed mesh: map it back to the rest mesh (barycentric in the deformed
  // triangle under it; else the nearest deformed vertex within 10 px).
  const Eigen::MatrixX2d V = deformed_vertices(rig);
  const Eigen::MatrixX3i& F = rig.mesh.triangles;
  std::optional<Eigen::Vector2d> rest;
  for (long t = 0; t < F.rows() && !rest; ++t) {
    const Eigen::Vector2d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
    Eigen::Matrix2d m;
    m << b - a, c - a;
    if (std::abs(m.determinant()) < 1e-12) continue;
    const Eigen::Vector2d w = m.inverse() * (px - a);
    if (w.x() >= -1e-9 && w.y() >= -1e-9 && w.sum() <= 1 + 1e-9) {
      const Eigen::Vector2d ra = rig.mesh.vertices.row(F(t, 0)), rb = rig.mesh.vertices.row(F(t, 1)),
                            rc = rig.mesh.vertices.row(F(t, 2));
      rest = ra + w.x() * (rb - ra) + w.y() * (rc - ra);
    }
  }
  if (!rest) {
    double bd = 10.0;
    for (long v = 0; v < V.rows(); ++v)
      if (const double d = (V.row(v).transpose() - px).norm(); d < bd)
        bd = d, rest = rig.mesh.vertices.row(v).transpose();
  }
  if (!rest) {
    message("click inside the layer's silhouette to add a handle", true);
    return;
  }
  const size_t layer = *l;
  const Eigen::Vector2d point = *rest;
  start_job("adding a handle", [this, rig_copy = rig, layer, point]() -> std::function<void()> {
    auto after = std::make_shared<Rig>(rig_with_handle(rig_copy, point));  // worker: re-mesh + BBW
    return [this, after, layer, point] {
      doc_->execute(make_add_handle(layer, *after));
      select_layer(layer);
      doc_->selection().handle = Document::handle_at(doc_->project().layers[layer].rig, point);
      message("handle " + std::to_string(*doc_->selection().handle) + " added; weights solved in " +
              std::to_string(static_cast<int>(last_job_ms_)) + " ms (" +
              std::to_string(after->mesh.vertices.rows()) + " vertices)");
    };
  });
}

void App::begin_drag(size_t handle) {
  const auto l = doc_->selection().layer;
  if (!l || busy()) return;
  const Rig& rig = doc_->project().layers[*l].rig;
  if (handle >= rig.handles.size()) {
    message("no handle " + std::to_string(handle) + " in this layer", true);
    return;
  }
  doc_->selection().handle = handle;
  drag_ = Drag{*l, handle, rig.handles[handle].translation, rig.handles[handle].rotation, false};
}

void App::update_drag(const Eigen::Vector2d& delta_px, double delta_rotation) {
  if (!drag_) return;
  try {
    // A handle with a mirror partner (Layer > Mirror handle) moves it mirrored in the same step.
    doc_->execute(make_move_handle(drag_->layer, drag_->handle, drag_->start_translation + delta_px,
                                   drag_->start_rotation + delta_rotation,
                                   doc_->mirror_partner(drag_->layer, drag_->handle)),
                  drag_->moved);
    drag_->moved = true;
  } catch (const Error& e) {
    message(std::string("move handle: ") + e.what(), true);
    drag_.reset();
  }
}

void App::end_drag() {
  if (!drag_) return;
  folds_ = folded_triangles(doc_->project().layers[drag_->layer].rig);
  if (!folds_.empty())
    message(std::to_string(folds_.size()) + " rig triangles fold over: the edit tears there");
  drag_.reset();
}

void App::remove_handle(size_t handle) {
  const auto l = doc_->selection().layer;
  if (!l || busy()) return;
  try {
    doc_->execute(make_remove_handle(*l, handle));
    select_layer(*l);
    message("handle " + std::to_string(handle) + " removed");
  } catch (const Error& e) {
    message(std::string("remove handle: ") + e.what(), true);
  }
}

void App::set_region(const RegionRequest& region) {
  const auto l = doc_->selection().layer;
  if (!l || busy()) {
    if (!l) message("no layer to restrict: create one first (Layer > New layer here)", true);
    return;
  }
  try {
    doc_->set_region(*l, region);  // renders the layer's mask (GL): on the UI thread
    select_layer(*l);
    message(region.empty() ? "region cleared" : "region set: outside it nothing moves (undo: Ctrl+Z)");
  } catch (const Error& e) {
    message(std::string("region: ") + e.what(), true);
  }
}

void App::add_turn_layer(const TurnRequest& request) {
  const auto l = doc_->selection().layer;
  if (!l || busy()) {
    if (!l) message("turn layer: select a layer with a region (pick part or lasso) first", true);
    return;
  }
  try {
    const size_t i = doc_->new_turn_layer(*l, request);  // renders the layer's mask (GL): on the UI thread
    select_layer(i);
    message("turn layer added: the part turns toward the camera (undo: Ctrl+Z); " +
            describe_turn(*doc_->project().layers[i].turn));
  } catch (const Error& e) {
    message(std::string("turn layer: ") + e.what(), true);
  }
}

void App::lasso_region(std::vector<Eigen::Vector2d> polygon) {
  if (polygon.size() < 3) {
    message("lasso: drag around the part to edit", true);
    return;
  }
  RegionRequest r;
  r.polygon = std::move(polygon);
  r.source = "lasso";
  set_region(r);
}

void App::add_rig_shapes(RigShapes shapes) {
  if (busy()) return;
  const auto l = doc_->selection().layer;
  if (!l) {
    message("no layer to add to: create one first (Layer > New layer here)", true);
    return;
  }
  const size_t layer = *l;
  const std::string what = !shapes.bones.empty() ? "bone" : !shapes.cages.empty() ? "cage" : "cut";
  start_job(
      "adding a " + what,
      [this, rig_copy = doc_->project().layers[layer].rig, shapes, layer, what]() -> std::function<void()> {
        auto after = std::make_shared<Rig>(rig_with_shapes(rig_copy, shapes));  // worker: re-mesh + BBW
        return [this, after, layer, what] {
          doc_->execute(make_add_handle(layer, *after, "add " + what));
          select_layer(layer);
          message(what + " added; weights solved in " + std::to_string(static_cast<int>(last_job_ms_)) +
                  " ms (" + std::to_string(after->mesh.vertices.rows()) + " vertices)");
        };
      });
}

void App::drag_bone_tip(size_t bone, const Eigen::Vector2d& px) {
  if (!drag_) return;
  try {
    const Rig& rig = doc_->project().layers[drag_->layer].rig;
    const double theta = bone_rotation_towards(rig, bone, px);
    update_drag(Eigen::Vector2d::Zero(), theta - drag_->start_rotation);
  } catch (const Error& e) {
    message(std::string("turn bone: ") + e.what(), true);
  }
}

void App::pick_part(const Eigen::Vector2d& px) {
  RegionRequest r;
  r.pick = px;
  r.source = "pick part";
  const auto l = doc_->selection().layer;
  if (select_mode_ == SelectMode::kConnected || !l || busy()) {
    set_region(r);
    return;
  }
  // GrabCut (as `edit --pick`): the part the layer's render and its depth separate; its depth span
  // becomes the layer's depth range (the Layers panel shows it), in the same undoable step.
  try {
    const ProjectLayer& layer = doc_->project().layers[*l];
    Project below = doc_->project();
    below.layers.resize(*l);
    const DeformationField field = build_field(below);
    LayerRequest req;
    req.view = layer.rig.view;
    req.camera = layer.rig.camera;
    req.rig.region = r;
    req.clip = layer.clip;  // on a character: segmented on the render at the layer's pose
    req.time = layer.time;
    req.anchor = layer.anchor;
    PartRenderers renderers;
    renderers.color = [this](const Model& m, const Camera& c) {
      mask_gen_ = 0;  // mask_gl_ holds another model now
      return mask_gl_->render(m, c).rgba;
    };
    renderers.depth = [](const Model& m, const Camera& c) { return surface_depth_image(m, c); };
    renderers.mask = mask_renderer_;
    PartSelectOptions o;
    o.depth_threshold = select_depth_;
    const PartSelection sel = select_layer_part(below, field, doc_->model(), req, renderers, o);
    r.part = sel.mask;
    LayerDepth d = layer.depth;
    d.use_range = true;
    d.near = sel.depth_range[0], d.far = sel.depth_range[1];
    doc_->set_region(*l, r, d);
    select_layer(*l);
    char text[200];
    std::snprintf(text, sizeof text,
                  "picked part (GrabCut): %zu px; depth range %.4g..%.4g (Layers panel; undo: Ctrl+Z)",
                  sel.pixels, d.near, d.far);
    message(text);
  } catch (const Error& e) {
    message(std::string("pick part: ") + e.what(), true);
  }
}

void App::mirror_selected_handle(std::optional<std::array<Eigen::Vector2d, 2>> line) {
  const auto l = doc_->selection().layer;
  const auto h = doc_->selection().handle;
  if (!l || !h || busy()) {
    if (!busy()) message("mirror handle: select a handle first", true);
    return;
  }
  try {
    const auto used = line ? *line : doc_->auto_mirror_line(*l);
    const size_t b = doc_->mirror_handle(*l, *h, used);
    char text[200];
    std::snprintf(
        text, sizeof text,
        "handle %zu mirrors handle %zu across the line (%.1f, %.1f)-(%.1f, %.1f)%s: they move together", b,
        *h, used[0].x(), used[0].y(), used[1].x(), used[1].y(), line ? "" : " (the model's symmetry plane)");
    message(text);
  } catch (const Error& e) {
    message(std::string("mirror handle: ") + e.what(), true);
  }
}

void App::mirror_selected_layer(const std::string& plane) {
  const auto l = doc_->selection().layer;
  if (!l || busy()) {
    if (!busy()) message("mirror layer: select a layer first", true);
    return;
  }
  try {
    const MirrorPlane p = parse_mirror_plane(plane, doc_->model());
    const size_t m = doc_->add_mirror_layer(*l, p);
    select_layer(m);
    char text[200];
    std::snprintf(text, sizeof text, "layer %zu mirrors layer %zu through %.4f,%.4f,%.4f,%.4f", m, *l,
                  p.normal.x(), p.normal.y(), p.normal.z(), p.d);
    message(text);
  } catch (const Error& e) {
    message(std::string("mirror layer: ") + e.what(), true);
  }
}

void App::set_zoom(double radius_scale) {
  leave_shot_view();
  free_radius_scale_ = std::clamp(radius_scale, 0.02, 20.0);
}

bool App::frame_point(int pane, const Eigen::Vector2d& px) {
  leave_shot_view();
  if (pane < 2 || pane > 4) {
    message("frame this: double-click in pane 2 (the layer's view), 3 or 4 (the free view)", true);
    return false;
  }
  // The camera and the model as the pane draws them (pane 2: the layer's view; 4: undeformed).
  OrbitView v = free_view_;
  OrbitParams params = free_params();
  if (pane == 2) {
    const LayerView lv = layer_view_of(*doc_, free_view_, free_params_at(options_.rig_size));
    v = lv.view, params = lv.camera;
  }
  char where[96];
  std::snprintf(where, sizeof where, "(%.0f, %.0f) in pane %d", px.x(), px.y(), pane);
  try {
    const Camera cam = make_orbit_camera(v, params);
    const FieldView fv(v, params);
    Model deformed;
    const Model* shown = &doc_->model();
    if (doc_->has_character()) {  // posed at the timeline's time, as the pane draws it
      deformed = deform_character_model(pane == 4 ? *doc_->rest_character_field() : *doc_->character_field(),
                                        FieldView(v, cam.eye()), doc_->now(), doc_->model());
      shown = &deformed;
    } else if (pane != 4 && !doc_->field().is_identity(fv)) {
      deform_model(doc_->field(), fv, doc_->model(), deformed);
      shown = &deformed;
    }
    const auto hit = pick_surface(*shown, cam, px);
    if (!hit) {
      message(std::string("frame this: nothing of the model at ") + where + "; the view is unchanged");
      return false;
    }
    free_target_ = hit->point;
    free_radius_scale_ = hit->depth / framing_.radius;  // at the point's depth: the view pans to it
    set_free_view(v);
    char text[160];
    std::snprintf(text, sizeof text, "orbiting about (%.3f, %.3f, %.3f), picked at %s", hit->point.x(),
                  hit->point.y(), hit->point.z(), where);
    message(text);
    return true;
  } catch (const Error& e) {
    message(std::string("frame this: ") + e.what(), true);
    return false;
  }
}

void App::frame_region() {
  leave_shot_view();
  const auto l = doc_->selection().layer;
  if (!l) {
    message("frame region: no layer is selected", true);
    return;
  }
  try {
    FramingOptions o = framing_options(options_.pane_size);
    o.fov_deg = rad_to_deg(framing_.fov_y);
    const OrbitParams p = doc_->frame_layer_region(*l, o);
    free_target_ = p.target;
    free_radius_scale_ = p.radius / framing_.radius;
    const bool region = !doc_->project().layers[*l].rig.silhouette.region.empty();
    char text[200];
    std::snprintf(text, sizeof text, "framed layer '%s''s %s: target (%.3f, %.3f, %.3f), radius %.3f",
                  doc_->project().layers[*l].name.c_str(), region ? "region" : "silhouette", p.target.x(),
                  p.target.y(), p.target.z(), p.radius);
    message(text);
  } catch (const Error& e) {
    message(e.what(), true);
  }
}

void App::frame_all() {
  leave_shot_view();
  free_target_ = framing_.target;
  free_radius_scale_ = 1.0;
  message("framed the whole model (its bulk: model/framing.h)");
}

void App::set_reference(const std::string& path, float opacity) {
  reference_opacity_ = std::clamp(opacity, 0.f, 1.f);
  if (path == reference_path_ && (reference_texture_ || path.empty())) return;
  if (reference_texture_) glDeleteTextures(1, &reference_texture_), reference_texture_ = 0;
  reference_path_.clear();
  if (path.empty()) return;
  try {
    const Image img = read_image(path);  // RGBA, row 0 at the top (uploaded first: v = 0 at the top)
    glGenTextures(1, &reference_texture_);
    glBindTexture(GL_TEXTURE_2D, reference_texture_);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, img.width, img.height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                 img.data.data());
    glBindTexture(GL_TEXTURE_2D, 0);
    reference_path_ = path;
    message("reference image " + path + " (" + std::to_string(img.width) + "x" + std::to_string(img.height) +
            ") over the layer panes");
  } catch (const Error& e) {
    message(std::string("reference image: ") + e.what(), true);
  }
}

Image App::pane_image(int pane) {
  PaneRender& p = pane <= 2 || (pane == 3 && share_free_) ? layer_pane_
                  : pane == 3                             ? free_pane_
                                                          : original_pane_;
  Image img = p.shown->read_back().rgba;
  const LayerView lv = layer_view_of(*doc_, free_view_, free_params_at(options_.rig_size));
  if (pane == 1 && lv.rig) img = draw_rig_overlay(img, *lv.rig, true);
  return img;
}

}  // namespace anamorph::studio
