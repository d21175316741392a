// Projects in Python: anamorph.Project (open, create, save; list, enable, reorder, remove, rename
// layers; add a layer authored from a view with a handle script, as `anamorph edit --add-layer`),
// its field and its model deformed or baked for a view.
//
// The layer options are keyword arguments of add_layer that mirror the CLI's options one for one, so
// that new per-layer options (regions, orbit targets) are one more keyword each.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/field/vdg_identity_views.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/layer_part.h"
#include "anamorph/project/mirror.h"
#include "anamorph/project/pipeline.h"
#include "anamorph/project/project.h"
#include "anamorph/project/turn.h"
#include "anamorph/render/surface_pick.h"
#include "anamorph/rig/part_select.h"
#include "character.h"
#include "convert.h"
#include "handles.h"
#include "project_session.h"

namespace anamorph::python {

namespace {

size_t layer_index(const PyProject& p, long index) {
  const long n = static_cast<long>(p.project.layers.size());
  const long i = index < 0 ? index + n : index;
  if (i < 0 || i >= n)
    throw InputError("layer " + std::to_string(index) + " out of range (the project has " +
                     std::to_string(n) + " layer" + (n == 1 ? "" : "s") + "; indices from 0)");
  return static_cast<size_t>(i);
}

py::dict layer_dict(const ProjectLayer& l) {
  py::dict d;
  d["name"] = l.name;
  d["enabled"] = l.enabled;
  d["view"] = from_view(l.rig.view);
  d["basis"] = l.basis.kind == BasisKind::kGeodesic ? "geodesic" : "separable";
  d["width"] = py::make_tuple(l.basis.width_azimuth_deg, l.basis.width_polar_deg);
  d["depth_range"] =
      l.depth.use_range ? py::object(py::make_tuple(l.depth.near, l.depth.far)) : py::object(py::none());
  d["depth_falloff"] = l.depth.falloff;
  d["handles"] = l.rig.handles.size();
  d["vertices"] = l.rig.mesh.vertices.rows();
  d["rig"] = std::make_shared<Rig>(l.rig);
  d["pose"] = l.clip.empty() ? py::object(py::none()) : py::object(py::make_tuple(l.clip, l.time));
  d["anchor"] = l.anchor.empty() ? py::object(py::none()) : py::object(py::str(l.anchor));
  if (l.turn) {  // a turn layer (docs/design.md §29), angles in degrees
    const TurnLayer& t = *l.turn;
    py::dict td;
    td["pivot"] = py::make_tuple(t.pivot.x(), t.pivot.y(), t.pivot.z());
    td["axis"] =
        t.axis ? py::object(py::make_tuple(t.axis->x(), t.axis->y(), t.axis->z())) : py::object(py::none());
    td["gain_az"] = t.gain_azimuth;
    td["gain_el"] = t.gain_elevation;
    td["limit_az"] = py::make_tuple(rad_to_deg(t.min_azimuth), rad_to_deg(t.max_azimuth));
    td["limit_el"] = py::make_tuple(rad_to_deg(t.min_elevation), rad_to_deg(t.max_elevation));
    td["box_centre"] = py::make_tuple(t.box_centre.x(), t.box_centre.y(), t.box_centre.z());
    td["box_half"] = py::make_tuple(t.box_half.x(), t.box_half.y(), t.box_half.z());
    td["falloff"] = t.falloff;
    td["always_on"] = t.always_on;
    d["turn"] = td;
  } else {
    d["turn"] = py::none();
  }
  return d;
}

}  // namespace

void PyProject::rebuild() { field = std::make_shared<DeformationField>(build_field(project)); }

std::shared_ptr<PyProject> PyProject::open(const std::string& path, const std::string& model_override) {
  auto p = std::make_shared<PyProject>();
  std::string warning;
  {
    py::gil_scoped_release release;
    p->path = path;
    p->project = load_project(path);
    const std::string model = model_override.empty() ? resolve_model_path(p->project, path) : model_override;
    if (model_override.empty() && !model_matches_checksum(p->project, path))
      warning = "model '" + model + "' changed since the project was made (checksum differs)";
    p->model = std::make_shared<Model>(load_model_or_builtin(model, {}, {}, &p->read_info));
    to_y_up(*p->model, p->project.up);  // the project works Y-up
    p->rebuild();
  }
  if (!warning.empty()) warn(warning);
  for (const std::string& w : p->read_info.warnings) warn("'" + p->project.model_path + "': " + w);
  return p;
}

namespace {

using ProjectClass = py::class_<PyProject, std::shared_ptr<PyProject>>;

// Opening, creating and saving project files.
void bind_project_files(ProjectClass& cls) {
  cls.def_static(
      "open",
      [](const std::filesystem::path& path, const std::string& model) {
        return PyProject::open(path.string(), model);
      },
      py::arg("path"), py::arg("model") = "",
      "Opens a project and loads its model (or `model` instead, e.g. another resolution); warns when "
      "the model file changed since the project was made. Raises IoError / FormatError.");
  cls.def_static(
      "create",
      [](const std::filesystem::path& model_arg, const std::filesystem::path& file, const std::string& up) {
        const std::string model = model_arg.string(), path = file.string();
        auto p = std::make_shared<PyProject>();
        p->path = path;
        p->project = new_project(model, path);
        p->project.up = parse_up_axis(up);
        {
          py::gil_scoped_release release;
          p->model = std::make_shared<Model>(
              load_model_or_builtin(resolve_model_path(p->project, path), {}, {}, &p->read_info));
          if (p->model->empty()) throw InputError("model '" + model + "' is empty");
          to_y_up(*p->model, p->project.up);
          p->rebuild();
        }
        for (const std::string& w : p->read_info.warnings) warn("'" + model + "': " + w);
        return p;
      },
      py::arg("model"), py::arg("path"), py::arg("up") = "+y",
      R"doc(Starts a project on a model file or built-in model ("demo", "demo:N", "demo-mesh") to be saved at
path (the model is recorded relative to it, with its checksum); up: the model file's up axis ("+y",
"-y", "+z"). Nothing is written until save() (as `anamorph new` does on save).)doc");
  cls.def(
      "save",
      [](PyProject& p, std::optional<std::filesystem::path> file) {
        const std::optional<std::string> path =
            file ? std::optional<std::string>(file->string()) : std::nullopt;
        const std::string out = path ? *path : p.path;
        if (out.empty()) throw InputError("save: the project has no path yet; pass one");
        if (path && *path != p.path && !is_builtin_model(p.project.model_path)) {
          // The model is stored relative to the project's folder: re-anchor it for the new place.
          const std::string model = resolve_model_path(p.project, p.path);
          Project moved = new_project(model, out);
          p.project.model_path = moved.model_path;
        }
        without_gil([&] {
          save_project(out, p.project);
          return 0;
        });
        p.path = out;
      },
      py::arg("path") = py::none(),
      "Writes the project atomically (to path, or where it was opened / created).");
}

// The project's model, field and blending settings.
void bind_project_settings(ProjectClass& cls) {
  cls.def_property_readonly(
      "path", [](const PyProject& p) { return p.path; }, "Where the project is saved.");
  cls.def_property_readonly(
      "model_path", [](const PyProject& p) { return p.project.model_path; },
      "The model as the project records it (relative to the project's folder, or built-in).");
  cls.def_property_readonly(
      "up", [](const PyProject& p) { return up_axis_name(p.project.up); },
      "The model file's up axis (\"+y\", \"-y\", \"+z\").");
  cls.def_property_readonly(
      "model", [](const PyProject& p) { return p.model; },
      "The undeformed model (Y-up). Editing its arrays changes what later renders and "
      "layers see, not the model file.");
  cls.def_property_readonly(
      "field", [](const PyProject& p) { return p.field; }, "The project's Field (a snapshot).");
  cls.def_property(
      "blend", [](const PyProject& p) { return p.project.blend == BlendMode::kVdg ? "vdg" : "composition"; },
      [](PyProject& p, const std::string& mode) {
        if (mode != "composition" && mode != "vdg")
          throw InputError("blend: expected \"composition\" or \"vdg\", got '" + mode + "'");
        p.project.blend = mode == "vdg" ? BlendMode::kVdg : BlendMode::kComposition;
        p.rebuild();
      },
      "The blend mode: \"composition\" (the paper's) or \"vdg\" (Rademacher 1999, for comparison).");
  cls.def_property(
      "auto_identity_views", [](const PyProject& p) { return p.project.vdg.auto_identity_views; },
      [](PyProject& p, bool on) {
        p.project.vdg.auto_identity_views = on;
        p.rebuild();
      },
      "VDG mode: identity views on a ring 2.5 basis widths around each key view (default True).");
  cls.def_property(
      "identity_views",
      [](const PyProject& p) {
        py::list l;
        for (const auto& v : p.project.vdg.identity_views_deg) l.append(py::make_tuple(v[0], v[1]));
        return l;
      },
      [](PyProject& p, py::iterable views) {
        std::vector<Eigen::Vector2d> out;
        for (py::handle v : views) {
          to_view(v, "identity_views");  // validates
          out.push_back(to_pair(v, "identity_views", "(azimuth, polar) in degrees"));
        }
        p.project.vdg.identity_views_deg = out;
        p.rebuild();
      },
      "VDG mode: identity key views set by hand, (azimuth, polar) in degrees.");
}

// The layer stack: listing, switching, removing, moving, renaming layers.
void bind_layer_stack(ProjectClass& cls) {
  cls.def("__len__", [](const PyProject& p) { return p.project.layers.size(); });
  cls.def_property_readonly(
      "layers",
      [](const PyProject& p) {
        py::list l;
        for (const ProjectLayer& layer : p.project.layers) l.append(layer_dict(layer));
        return l;
      },
      R"doc(The layers in stacking order, as dicts (copies): name, enabled, view (degrees), basis
("separable" / "geodesic"), width (degrees), depth_range ((near, far) or None), depth_falloff,
handles and vertices (counts), rig (a Rig).)doc");
  cls.def(
      "enable_layer",
      [](PyProject& p, long i, bool on) {
        p.project.layers[layer_index(p, i)].enabled = on;
        p.rebuild();
      },
      py::arg("index"), py::arg("enabled") = true, "Switches a layer on (or off with enabled=False).");
  cls.def(
      "disable_layer",
      [](PyProject& p, long i) {
        p.project.layers[layer_index(p, i)].enabled = false;
        p.rebuild();
      },
      py::arg("index"), "Switches a layer off (it stays in the project).");
  cls.def(
      "remove_layer",
      [](PyProject& p, long i) {
        p.project.layers.erase(p.project.layers.begin() + static_cast<long>(layer_index(p, i)));
        p.rebuild();
      },
      py::arg("index"), "Removes a layer.");
  cls.def(
      "move_layer",
      [](PyProject& p, long from, long to) {
        const size_t a = layer_index(p, from), b = layer_index(p, to);
        ProjectLayer l = std::move(p.project.layers[a]);
        p.project.layers.erase(p.project.layers.begin() + static_cast<long>(a));
        p.project.layers.insert(p.project.layers.begin() + static_cast<long>(b), std::move(l));
        p.rebuild();
      },
      py::arg("index"), py::arg("to"),
      "Moves a layer to position `to` in the stack (composition order: later layers act on earlier ones' "
      "result).");
  cls.def(
      "rename_layer",
      [](PyProject& p, long i, const std::string& name) { p.project.layers[layer_index(p, i)].name = name; },
      py::arg("index"), py::arg("name"), "Renames a layer.");
  cls.def(
      "set_layer_pose",
      [](PyProject& p, long i, const std::optional<std::string>& clip, double time) {
        ProjectLayer& l = p.project.layers[layer_index(p, i)];
        const CharacterTime t = character_time(*p.model, clip, time, "set_layer_pose");
        l.clip = t.is_rest() ? "" : *clip;
        l.time = t.is_rest() ? 0.0 : t.time;
      },
      py::arg("index"), py::arg("clip") = py::none(), py::arg("time") = 0.0,
      "Sets the pose a layer was authored at on a skinned model: `time` (s) of `clip` (None: the rest "
      "pose). Its displacement is carried to bind space through each vertex's skinning at that pose "
      "(docs/design.md §23). Raises InputError for an unknown clip (listing the clips).");
  cls.def(
      "set_layer_anchor",
      [](PyProject& p, long i, const std::optional<std::string>& joint) {
        ProjectLayer& l = p.project.layers[layer_index(p, i)];
        const std::string name = joint.value_or("");
        if (!name.empty()) {
          if (p.model->character.empty())
            throw InputError("set_layer_anchor: joint '" + name + "' given, but the model has no skeleton");
          find_joint_or_throw(p.model->character, name, "set_layer_anchor");
        }
        l.anchor = name;
      },
      py::arg("index"), py::arg("joint") = py::none(),
      "Sets the joint whose frame a layer's view is measured in (None: the skeleton's root), as `edit "
      "--anchor`. Raises InputError for an unknown joint (listing the joints).");
}

// Mirroring a layer (mirror_layer), as `anamorph edit --mirror-layer`.
void bind_layer_mirror(ProjectClass& cls) {
  cls.def(
      "mirror_layer",
      [](PyProject& p, long i, const py::object& plane) {
        const size_t k = layer_index(p, i);
        MirrorPlane m;
        if (py::isinstance<py::str>(plane)) {
          const std::string text = plane.cast<std::string>();
          if (text != "auto" && text != "x" && text != "y" && text != "z")
            throw InputError("mirror_layer: plane must be 'auto', 'x', 'y', 'z' or (nx, ny, nz, d), got '" +
                             text + "'");
          m = parse_mirror_plane(text, *p.model);
        } else {
          const auto v = plane.cast<std::vector<double>>();
          if (v.size() != 4)
            throw InputError("mirror_layer: plane must be 'auto', 'x', 'y', 'z' or (nx, ny, nz, d)");
          m = make_mirror_plane(Eigen::Vector4d(v[0], v[1], v[2], v[3]));
        }
        p.project.layers.push_back(mirror_layer(p.project.layers[k], m));
        p.rebuild();
        return py::make_tuple(m.normal.x(), m.normal.y(), m.normal.z(), m.d);
      },
      py::arg("index"), py::arg("plane") = "auto",
      "Adds the mirror image of layer `index` through a plane on top of the stack (as `anamorph edit "
      "--mirror-layer`): 'x', 'y', 'z' (through the model's centre), (nx, ny, nz, d) for n.p = d, or "
      "'auto' (the model's reflection plane, made vertical or horizontal). Returns the plane used as "
      "(nx, ny, nz, d).");
}

// Authoring a layer (add_layer), as `anamorph edit --add-layer`.
void bind_layer_authoring(ProjectClass& cls) {
  cls.def(
      "add_layer",
      [](PyProject& p, py::handle view, py::handle handles, py::handle width, bool geodesic,
         py::handle depth_range, double depth_falloff, const std::string& name, py::handle size, double fov,
         std::optional<double> radius, double min_angle, double max_area, py::handle target,
         py::handle region, py::handle pick, double min_opacity, const std::string& select,
         double select_depth) {
        LayerRequest req;
        req.name = name;
        req.view = to_view(view);
        const auto [w, h] = to_size(size);
        FramingOptions framing{.radius = radius, .fov_deg = fov, .width = w, .height = h};
        if (!target.is_none()) {
          const FloatArray t = float_array(target, "target", {3}, "(3,)");
          framing.target = Eigen::Vector3d(t.data()[0], t.data()[1], t.data()[2]);
        }
        req.camera = frame_model(*p.model, framing);
        // The region, as `edit --region` / `--pick`: a polygon (N, 2) in px, or a mask (H, W) of the
        // render's size; or the part under a pixel.
        if (!region.is_none() && !pick.is_none())
          throw InputError("add_layer: give region or pick, not both");
        if (!region.is_none()) {
          const py::array a = py::array::ensure(region);
          if (a && a.ndim() == 2 && a.shape(1) == 2 && !(a.shape(0) == h && a.shape(1) == w)) {
            const FloatArray poly = float_array(region, "region", {-1, 2}, "(N, 2)");
            for (py::ssize_t k = 0; k < poly.shape(0); ++k)
              req.rig.region.polygon.emplace_back(poly.at(k, 0), poly.at(k, 1));
            req.rig.region.source = "region (polygon array)";
          } else {
            int mw = 0, mh = 0;
            req.rig.region.mask = mask_image(region, &mw, &mh);
            if (mw != w || mh != h)
              throw InputError("region: the mask is " + std::to_string(mw) + "x" + std::to_string(mh) +
                               ", the layer's view is " + std::to_string(w) + "x" + std::to_string(h));
            req.rig.region.source = "region (mask array)";
          }
        }
        if (!pick.is_none()) {
          req.rig.region.pick = to_pair(pick, "pick", "a pixel (x, y)");
          req.rig.region.source = "pick";
        }
        req.min_opacity = min_opacity;
        const Eigen::Vector2d widths =
            to_pair(width, "width", "(azimuth, polar) widths in degrees, e.g. (15, 15)");
        req.basis.width_azimuth_deg = widths[0];
        req.basis.width_polar_deg = widths[1];
        req.basis.kind = geodesic ? BasisKind::kGeodesic : BasisKind::kSeparable;
        if (!depth_range.is_none()) req.depth_range = to_depth_range(depth_range);
        req.depth_falloff = depth_falloff;
        req.rig.mesh.min_angle_deg = min_angle;
        req.rig.mesh.max_area_px2 = max_area;
        // How a pick or a polygon becomes the region, as `edit --select`: GrabCut by default for a pick.
        RegionRequest& rr = req.rig.region;
        const SelectMode mode = select.empty() ? (rr.pick ? SelectMode::kGrabCut : SelectMode::kConnected)
                                               : parse_select_mode(select);
        if (!(select_depth >= 0) || !std::isfinite(select_depth))
          throw InputError("select_depth must be a finite depth >= 0 (0: automatic)");
        const HandleScript script = handle_script(handles, w, h, [&] {
          return model_mirror_line(*p.model, make_orbit_camera(req.view, req.camera));
        });
        ProjectLayer layer;
        {
          py::gil_scoped_release release;
          Gl& gl = Gl::instance();
          auto lock = gl.lock();
          if (mode == SelectMode::kGrabCut && (rr.pick || !rr.polygon.empty())) {
            // The part segmented on the layer's render and its half-opacity depth (as the CLI does);
            // its depth span becomes the depth range unless one is given.
            PartRenderers renderers;
            renderers.color = [&gl](const Model& m, const Camera& c) {
              return gl.renderer().render(m, c).rgba;
            };
            renderers.depth = [](const Model& m, const Camera& c) { return surface_depth_image(m, c); };
            renderers.mask = gl.mask_renderer();
            PartSelectOptions o;
            o.depth_threshold = select_depth;
            const PartSelection sel = select_layer_part(p.project, *p.field, *p.model, req, renderers, o);
            rr.part = sel.mask;
            if (!req.depth_range) req.depth_range = sel.depth_range;
          }
          layer = author_layer(p.project, *p.model, req, script, gl.mask_renderer());
        }
        const auto folds = folded_triangles(layer.rig);
        if (!folds.empty())
          warn("layer '" + layer.name + "': " + std::to_string(folds.size()) +
               " rig triangles fold over (det <= 0); the edit tears there");
        p.project.layers.push_back(std::move(layer));
        p.rebuild();
        return p.project.layers.size() - 1;
      },
      py::arg("view"), py::arg("handles"), py::kw_only(), py::arg("width") = py::make_tuple(15.0, 15.0),
      py::arg("geodesic") = false, py::arg("depth_range") = py::none(), py::arg("depth_falloff") = 0.05,
      py::arg("name") = "", py::arg("size") = py::make_tuple(400, 400), py::arg("fov") = 50.0,
      py::arg("radius") = py::none(), py::arg("min_angle") = 32.5, py::arg("max_area") = 20.0,
      py::arg("target") = py::none(), py::arg("region") = py::none(), py::arg("pick") = py::none(),
      py::arg("min_opacity") = kDefaultMinOpacity, py::arg("select") = "", py::arg("select_depth") = 0.0,
      R"doc(Adds a layer on top, as `anamorph edit --add-layer`: renders the model as already deformed
at view (degrees) through a camera framing it (size px, fov degrees, radius), meshes its silhouette
with the handles inserted, solves the weights and poses the handles. handles: a handle script as
dicts {"at": (x, y), "translate": (dx, dy), "rotate_deg": a} (a list, or {"handles": [...]}) or an
array (N, 2) / (N, 4) / (N, 5) of x, y[, dx, dy[, rotate_deg]], px in that render (x right, y down),
rotations in degrees clockwise on screen; handles without a translation pin the model. width: how far
from its view the edit acts, (azimuth, polar) degrees (B = e^-1/2 one width away; geodesic uses the
first); depth_range (near, far) camera depths the layer acts on, with a soft edge depth_falloff;
min_angle / max_area: rig mesh quality; target (x, y, z): the orbit target (default: the model's bulk
centre); region: a polygon (N, 2) in px or a mask (H, W) of the render's size, outside which the layer
is the identity; pick (x, y): the part under that pixel instead; select: how pick and a polygon region
select, as `edit --select`: "grabcut" (the part the render's colours and depth separate, GrabCut
seeded there; its depth span becomes depth_range unless given; the default for pick) or "connected"
(the connected silhouette; the default for a polygon); select_depth: GrabCut's depth threshold, world
units (0: automatic); min_opacity: splats fainter than this do not make the silhouette. A handle script
with "mirror_line": "auto" mirrors across the model's symmetry plane projected into this view. Returns
the new layer's index. Needs EGL.)doc");
}

// The project's deformation as `anamorph bake` makes it: a model without a skeleton by the plain field; a
// skinned one posed at the time (a still model) or, without a time, corrected in bind space.
Model deform_at(const PyProject& p, const OrbitView& v, const std::optional<std::string>& clip,
                std::optional<double> time) {
  if (p.model->character.empty()) {
    if (clip && !clip->empty())
      throw InputError("deform: clip '" + *clip + "' given, but the model has no skeleton");
    return deform_model(*p.field, v, *p.model);
  }
  const CharacterField field(*p.field, p.model->character, layer_bindings(p.project, p.model->character));
  // The camera `anamorph bake` deforms for (the framed orbit at 400x400, fov 50).
  const FieldView seen(v, frame_model(*p.model, {.width = 400, .height = 400}));
  const CharacterTime now = character_time(*p.model, clip, time.value_or(0.0), "deform");
  if (time) return deform_character_model(field, seen, now, *p.model);
  return deform_character_bind(field, seen, now, *p.model);
}

Eigen::Vector3d to_xyz(py::handle obj, const char* what) {
  const FloatArray a = float_array(obj, what, {3}, "(3,)");
  return {a.data()[0], a.data()[1], a.data()[2]};
}

// Authoring a turn layer, as `anamorph edit --add-turn-layer`.
void bind_turn_authoring(ProjectClass& cls) {
  cls.def(
      "add_turn_layer",
      [](PyProject& p, py::handle view, py::handle pick, py::handle region, py::handle pivot, py::handle axis,
         double gain_az, double gain_el, py::handle limit_az, py::handle limit_el,
         std::optional<double> falloff, bool always_on, py::handle width, const std::string& name,
         py::handle size, double fov, std::optional<double> radius, py::handle target, double select_depth,
         const std::optional<std::string>& clip, double time, const std::optional<std::string>& anchor) {
        if (pick.is_none() == region.is_none())
          throw InputError("add_turn_layer: give pick (x, y) or region (a mask (H, W)), one of them");
        TurnRequest r;
        r.name = name;
        r.view = to_view(view);
        const auto [w, h] = to_size(size);
        FramingOptions framing{.radius = radius, .fov_deg = fov, .width = w, .height = h};
        if (!target.is_none()) framing.target = to_xyz(target, "target");
        r.camera = frame_model(*p.model, framing);
        const Eigen::Vector2d widths = to_pair(width, "width", "(azimuth, polar) widths in degrees");
        r.basis.width_azimuth_deg = widths[0];
        r.basis.width_polar_deg = widths[1];
        if (!pivot.is_none()) r.pivot = to_xyz(pivot, "pivot");
        if (!axis.is_none()) r.axis = to_xyz(axis, "axis");
        r.gain_azimuth = gain_az;
        r.gain_elevation = gain_el;
        r.limit_azimuth_deg = to_pair(limit_az, "limit_az", "(min, max) degrees");
        r.limit_elevation_deg = to_pair(limit_el, "limit_el", "(min, max) degrees");
        if (falloff) {
          if (!(*falloff > 0)) throw InputError("add_turn_layer: falloff must be a positive number");
          r.falloff = *falloff;
        }
        r.always_on = always_on;
        // On a skinned character: the pose it is authored at and its anchor joint, as `edit --clip --time
        // --anchor` (checked before any render).
        const CharacterTime when = character_time(*p.model, clip, time, "add_turn_layer");
        if (!when.is_rest()) {
          r.clip = *clip;
          r.time = time;
        }
        if (anchor && !anchor->empty()) {
          if (p.model->character.empty())
            throw InputError("add_turn_layer: joint '" + *anchor + "' given, but the model has no skeleton");
          find_joint_or_throw(p.model->character, *anchor, "add_turn_layer anchor");
          r.anchor = *anchor;
        }
        Image mask;
        std::optional<Eigen::Vector2d> range;
        if (!region.is_none()) {
          int mw = 0, mh = 0;
          mask = mask_image(region, &mw, &mh);
          if (mw != w || mh != h)
            throw InputError("region: the mask is " + std::to_string(mw) + "x" + std::to_string(mh) +
                             ", the layer's view is " + std::to_string(w) + "x" + std::to_string(h));
        }
        const Eigen::Vector2d at =
            pick.is_none() ? Eigen::Vector2d::Zero() : to_pair(pick, "pick", "a pixel (x, y)");
        ProjectLayer layer;
        {
          py::gil_scoped_release release;
          LayerRequest req = turn_layer_place(r);  // its view, camera, pose and anchor
          // The model as the layer is authored on: on a character, posed at the clip and time.
          const Model seen = layer_scene(p.project, *p.field, *p.model, req);
          const Camera camera = make_orbit_camera(r.view, r.camera);
          const std::vector<float> depth = surface_depth_image(seen, camera);
          if (mask.empty()) {  // the pick, segmented with GrabCut as `edit --pick` does
            req.rig.region.pick = at;
            req.rig.region.source = "pick";
            Gl& gl = Gl::instance();
            auto lock = gl.lock();
            PartRenderers renderers;
            renderers.color = [&gl](const Model& m, const Camera& c) {
              return gl.renderer().render(m, c).rgba;
            };
            renderers.depth = [](const Model& m, const Camera& c) { return surface_depth_image(m, c); };
            renderers.mask = gl.mask_renderer();
            PartSelectOptions o;
            o.depth_threshold = select_depth;
            const PartSelection sel = select_layer_part(p.project, *p.field, *p.model, req, renderers, o);
            mask = sel.mask;
            range = sel.depth_range;
          }
          layer = author_turn_layer(r, seen, mask,
                                    range.value_or(Eigen::Vector2d(0, std::numeric_limits<double>::max())),
                                    depth, p.project.layers.size());
        }
        p.project.layers.push_back(std::move(layer));
        p.rebuild();
        return p.project.layers.size() - 1;
      },
      py::arg("view"), py::kw_only(), py::arg("pick") = py::none(), py::arg("region") = py::none(),
      py::arg("pivot") = py::none(), py::arg("axis") = py::none(), py::arg("gain_az") = 1.0,
      py::arg("gain_el") = 1.0, py::arg("limit_az") = py::make_tuple(-180.0, 180.0),
      py::arg("limit_el") = py::make_tuple(-90.0, 90.0), py::arg("falloff") = py::none(),
      py::arg("always_on") = true, py::arg("width") = py::make_tuple(15.0, 15.0), py::arg("name") = "",
      py::arg("size") = py::make_tuple(400, 400), py::arg("fov") = 50.0, py::arg("radius") = py::none(),
      py::arg("target") = py::none(), py::arg("select_depth") = 0.0, py::arg("clip") = py::none(),
      py::arg("time") = 0.0, py::arg("anchor") = py::none(),
      R"doc(Adds a turn layer on top, as `anamorph edit --add-turn-layer` (docs/turn.md): the part under
pick (x, y) of the render at view (degrees; segmented with GrabCut, needs EGL) or in region (a mask
(H, W) of that render) turns rigidly about pivot (x, y, z; default: the point of the part's box nearest
the model's centre) toward the camera, by gain_az / gain_el degrees per degree of camera azimuth /
elevation away from view, within limit_az / limit_el (min, max) degrees; about a fixed axis (x, y, z)
when given. falloff: world distance over which the turn fades out around the part (default: half the
box's largest half extent); always_on=False scales the turn by the layer's basis weight (width). On a
skinned model, clip and time (s) pose the character the part is picked on (as `edit --clip --time`; the
layer is authored there) and anchor names the joint whose frame its view and drive angles are measured in
(default: the root); the pivot and box then ride on the skin (docs/design.md §30). Returns the new layer's
index; layers[i]["turn"] describes it.)doc");
}

// The deformed model: in memory and baked to a file.
void bind_project_outputs(ProjectClass& cls) {
  cls.def(
      "deform",
      [](const PyProject& p, py::handle view, const std::optional<std::string>& clip,
         std::optional<double> time) {
        const OrbitView v = to_view(view);
        return without_gil([&] { return std::make_shared<Model>(deform_at(p, v, clip, time)); });
      },
      py::arg("view"), py::kw_only(), py::arg("clip") = py::none(), py::arg("time") = py::none(),
      R"doc(The model as deformed for view (degrees), in the Y-up frame. A skinned model: with a time, posed
at `time` (s) of `clip` and deformed there (a still model, as `bake --clip --time`); without one, corrected
in bind space with its skeleton kept (as `bake`).)doc");
  cls.def(
      "bake",
      [](const PyProject& p, py::handle view, const std::filesystem::path& path,
         const std::optional<std::string>& clip, std::optional<double> time) {
        const OrbitView v = to_view(view);
        without_gil([&] {
          Model deformed = deform_at(p, v, clip, time);
          from_y_up(deformed, p.project.up);  // back to the file's own frame
          save_model(path, deformed);
          return 0;
        });
      },
      py::arg("view"), py::arg("path"), py::kw_only(), py::arg("clip") = py::none(),
      py::arg("time") = py::none(),
      "Writes the model as deformed for view, in the model file's own frame (its up axis), as `anamorph "
      "bake` (clip and time as for deform).");
  cls.def("__repr__", [](const PyProject& p) {
    return "<anamorph.Project '" + p.path + "' model '" + p.project.model_path + "', " +
           std::to_string(p.project.layers.size()) + " layers>";
  });
}

}  // namespace

void bind_projects(py::module_& m) {
  ProjectClass cls(m, "Project", R"doc(
A project (NAME.anamorph.json): a model and the stack of view-dependent layers authored on it, as the
CLI's `new`, `edit` and `bake` handle them. Layers are indexed from 0 (negative indices count from the
end). Changes are in memory until save(). `model` is the undeformed model in Anamorph's Y-up frame,
`field` the current field (rebuilt after each change to the layers).)doc");
  bind_project_files(cls);
  bind_project_settings(cls);
  bind_layer_stack(cls);
  bind_layer_authoring(cls);
  bind_layer_mirror(cls);
  bind_turn_authoring(cls);
  bind_project_outputs(cls);
}

}  // namespace anamorph::python
