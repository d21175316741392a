// Models in Python: anamorph.SplatCloud (its arrays as NumPy views without copies), anamorph.Mesh,
// anamorph.Model, and load / save for every format the library reads and writes.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstring>

#include "anamorph/core/error.h"
#include "anamorph/io/builtin_models.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/model/up_axis.h"
#include "convert.h"

namespace anamorph::python {

namespace {

using SplatPtr = std::shared_ptr<SplatCloud>;
using MeshPtr = std::shared_ptr<TriMesh>;
using ModelPtr = std::shared_ptr<Model>;

// The NumPy dtype name of a PLY property type, or "" for none.
std::string numpy_type_of(const std::string& ply) {
  static const std::pair<const char*, const char*> kTypes[] = {
      {"char", "int8"},     {"int8", "int8"},       {"uchar", "uint8"},    {"uint8", "uint8"},
      {"short", "int16"},   {"int16", "int16"},     {"ushort", "uint16"},  {"uint16", "uint16"},
      {"int", "int32"},     {"int32", "int32"},     {"uint", "uint32"},    {"uint32", "uint32"},
      {"float", "float32"}, {"float32", "float32"}, {"double", "float64"}, {"float64", "float64"}};
  for (const auto& [p, n] : kTypes)
    if (ply == p) return n;
  return "";
}

// SplatCloud.extras: name → a copy of its values as a 1-D array of the property's own type.
py::dict extras_of(const SplatCloud& c) {
  py::dict out;
  for (const ExtraProperty& e : c.extras) {
    const std::string t = numpy_type_of(e.type);
    if (t.empty()) throw InputError("extra property '" + e.name + "' has unknown PLY type '" + e.type + "'");
    const py::dtype dt(t);
    const auto n = static_cast<py::ssize_t>(c.size());
    py::array a(dt, std::vector<py::ssize_t>{n});
    if (static_cast<size_t>(n * dt.itemsize()) != e.bytes.size())
      throw InputError("extra property '" + e.name + "' holds " + std::to_string(e.bytes.size()) +
                       " bytes, not one " + e.type + " per splat");
    if (!e.bytes.empty()) std::memcpy(a.mutable_data(), e.bytes.data(), e.bytes.size());
    out[py::str(e.name)] = a;
  }
  return out;
}

// Sets SplatCloud.extras from a mapping name → 1-D array of N values (its dtype gives the PLY type:
// int8/uint8/int16/uint16/int32/uint32/float32/float64; bool as uint8), in the mapping's order.
void set_extras(SplatCloud& c, const py::handle& mapping) {
  if (!py::isinstance<py::dict>(mapping))
    throw InputError("extras: expected a dict of arrays, got " + describe(mapping));
  const py::module_ np = py::module_::import("numpy");
  static const std::pair<const char*, const char*> kPly[] = {
      {"int8", "char"},   {"uint8", "uchar"},   {"int16", "short"},    {"uint16", "ushort"}, {"int32", "int"},
      {"uint32", "uint"}, {"float32", "float"}, {"float64", "double"}, {"bool", "uchar"}};
  std::vector<ExtraProperty> out;
  for (const auto& [key, value] : py::reinterpret_borrow<py::dict>(mapping)) {
    const std::string name = py::str(key);
    if (name.empty() || name.find_first_of(" \t\r\n") != std::string::npos)
      throw InputError("extras: property name '" + name + "' is empty or has spaces");
    py::array a = np.attr("asarray")(value);
    const std::string dt = py::str(a.dtype().attr("name"));
    const char* ply = nullptr;
    for (const auto& [n, p] : kPly)
      if (dt == n) ply = p;
    if (!ply)
      throw InputError("extras['" + name + "']: dtype " + dt +
                       " has no PLY type (use int8/uint8/int16/uint16/int32/uint32/float32/float64)");
    if (a.ndim() != 1 || static_cast<size_t>(a.shape(0)) != c.size())
      throw InputError("extras['" + name + "']: expected shape (" + std::to_string(c.size()) + ",), got " +
                       std::string(py::str(a.attr("shape"))));
    // Native byte order, contiguous.
    a = np.attr("ascontiguousarray")(a, a.dtype().attr("newbyteorder")("="));
    ExtraProperty e{name, ply, std::vector<uint8_t>(static_cast<size_t>(a.nbytes()))};
    if (!e.bytes.empty()) std::memcpy(e.bytes.data(), a.data(), e.bytes.size());
    out.push_back(std::move(e));
  }
  c.extras = std::move(out);
}

// Copies `value` into a cloud's array (the same row count), as the property setters do.
template <typename M>
void assign_rows(M& dst, py::handle value, const std::string& what, size_t n) {
  const py::ssize_t cols = dst.cols();
  FloatArray a = cols == 1 && M::ColsAtCompileTime == 1
                     ? float_array(value, what, {static_cast<py::ssize_t>(n)}, "(" + std::to_string(n) + ",)")
                     : float_array(value, what, {static_cast<py::ssize_t>(n), cols},
                                   "(" + std::to_string(n) + ", " + std::to_string(cols) + ")");
  if (a.size() > 0) std::memcpy(dst.data(), a.data(), sizeof(float) * static_cast<size_t>(a.size()));
}

// sh_rest as (N, K, 3) for K = (d+1)² − 1 (the library's coefficient-major columns, gsplat's shN), or
// flat (N, 3K); returns the degree.
int sh_rest_degree(const py::array& a, size_t n) {
  if (a.ndim() != 2 && a.ndim() != 3)
    throw InputError("sh_rest: expected an array of shape (N, K, 3) or (N, 3K) with K = (d+1)^2 - 1, got " +
                     std::to_string(a.ndim()) + " dimensions");
  const py::ssize_t coeffs = a.ndim() == 3 ? a.shape(1) * a.shape(2) : a.shape(1);
  if (a.shape(0) != static_cast<py::ssize_t>(n) || (a.ndim() == 3 && a.shape(2) != 3))
    throw InputError("sh_rest: expected an array of shape (" + std::to_string(n) +
                     ", K, 3), got first/last sizes " + std::to_string(a.shape(0)) + "/" +
                     std::to_string(a.shape(a.ndim() - 1)));
  for (int d = 0; d <= 3; ++d)
    if (coeffs == 3 * (sh_coeff_count(d) - 1)) return d;
  throw InputError("sh_rest: " + std::to_string(coeffs / 3) +
                   " coefficients per channel is no SH degree (0, 3, 8 or 15 for degrees 0 to 3)");
}

SplatPtr cloud_from_arrays(py::handle positions, py::handle log_scales, py::handle rotations,
                           py::handle opacity_logits, py::handle sh_dc, py::handle sh_rest,
                           py::handle normals) {
  const FloatArray p = float_array(positions, "positions", {-1, 3}, "(N, 3)");
  const size_t n = static_cast<size_t>(p.shape(0));
  int degree = 0;
  py::array rest;
  if (!sh_rest.is_none()) {
    rest = py::array::ensure(sh_rest);
    if (!rest) throw InputError("sh_rest: expected an array, got " + describe(sh_rest));
    degree = sh_rest_degree(rest, n);
  }
  auto c = std::make_shared<SplatCloud>();
  c->resize(n, degree, !normals.is_none());
  if (n > 0) std::memcpy(c->positions.data(), p.data(), sizeof(float) * 3 * n);
  assign_rows(c->log_scales, log_scales, "log_scales", n);
  assign_rows(c->rotations, rotations, "rotations", n);
  {
    // opacity_logits: (N,) or (N, 1)
    py::array o = py::array::ensure(opacity_logits);
    if (o && o.ndim() == 2 && o.shape(1) == 1) o = o.attr("reshape")(-1);
    assign_rows(c->opacity_logits, o ? py::handle(o) : opacity_logits, "opacity_logits", n);
  }
  {
    // sh_dc: (N, 3) or gsplat's (N, 1, 3)
    py::array d = py::array::ensure(sh_dc);
    if (d && d.ndim() == 3 && d.shape(1) == 1 && d.shape(2) == 3) d = d.attr("reshape")(-1, 3);
    assign_rows(c->sh_dc, d ? py::handle(d) : sh_dc, "sh_dc", n);
  }
  if (degree > 0) {
    const py::ssize_t cols = c->sh_rest.cols();
    const FloatArray r = float_array(rest.attr("reshape")(static_cast<py::ssize_t>(n), cols), "sh_rest",
                                     {static_cast<py::ssize_t>(n), cols}, "(N, 3K)");
    if (n > 0) std::memcpy(c->sh_rest.data(), r.data(), sizeof(float) * n * static_cast<size_t>(cols));
  }
  if (!normals.is_none()) assign_rows(c->normals, normals, "normals", n);
  return c;
}

MeshPtr mesh_from_arrays(py::handle vertices, py::handle faces, py::handle normals, py::handle uvs,
                         py::handle colors, const std::string& name) {
  auto m = std::make_shared<TriMesh>();
  m->name = name;
  const FloatArray v = float_array(vertices, "vertices", {-1, 3}, "(V, 3)");
  const py::ssize_t nv = v.shape(0);
  m->vertices.resize(nv, 3);
  if (nv > 0) std::memcpy(m->vertices.data(), v.data(), sizeof(float) * 3 * static_cast<size_t>(nv));
  const IntArray f = int_array(faces, "faces", {-1, 3}, "(F, 3)");
  m->faces.resize(f.shape(0), 3);
  for (py::ssize_t i = 0; i < f.size(); ++i) {
    const int idx = f.data()[i];
    if (idx < 0 || idx >= nv)
      throw InputError("faces: face " + std::to_string(i / 3) + " has vertex index " + std::to_string(idx) +
                       " outside [0, " + std::to_string(nv) + ")");
    m->faces.data()[i] = idx;
  }
  auto rows = [&](auto& dst, py::handle value, const char* what, py::ssize_t cols) {
    if (value.is_none()) return;
    const std::string text = "(" + std::to_string(nv) + ", " + std::to_string(cols) + ")";
    const FloatArray a = float_array(value, what, {nv, cols}, text);
    dst.resize(nv, cols);
    if (nv > 0) std::memcpy(dst.data(), a.data(), sizeof(float) * static_cast<size_t>(nv * cols));
  };
  rows(m->normals, normals, "normals", 3);
  rows(m->uvs, uvs, "uvs", 2);
  rows(m->colors, colors, "colors", 4);
  return m;
}

template <typename M>
py::array view_of(M& matrix, py::handle owner, bool flat = false) {
  return float_view(matrix.data(), matrix.rows(), flat ? 0 : matrix.cols(), owner);
}

}  // namespace

namespace {

// SplatCloud: the splat arrays as views of the cloud's memory.
void bind_splat_cloud(py::module_& m) {
  py::class_<SplatCloud, SplatPtr> cloud(m, "SplatCloud", R"doc(
Gaussian splats as a structure of arrays, in the activations of the reference 3DGS code (what its PLY
files and gsplat/nerfstudio store): means, log scales, unnormalised quaternions (w, x, y, z), logit
opacities, SH coefficients. The array properties are NumPy VIEWS of the cloud's own float32 memory
(no copy: writing into them edits the cloud; they keep it alive); assigning an array of the same shape
copies it in.

From a gsplat/nerfstudio dump: SplatCloud(means, scales, quats, opacities, sh0, shN) with their
tensors' .numpy() (sh0 (N, 1, 3) or (N, 3), shN (N, K, 3)).)doc");
  cloud
      .def(py::init(&cloud_from_arrays), py::arg("positions"), py::arg("log_scales"), py::arg("rotations"),
           py::arg("opacity_logits"), py::arg("sh_dc"), py::arg("sh_rest") = py::none(),
           py::arg("normals") = py::none(),
           R"doc(A cloud from arrays (copied once into the cloud's float32 layout).

positions (N, 3) world units; log_scales (N, 3) per-axis log sigma; rotations (N, 4) quaternions
(w, x, y, z), any length; opacity_logits (N,) or (N, 1); sh_dc (N, 3) or (N, 1, 3); sh_rest None
(degree 0) or (N, K, 3) with K = 3, 8 or 15 (degrees 1 to 3), coefficient-major as gsplat's shN
(or flattened (N, 3K)); normals None or (N, 3). Floats or integers of any width (converted to float32);
every value must be finite (InputError naming the array and row otherwise).)doc")
      .def("__len__", &SplatCloud::size)
      .def_property_readonly(
          "sh_degree", [](const SplatCloud& c) { return c.sh_degree; }, "SH degree, 0 to 3.")
      .def_property(
          "positions", [](SplatPtr& c) { return view_of(c->positions, py::cast(c)); },
          [](SplatCloud& c, py::handle v) { assign_rows(c.positions, v, "positions", c.size()); },
          "(N, 3) float32 view: splat centres, world units.")
      .def_property(
          "log_scales", [](SplatPtr& c) { return view_of(c->log_scales, py::cast(c)); },
          [](SplatCloud& c, py::handle v) { assign_rows(c.log_scales, v, "log_scales", c.size()); },
          "(N, 3) float32 view: per-axis log sigma.")
      .def_property(
          "rotations", [](SplatPtr& c) { return view_of(c->rotations, py::cast(c)); },
          [](SplatCloud& c, py::handle v) { assign_rows(c.rotations, v, "rotations", c.size()); },
          "(N, 4) float32 view: quaternions (w, x, y, z) as stored (not necessarily unit length).")
      .def_property(
          "opacity_logits", [](SplatPtr& c) { return view_of(c->opacity_logits, py::cast(c), true); },
          [](SplatCloud& c, py::handle v) { assign_rows(c.opacity_logits, v, "opacity_logits", c.size()); },
          "(N,) float32 view: logit(opacity).")
      .def_property(
          "sh_dc", [](SplatPtr& c) { return view_of(c->sh_dc, py::cast(c)); },
          [](SplatCloud& c, py::handle v) { assign_rows(c.sh_dc, v, "sh_dc", c.size()); },
          "(N, 3) float32 view: degree-0 SH coefficient per channel (f_dc_0..2).")
      .def_property_readonly(
          "sh_rest",
          [](SplatPtr& c) {
            const py::ssize_t k = sh_coeff_count(c->sh_degree) - 1;
            // Degree 0 has no coefficients: sh_rest has no columns, and float_view would give (N,).
            if (k == 0)
              return py::array(
                  py::array_t<float>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(c->size()), 0, 3}));
            py::array flat = view_of(c->sh_rest, py::cast(c));
            return py::array(flat.attr("reshape")(static_cast<py::ssize_t>(c->size()), k, 3));
          },
          "(N, K, 3) float32 view, K = (d+1)^2 - 1: higher-order SH, coefficient-major (gsplat's shN); "
          "write into it to change them.")
      .def_property_readonly(
          "normals",
          [](SplatPtr& c) -> py::object {
            if (c->normals.rows() == 0) return py::none();
            return view_of(c->normals, py::cast(c));
          },
          "(N, 3) float32 view of the normals, or None when the cloud has none.")
      .def_property_readonly(
          "scales",
          [](const SplatCloud& c) {
            py::array_t<float> out({static_cast<py::ssize_t>(c.size()), py::ssize_t{3}});
            auto o = out.mutable_unchecked<2>();
            for (size_t i = 0; i < c.size(); ++i)
              for (int k = 0; k < 3; ++k) o(i, k) = std::exp(c.log_scales(static_cast<Eigen::Index>(i), k));
            return out;
          },
          "(N, 3) float32 copy: exp(log_scales), sigma per axis, world units.")
      .def_property_readonly(
          "opacities",
          [](const SplatCloud& c) {
            py::array_t<float> out(static_cast<py::ssize_t>(c.size()));
            for (size_t i = 0; i < c.size(); ++i) out.mutable_at(i) = c.opacity(i);
            return out;
          },
          "(N,) float32 copy: sigmoid(opacity_logits).")
      .def_property("extras", &extras_of, &set_extras,
                    "dict name -> (N,) array (a copy): the splats' extra PLY properties (a trainer's labels, "
                    "features, masks), their dtypes the PLY types. Assign a dict to replace them (dtypes "
                    "int8/uint8/int16/uint16/int32/uint32/float32/float64); save writes them to .ply.")
      .def_property(
          "ply_comments", [](const SplatCloud& c) { return c.ply_comments; },
          [](SplatCloud& c, const std::vector<std::string>& lines) {
            for (const std::string& l : lines)
              if ((l.rfind("comment", 0) != 0 && l.rfind("obj_info", 0) != 0) ||
                  l.find_first_of("\r\n") != std::string::npos)
                throw InputError("ply_comments: '" + l.substr(0, 40) +
                                 "' is not one 'comment ...' or 'obj_info ...' line");
            c.ply_comments = lines;
          },
          "list of str: the PLY header's comment / obj_info lines, kept and written back to .ply.")
      .def_property_readonly(
          "ply_elements",
          [](const SplatCloud& c) {
            py::list out;
            for (const ExtraElement& e : c.extra_elements) out.append(py::make_tuple(e.name, e.count));
            return out;
          },
          "list of (name, rows): the PLY's other elements (cameras, metadata), kept byte for byte and "
          "written back to .ply.")
      .def(
          "copy", [](const SplatCloud& c) { return std::make_shared<SplatCloud>(c); }, "A deep copy.")
      .def("__repr__", [](const SplatCloud& c) {
        return "<anamorph.SplatCloud " + std::to_string(c.size()) + " splats, SH degree " +
               std::to_string(c.sh_degree) + ">";
      });
}

// Mesh: vertex and face arrays.
void bind_mesh(py::module_& m) {
  py::class_<TriMesh, MeshPtr>(m, "Mesh",
                               "A triangle mesh: vertex and face arrays (NumPy views of its memory), "
                               "optional normals, UVs and RGBA colours per vertex.")
      .def(py::init(&mesh_from_arrays), py::arg("vertices"), py::arg("faces"),
           py::arg("normals") = py::none(), py::arg("uvs") = py::none(), py::arg("colors") = py::none(),
           py::arg("name") = "",
           R"doc(A mesh from arrays (copied): vertices (V, 3) world units, faces (F, 3) integer vertex indices
in [0, V) (counter-clockwise), normals (V, 3), uvs (V, 2) (v up, as OBJ), colors (V, 4) RGBA in [0, 1].)doc")
      .def_property_readonly(
          "name", [](const TriMesh& t) { return t.name; }, "The mesh's name (\"\" when unnamed).")
      .def_property_readonly(
          "vertices", [](MeshPtr& t) { return view_of(t->vertices, py::cast(t)); },
          "(V, 3) float32 view: vertex positions, world units.")
      .def_property_readonly(
          "faces",
          [](MeshPtr& t) {
            if (t->faces.rows() == 0) return py::array(py::array_t<int>(std::vector<py::ssize_t>{0, 3}));
            return py::array(py::array_t<int>({static_cast<py::ssize_t>(t->faces.rows()), py::ssize_t{3}},
                                              {py::ssize_t{12}, py::ssize_t{4}}, t->faces.data(),
                                              py::cast(t)));
          },
          "(F, 3) int32 view: triangles, counter-clockwise seen from outside.")
      .def_property_readonly(
          "normals",
          [](MeshPtr& t) -> py::object {
            if (t->normals.rows() == 0) return py::none();
            return view_of(t->normals, py::cast(t));
          },
          "(V, 3) float32 view, or None.")
      .def_property_readonly(
          "uvs",
          [](MeshPtr& t) -> py::object {
            if (t->uvs.rows() == 0) return py::none();
            return view_of(t->uvs, py::cast(t));
          },
          "(V, 2) float32 view, or None.")
      .def_property_readonly(
          "colors",
          [](MeshPtr& t) -> py::object {
            if (t->colors.rows() == 0) return py::none();
            return view_of(t->colors, py::cast(t));
          },
          "(V, 4) float32 view (RGBA in [0, 1]), or None.")
      .def("__repr__", [](const TriMesh& t) {
        return "<anamorph.Mesh '" + t.name + "' " + std::to_string(t.vertices.rows()) + " vertices, " +
               std::to_string(t.faces.rows()) + " triangles>";
      });
}

// Model: splats and meshes together.
void bind_model(py::module_& m) {
  py::class_<Model, ModelPtr>(m, "Model", R"doc(
A model: Gaussian splats, triangle meshes, or both. `splats` and `meshes` are views of the model's own
data (editing their arrays edits the model). Models are in Anamorph's frame: Y up, front +Z.)doc")
      .def(py::init([](std::optional<SplatPtr> splats, std::optional<std::vector<MeshPtr>> meshes) {
             auto model = std::make_shared<Model>();
             if (splats && *splats) model->splats = **splats;
             if (meshes)
               for (const MeshPtr& t : *meshes)
                 if (t) model->meshes.push_back(*t);
             return model;
           }),
           py::arg("splats") = py::none(), py::arg("meshes") = py::none(),
           "A model of a splat cloud and/or a list of meshes (both copied in).")
      .def_property_readonly(
          "splats",
          [](ModelPtr& self) -> py::object {
            if (!self->has_splats()) return py::none();
            return py::cast(SplatPtr(self, &self->splats));  // shares the model's ownership
          },
          "The SplatCloud (a view of the model's), or None when the model has no splats.")
      .def_property_readonly(
          "meshes",
          [](ModelPtr& self) {
            py::list out;
            for (TriMesh& t : self->meshes) out.append(py::cast(MeshPtr(self, &t)));
            return out;
          },
          "The meshes (views of the model's), one per material.")
      .def_property_readonly(
          "source_path", [](const Model& mo) { return mo.source_path; },
          "The file it was loaded from (\"\" for generated models).")
      .def_property_readonly(
          "bounds",
          [](const Model& mo) {
            const Bounds b = mo.bounds();
            if (!b.valid) throw InputError("the model is empty: it has no bounds");
            return py::make_tuple(py::array_t<float>(3, b.min.data()), py::array_t<float>(3, b.max.data()));
          },
          "(min, max) corners of the bounding box over splat centres and mesh vertices, each (3,).")
      .def(
          "copy", [](const Model& mo) { return std::make_shared<Model>(mo); }, "A deep copy.")
      .def("__repr__", [](const Model& mo) {
        return "<anamorph.Model " + std::to_string(mo.splats.size()) + " splats, " +
               std::to_string(mo.meshes.size()) + " meshes" +
               (mo.source_path.empty() ? "" : " from '" + mo.source_path + "'") + ">";
      });
}

// Loading and saving model files; the built-in demo model.
void bind_model_files(py::module_& m) {
  m.def(
      "load",
      [](const std::filesystem::path& file, const std::string& up, bool keep_invalid) {
        const std::string path = file.string();
        const UpAxis axis = parse_up_axis(up);
        ModelReadInfo info;
        SplatReadOptions options;
        options.keep_invalid = keep_invalid;
        auto model = without_gil([&] {
          auto mo = std::make_shared<Model>(load_model_or_builtin(path, {}, options, &info));
          to_y_up(*mo, axis);
          return mo;
        });
        for (const std::string& w : info.warnings) warn("'" + path + "': " + w);
        return model;
      },
      py::arg("path"), py::arg("up") = "+y", py::arg("keep_invalid") = false,
      R"doc(Loads a model file, or a built-in model: "demo" / "demo-splats" (the bunny as 300K Gaussians),
"demo:N" (N Gaussians), "demo-mesh".

Splats: 3DGS .ply, PlayCanvas compressed.ply, .splat, .spz, .ksplat, SOG (.sog, or a folder / its meta.json),
.glb/.gltf with KHR_gaussian_splatting;
meshes: .obj, .ply, .off, .gltf, .glb (the format is found from the content). up: the file's up axis,
"+y", "-y" (scenes trained from COLMAP poses) or "+z"; the model is turned to Y-up. keep_invalid keeps bad splat values as stored (else they
are repaired or their splats dropped, as `anamorph info` reports); the reader's warnings are Python
UserWarnings. Raises IoError (cannot read), FormatError (malformed), InputError (empty, bad name).)doc");

  m.def(
      "save",
      [](const std::filesystem::path& path, const ModelPtr& model, const std::string& up) {
        if (!model) throw InputError("save: model is None");
        const UpAxis axis = parse_up_axis(up);
        const std::string drops = save_model_drops(path, *model);
        if (!drops.empty()) warn(drops);
        without_gil([&] {
          if (axis == UpAxis::kPlusY) {
            save_model(path, *model);
          } else {
            Model turned = *model;
            from_y_up(turned, axis);
            save_model(path, turned);
          }
          return 0;
        });
      },
      py::arg("path"), py::arg("model"), py::arg("up") = "+y",
      R"doc(Writes a model, atomically (a failed write leaves no file). The format follows the extension:
splats to .ply (3DGS layout, extra properties, elements and comments kept), .splat, .spz, SOG (.sog,
or a path named meta.json: the folder form) or .glb/.gltf (KHR_gaussian_splatting, meshes too; a
UserWarning names the extra PLY data the non-PLY formats drop); meshes to .obj (+ .mtl, textures), .ply,
.off, .gltf, .glb.
up: the file's up axis to turn the model back to ("+y": as it is). Raises InputError when the model
does not fit the format, IoError/FormatError when the file cannot be written or the extension is unknown.)doc");

  m.def(
      "demo_model",
      [](bool splats, size_t count, int sh_degree, uint64_t seed, int mesh_resolution) {
        DemoOptions o;
        o.splat_count = count;
        o.sh_degree = sh_degree;
        o.seed = seed;
        o.mesh_resolution = mesh_resolution;
        return without_gil([&] { return std::make_shared<Model>(make_demo_model(splats, o)); });
      },
      py::arg("splats") = true, py::arg("count") = 300000, py::arg("sh_degree") = 3, py::arg("seed") = 1,
      py::arg("mesh_resolution") = 48,
      "The bundled demo bunny, made in code: `count` Gaussians with SH up to `sh_degree` (splats=True) or a "
      "triangle mesh (splats=False). The same seed gives the same splats, bit for bit.");
}

}  // namespace

void bind_models(py::module_& m) {
  bind_splat_cloud(m);
  bind_mesh(m);
  bind_model(m);
  bind_model_files(m);
}

}  // namespace anamorph::python
