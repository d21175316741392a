// Rigs in Python: anamorph.OrbitCamera (framing), anamorph.Rig built from a mask array with the CLI's
// options, handle scripts given as dicts or arrays, and the rig's map phi with D phi on (N, 2) points.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>

#include "anamorph/core/error.h"
#include "anamorph/model/framing.h"
#include "anamorph/rig/handle_script.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_io.h"
#include "anamorph/rig/rig_warp.h"
#include "convert.h"
#include "handles.h"

namespace anamorph::python {

namespace {

using RigPtr = std::shared_ptr<Rig>;

}  // namespace

// A coverage mask (H, W) of 0..255 (uint8, or bool / floats in [0, 1] scaled to 0..255) as an Image.
Image mask_image(py::handle obj, int* width, int* height) {
  py::array a = py::array::ensure(obj);
  if (!a) throw InputError("mask: expected an array of shape (H, W), got " + describe(obj));
  if (a.ndim() == 3 && (a.shape(2) == 1 || a.shape(2) == 4)) {
    // (H, W, 4) as render() returns it: its alpha is the coverage.
    a = a[py::make_tuple(py::ellipsis(), a.shape(2) - 1)];
  }
  if (a.ndim() != 2)
    throw InputError("mask: expected an array of shape (H, W) (or an (H, W, 4) render), got " +
                     std::to_string(a.ndim()) + " dimensions");
  const char kind = a.dtype().kind();
  Image img(static_cast<int>(a.shape(1)), static_cast<int>(a.shape(0)), 1);
  if (img.width < 1 || img.height < 1) throw InputError("mask: the array is empty");
  if (kind == 'b' || kind == 'f') {
    const auto f = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    for (py::ssize_t i = 0; i < f.size(); ++i) {
      const double v = f.data()[i];
      if (!(v >= 0.0 && v <= 1.0))
        throw InputError("mask: float values must lie in [0, 1] (coverage), got " + std::to_string(v) +
                         " at index " + std::to_string(i));
      img.data[static_cast<size_t>(i)] = static_cast<uint8_t>(v * 255.0 + 0.5);
    }
  } else if (kind == 'u' || kind == 'i') {
    const auto u = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
    for (py::ssize_t i = 0; i < u.size(); ++i) {
      const int64_t v = u.data()[i];
      if (v < 0 || v > 255)
        throw InputError("mask: integer values must lie in 0..255, got " + std::to_string(v) + " at index " +
                         std::to_string(i));
      img.data[static_cast<size_t>(i)] = static_cast<uint8_t>(v);
    }
  } else {
    throw InputError("mask: expected uint8, bool or float coverage, got dtype " +
                     std::string(py::str(a.dtype())));
  }
  *width = img.width;
  *height = img.height;
  return img;
}

namespace {

std::vector<Eigen::Vector2d> points2(py::handle obj, const std::string& what) {
  std::vector<Eigen::Vector2d> out;
  if (obj.is_none()) return out;
  const FloatArray p = float_array(obj, what, {-1, 2}, "(N, 2)");
  for (py::ssize_t i = 0; i < p.shape(0); ++i) out.emplace_back(p.at(i, 0), p.at(i, 1));
  return out;
}

py::dict handle_dict(const RigHandle& h) {
  py::dict d;
  d["at"] = py::make_tuple(h.rest.x(), h.rest.y());
  d["vertex"] = h.vertex;
  d["translate"] = py::make_tuple(h.translation.x(), h.translation.y());
  d["rotate_deg"] = rad_to_deg(h.rotation);
  return d;
}

}  // namespace

OrbitParams orbit_camera(py::handle target, double radius, double fov_deg, py::handle size) {
  OrbitParams p;
  const FloatArray t = float_array(target, "target", {3}, "(3,)");
  p.target = Eigen::Vector3d(t.at(0), t.at(1), t.at(2));
  p.radius = radius;
  p.fov_y = deg_to_rad(fov_deg);
  std::tie(p.width, p.height) = to_size(size);
  make_orbit_camera({}, p);  // validates (InputError for a bad radius or field of view)
  return p;
}

namespace {

using RigClass = py::class_<Rig, RigPtr>;

// OrbitCamera and the orbit view helper.
void bind_orbit_camera(py::module_& m) {
  py::class_<OrbitParams>(m, "OrbitCamera", R"doc(
An orbit camera around a target: eye = target + radius * (cos polar sin az, sin polar, cos polar cos az);
OpenCV camera axes (x right, y down, z forward), square pixels, principal point at the image centre.)doc")
      .def(py::init(&orbit_camera), py::arg("target") = py::make_tuple(0.0, 0.0, 0.0),
           py::arg("radius") = 3.0, py::arg("fov") = 50.0, py::arg("size") = py::make_tuple(400, 400),
           "target (3,) world units, radius world units, fov the vertical field of view in degrees, size "
           "(width, height) px.")
      .def_property_readonly(
          "target", [](const OrbitParams& p) { return py::array_t<double>(3, p.target.data()); },
          "(3,) the point the camera orbits and looks at, world units.")
      .def_property_readonly(
          "radius", [](const OrbitParams& p) { return p.radius; }, "Distance eye-target, world units.")
      .def_property_readonly(
          "fov", [](const OrbitParams& p) { return rad_to_deg(p.fov_y); }, "Degrees.")
      .def_property_readonly(
          "size", [](const OrbitParams& p) { return py::make_tuple(p.width, p.height); },
          "(width, height) of the image, px.")
      .def(
          "project",
          [](const OrbitParams& p, py::handle points, py::handle view) {
            const Camera cam = make_orbit_camera(to_view(view), p);
            const FloatArray pts = float_array(points, "points", {-1, 3}, "(N, 3)");
            py::array_t<double> out({pts.shape(0), py::ssize_t{2}});
            for (py::ssize_t i = 0; i < pts.shape(0); ++i) {
              const Eigen::Vector2d uv =
                  cam.project(Eigen::Vector3d(pts.at(i, 0), pts.at(i, 1), pts.at(i, 2)));
              out.mutable_at(i, 0) = uv.x();
              out.mutable_at(i, 1) = uv.y();
            }
            return out;
          },
          py::arg("points"), py::arg("view"),
          "Pixel positions (N, 2) of world points (N, 3) seen from view (azimuth, polar) in degrees: where "
          "to "
          "put handles.")
      .def("__repr__", [](const OrbitParams& p) {
        return "<anamorph.OrbitCamera radius " + std::to_string(p.radius) + ", fov " +
               std::to_string(rad_to_deg(p.fov_y)) + " deg, " + std::to_string(p.width) + "x" +
               std::to_string(p.height) + ">";
      });

  m.def(
      "frame",
      [](const std::shared_ptr<Model>& model, py::handle size, double fov, std::optional<double> radius) {
        if (!model) throw InputError("frame: model is None");
        const auto [w, h] = to_size(size);
        return frame_model(*model, {.radius = radius, .fov_deg = fov, .width = w, .height = h});
      },
      py::arg("model"), py::arg("size") = py::make_tuple(800, 800), py::arg("fov") = 50.0,
      py::arg("radius") = py::none(),
      "The orbit camera the CLI frames a model with: its bounding-box centre from `radius`, by default from "
      "1.05x the distance at which the bounding sphere fits the field of view (degrees).");
}

// Making a rig from a mask, reading and writing rig files.
void bind_rig_files(RigClass& cls) {
  cls.def_static(
      "build",
      [](py::handle mask, py::handle view, const OrbitParams& camera, py::handle handles, double min_angle,
         double max_area, int threshold, int dilation) {
        int w = 0, h = 0;
        const Image img = mask_image(mask, &w, &h);
        OrbitParams cam = camera;
        if (cam.width != w || cam.height != h)
          throw InputError("mask: its size " + std::to_string(w) + "x" + std::to_string(h) +
                           " differs from the camera's " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height));
        const OrbitView v = to_view(view);
        const std::vector<Eigen::Vector2d> points = points2(handles, "handles");
        RigOptions opt;
        opt.mesh.min_angle_deg = min_angle;
        opt.mesh.max_area_px2 = max_area;
        opt.silhouette.threshold = threshold;
        opt.silhouette.dilation_px = dilation;
        return without_gil([&] { return std::make_shared<Rig>(build_rig(img, v, cam, points, opt)); });
      },
      py::arg("mask"), py::arg("view"), py::arg("camera"), py::arg("handles") = py::none(),
      py::arg("min_angle") = 32.5, py::arg("max_area") = 20.0, py::arg("threshold") = 32,
      py::arg("dilation") = 3,
      R"doc(A rig from a coverage mask (H, W) (uint8 0..255, bool, or floats in [0, 1]; an (H, W, 4)
render's alpha is used) seen from view (degrees) through camera (an OrbitCamera of size (W, H)), as
`anamorph rig`: threshold (0..254) and dilation (px) make the silhouette, min_angle (degrees, at most
34) and max_area (px^2) bound its triangles; handles (N, 2) px are inserted as vertices (at rest).)doc");
  cls.def_static(
      "load",
      [](const std::filesystem::path& path) {
        return without_gil([&] { return std::make_shared<Rig>(load_rig(path)); });
      },
      py::arg("path"), "Reads a rig file (RIG.json). Raises IoError / FormatError.");
  cls.def(
      "save",
      [](const Rig& r, const std::filesystem::path& path, const std::string& model) {
        without_gil([&] {
          save_rig(path, r, model);
          return 0;
        });
      },
      py::arg("path"), py::arg("model") = "",
      "Writes the rig file atomically (model: the model it records, optional).");
}

// Pinning and posing handles; evaluating phi.
void bind_rig_posing(RigClass& cls) {
  cls.def(
      "apply_handles",
      [](Rig& r, py::handle script) {
        const HandleScript s = handle_script(script, r.camera.width, r.camera.height);
        const ScriptResult res = without_gil([&] { return apply_handle_script(r, s); });
        py::dict d;
        d["updated"] = res.updated;
        d["added"] = res.added;
        return d;
      },
      py::arg("handles"),
      R"doc(Applies a handle script (the semantics of `anamorph warp --handles`): a list of dicts
{"at": (x, y), "translate": (dx, dy), "rotate_deg": a} (or {"handles": [...]}), or an array (N, 2)
of points to pin, (N, 4) of x, y, dx, dy or (N, 5) with rotate_deg; bones {"bone": ((x0, y0), (x1,
y1)), "parent": i, "rotate_deg": a, "translate": (dx, dy)}, cages {"cage": [(x, y), ...], "moves":
[(dx, dy), ...]} and cuts {"cut": [(x, y), ...]} mix in the same list (docs/handles.md). An entry
matching a handle (within 0.5 px) updates it, the others are added (mesh rebuilt, weights re-solved).
Returns {"updated": [...], "added": [...]} (handle indices).)doc");
  cls.def(
      "warp",
      [](const Rig& r, py::handle points, bool jacobians) -> py::object {
        float_array(points, "points", {-1, 2}, "(N, 2)");  // checks shape, dtype, finiteness
        // In double, as the rig's map is: float would round px positions to ~1e-5.
        const auto p =
            py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(py::array::ensure(points));
        const py::ssize_t n = p.shape(0);
        const std::vector<double> q(p.data(), p.data() + 2 * n);
        py::array_t<double> out({n, py::ssize_t{2}});
        py::array_t<double> jac = jacobians ? py::array_t<double>({n, py::ssize_t{2}, py::ssize_t{2}})
                                            : py::array_t<double>(std::vector<py::ssize_t>{0});
        double* o = out.mutable_data();
        double* j = jacobians ? jac.mutable_data() : nullptr;
        without_gil([&] {
          const RigWarp warp(r);
          warp.map_batch(q.data(), static_cast<size_t>(n), o, j);
          return 0;
        });
        if (jacobians) return py::make_tuple(out, jac);
        return out;
      },
      py::arg("points"), py::arg("jacobians") = true,
      "phi at image points (N, 2) px: (mapped (N, 2), D phi (N, 2, 2)) as float64, or the points alone. "
      "phi is piecewise affine on the mesh and continued continuously outside it.");
}

// The rig's mesh, handles and weights as arrays.
void bind_rig_arrays(RigClass& cls) {
  cls.def_property_readonly(
      "view", [](const Rig& r) { return from_view(r.view); }, "(azimuth, polar), degrees.");
  cls.def_property_readonly(
      "camera", [](const Rig& r) { return r.camera; }, "The rig's OrbitCamera.");
  cls.def_property_readonly(
      "vertices", [](const Rig& r) { return r.mesh.vertices; }, "(V, 2) rest positions, px (a copy).");
  cls.def_property_readonly(
      "triangles", [](const Rig& r) { return r.mesh.triangles; }, "(F, 3) vertex indices (a copy).");
  cls.def_property_readonly(
      "weights", [](const Rig& r) { return r.weights; }, "(V, H) weights, rows summing to 1 (a copy).");
  cls.def_property_readonly(
      "deformed_vertices", [](const Rig& r) { return deformed_vertices(r); },
      "(V, 2) skinned vertex positions, px.");
  cls.def_property_readonly(
      "folded_triangles", [](const Rig& r) { return folded_triangles(r); },
      "Indices of triangles that fold over under the current pose (det <= 0).");
  cls.def_property_readonly(
      "handles",
      [](const Rig& r) {
        py::list l;
        for (const RigHandle& h : r.handles) l.append(handle_dict(h));
        return l;
      },
      "The handles as dicts {\"at\", \"vertex\", \"translate\", \"rotate_deg\"} (px, degrees).");
  auto points = [](const std::vector<Eigen::Vector2d>& pts) {
    py::list l;
    for (const Eigen::Vector2d& p : pts) l.append(py::make_tuple(p.x(), p.y()));
    return l;
  };
  cls.def_property_readonly(
      "bones",
      [](const Rig& r) {
        py::list l;
        for (const RigBone& b : r.bones) {
          py::dict d;
          d["bone"] =
              py::make_tuple(py::make_tuple(b.from.x(), b.from.y()), py::make_tuple(b.to.x(), b.to.y()));
          d["handle"] = b.handle;
          d["parent"] = b.parent < 0 ? py::object(py::none()) : py::object(py::int_(b.parent));
          l.append(d);
        }
        return l;
      },
      "The bones as dicts {\"bone\": ((x0, y0), (x1, y1)), \"handle\", \"parent\"} (px; parent: an index "
      "into bones or None); the bone's transform is handles[handle]'s, about its first point.");
  cls.def_property_readonly(
      "cages",
      [points](const Rig& r) {
        py::list l;
        for (const RigCage& c : r.cages) {
          py::dict d;
          d["cage"] = points(c.corners);
          d["handles"] = c.handles;
          l.append(d);
        }
        return l;
      },
      "The cages as dicts {\"cage\": [(x, y), ...], \"handles\": [...]} (px; one handle per corner).");
  cls.def_property_readonly(
      "cuts",
      [points](const Rig& r) {
        py::list l;
        for (const RigCut& c : r.cuts) l.append(points(c.points));
        return l;
      },
      "The cuts, each a list of (x, y) points (px).");
  cls.def("__repr__", [](const Rig& r) {
    return "<anamorph.Rig " + std::to_string(r.mesh.vertices.rows()) + " vertices, " +
           std::to_string(r.mesh.triangles.rows()) + " triangles, " + std::to_string(r.handles.size()) +
           " handles>";
  });
}

}  // namespace

void bind_rigs(py::module_& m) {
  bind_orbit_camera(m);
  RigClass cls(m, "Rig", R"doc(
A 2D rig of one view: the quality triangle mesh of a silhouette (px, x right, y down), its handles with
their transforms and the bounded biharmonic weights; phi maps the rest mesh onto the skinned one.)doc");
  bind_rig_files(cls);
  bind_rig_posing(cls);
  bind_rig_arrays(cls);
}

}  // namespace anamorph::python
