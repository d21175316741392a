// Pane 1's overlays (the layer's 2D mesh, folds, region and lasso, bones, cages and cuts, handles) and
// the panes' mouse input: orbit and zoom in the free panes, "frame this", and pane 1's tools (handles,
// lasso, pick part, bone, cage, cut), which call the actions in app_actions.cpp.
#include <imgui.h>

#include <cmath>
#include <cstdio>

#include "app.h"
#include "layer_view.h"

namespace anamorph::studio {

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

}  // namespace anamorph::studio
