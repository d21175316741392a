// The layer edits shared by pane 1's tools and the script: adding, dragging and removing handles,
// the region (lasso, pick part: connected or GrabCut), bones, cages and cuts, a turn layer, and
// mirroring a handle or a layer. Each is one undoable step of the document; re-meshing and weights run
// as a worker job.
#include <cmath>
#include <cstdio>
#include <memory>

#include "anamorph/core/error.h"
#include "anamorph/project/layer_part.h"
#include "anamorph/render/surface_pick.h"
#include "anamorph/rig/part_select.h"
#include "app.h"

namespace anamorph::studio {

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

}  // namespace anamorph::studio
