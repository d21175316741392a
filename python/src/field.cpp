// The view-dependent deformation field in Python: anamorph.Field.evaluate on (N, 3) arrays with
// (N, 3, 3) Jacobians, per-layer weights, and deforming whole models.
#include <pybind11/stl.h>

#include <cstring>

#include "anamorph/core/error.h"
#include "anamorph/project/pipeline.h"
#include "convert.h"

namespace anamorph::python {

namespace {
// The field view of a call: the orbit view, and the camera's eye (world, (3,)) when given, so that each
// layer's weight follows the camera's direction about that layer's own target (field_view.h).
FieldView field_view(py::handle view, py::handle eye) {
  const OrbitView v = to_view(view);
  if (eye.is_none()) return FieldView(v);
  return FieldView(v, to_point(eye, "eye"));
}
}  // namespace

void bind_field(py::module_& m) {
  py::class_<DeformationField, std::shared_ptr<DeformationField>>(m, "Field", R"doc(
The view-dependent deformation field f_v of a project's layers (Project.field). A Field is a snapshot:
changing the project's layers gives the project a new Field, and one held before stays as it was.
Views are (azimuth, polar) in degrees, polar the elevation in [-90, 90] (as the CLI's --view).)doc")
      .def(py::init<>(), "An empty field (the identity everywhere).")
      .def_property_readonly("layer_count", &DeformationField::layer_count,
                             "Number of layers (disabled ones included; they act with weight 0).")
      .def_property_readonly(
          "blend",
          [](const DeformationField& f) {
            return f.options().mode == BlendMode::kVdg ? "vdg" : "composition";
          },
          "\"composition\" (the paper) or \"vdg\" (Rademacher 1999).")
      .def(
          "evaluate",
          [](const DeformationField& f, py::handle points, py::handle view, bool jacobians, py::handle out,
             py::handle eye) -> py::object {
            const FieldView v = field_view(view, eye);
            // No finiteness pass here: the field reports the first non-finite point itself ("point i
            // is not finite"), as for the CLI.
            const FloatArray p = float_array(points, "points", {-1, 3}, "(N, 3)", false);
            const py::ssize_t n = p.shape(0);
            py::array_t<float> pos, jac;
            if (out.is_none()) {
              pos = py::array_t<float>({n, py::ssize_t{3}});
              if (jacobians) jac = py::array_t<float>({n, py::ssize_t{3}, py::ssize_t{3}});
            } else {
              // Preallocated outputs (reused across calls: no allocation, no page faults).
              auto take = [&](py::handle a, const char* what, std::vector<py::ssize_t> shape,
                              const char* text) {
                py::array arr = py::array::ensure(a);
                if (!arr || arr.dtype().kind() != 'f' || arr.dtype().itemsize() != 4 ||
                    !(arr.flags() & py::array::c_style) || !arr.writeable())
                  throw InputError(std::string(what) +
                                   ": expected a writable C-contiguous float32 array of shape " + text);
                bool ok = arr.ndim() == static_cast<py::ssize_t>(shape.size());
                for (size_t d = 0; ok && d < shape.size(); ++d)
                  ok = arr.shape(static_cast<py::ssize_t>(d)) == shape[d];
                if (!ok)
                  throw InputError(std::string(what) +
                                   ": expected a writable C-contiguous float32 array of shape " + text);
                return py::array_t<float>(arr);
              };
              if (jacobians) {
                if (!py::isinstance<py::tuple>(out) || py::len(out) != 2)
                  throw InputError(
                      "out: expected a tuple (positions (N, 3), jacobians (N, 3, 3)) with jacobians=True");
                pos = take(out[py::int_(0)], "out[0]", {n, 3}, "(N, 3)");
                jac = take(out[py::int_(1)], "out[1]", {n, 3, 3}, "(N, 3, 3)");
              } else {
                pos = take(out, "out", {n, 3}, "(N, 3)");
              }
            }
            const float* in = p.data();
            float* o = pos.mutable_data();
            float* j = jacobians ? jac.mutable_data() : nullptr;
            without_gil([&] {
              f.evaluate(in, static_cast<size_t>(n), v, o, j);
              return 0;
            });
            if (jacobians) return py::make_tuple(pos, jac);
            return pos;
          },
          py::arg("points"), py::arg("view"), py::arg("jacobians") = true, py::arg("out") = py::none(),
          py::kw_only(), py::arg("eye") = py::none(),
          R"doc(f_v at points (N, 3) (world units, float32 or float64; float32 C-contiguous arrays are read
in place) seen from view (azimuth, polar) in degrees. eye: the camera centre (3,), world units, when
known (a camera that does not orbit a layer's target): each layer then weighs itself by the camera's
direction about its own target, as the renderer does (`render -p --target`). Returns (positions (N, 3), jacobians (N, 3, 3))
as float32, or positions alone with jacobians=False; J[i] = d f_v(p_i) / d p_i. Raises InputError for
a non-finite point ("point i is not finite"). Runs in parallel without the GIL. out: preallocated
float32 C-contiguous outputs to write into and return, (positions, jacobians) or positions alone.)doc")
      .def(
          "evaluate_point",
          [](const DeformationField& f, py::handle point, py::handle view) {
            const FloatArray p = float_array(point, "point", {3}, "(3,)");
            const OrbitView v = to_view(view);
            Eigen::Matrix3d J;
            const Eigen::Vector3d q = f.evaluate_point(Eigen::Vector3d(p.at(0), p.at(1), p.at(2)), v, &J);
            py::array_t<double> pos(3), jac({py::ssize_t{3}, py::ssize_t{3}});
            for (int r = 0; r < 3; ++r) {
              pos.mutable_at(r) = q[r];
              for (int c = 0; c < 3; ++c) jac.mutable_at(r, c) = J(r, c);
            }
            return py::make_tuple(pos, jac);
          },
          py::arg("point"), py::arg("view"),
          "The double-precision reference for one point (3,): (position (3,), jacobian (3, 3)) as float64.")
      .def(
          "weights",
          [](const DeformationField& f, py::handle view, py::handle eye) {
            const std::vector<double> w = f.weights(field_view(view, eye));
            return py::array_t<double>(static_cast<py::ssize_t>(w.size()), w.data());
          },
          py::arg("view"), py::kw_only(), py::arg("eye") = py::none(),
          "Per-layer blend weights at view (layer_count,): B_k(v) in composition mode (0 for disabled "
          "layers), the barycentric weight of the layer's key view in VDG mode.")
      .def(
          "active_layers",
          [](const DeformationField& f, py::handle view, py::handle eye) {
            return f.active_layers(field_view(view, eye));
          },
          py::arg("view"), py::kw_only(), py::arg("eye") = py::none(),
          "Indices of the layers that act at view (enabled, weight above the cutoff).")
      .def(
          "is_identity",
          [](const DeformationField& f, py::handle view, py::handle eye) {
            return f.is_identity(field_view(view, eye));
          },
          py::arg("view"), py::kw_only(), py::arg("eye") = py::none(),
          "Whether no layer acts at view (the model is exactly undeformed there).")
      .def(
          "deform",
          [](const DeformationField& f, const std::shared_ptr<Model>& model, py::handle view,
             py::handle eye) {
            if (!model) throw InputError("deform: model is None");
            const FieldView v = field_view(view, eye);
            return without_gil([&] { return std::make_shared<Model>(deform_model(f, v, *model)); });
          },
          py::arg("model"), py::arg("view"), py::kw_only(), py::arg("eye") = py::none(),
          R"doc(The model as the field deforms it seen from view: splats' centres, covariances (J Sigma J^T
as scales and rotations) and SH rotated; meshes' vertices and normals (what `anamorph bake` writes).
A new Model; the input is unchanged. eye: the camera centre (3,), as for evaluate.)doc")
      .def("__repr__", [](const DeformationField& f) {
        return "<anamorph.Field " + std::to_string(f.layer_count()) + " layers, " +
               (f.options().mode == BlendMode::kVdg ? "vdg" : "composition") + ">";
      });
}

}  // namespace anamorph::python
