// Skinned characters in Python (docs/python.md, "Characters"): a model's skeleton, skin weights and
// clips as NumPy arrays and dicts, posing (Model.pose, Model.pose_mesh, Model.joint_transforms), and
// binding a splat cloud to a skinned mesh's skeleton (anamorph.bind, as `anamorph bind`).
#include "character.h"

#include <pybind11/stl.h>

#include <Eigen/Core>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>

#include "anamorph/anim/skinning.h"
#include "anamorph/apply/bind_splats.h"
#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/model/model.h"
#include "anamorph/model/splat_skin.h"
#include "convert.h"

namespace anamorph::python {

namespace {

using ModelPtr = std::shared_ptr<Model>;
using MeshPtr = std::shared_ptr<TriMesh>;
using SplatPtr = std::shared_ptr<SplatCloud>;

py::array_t<double> matrices(const std::vector<Eigen::Matrix4d>& ms) {
  py::array_t<double> a({static_cast<py::ssize_t>(ms.size()), py::ssize_t{4}, py::ssize_t{4}});
  auto r = a.mutable_unchecked<3>();
  for (size_t j = 0; j < ms.size(); ++j)
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) r(static_cast<py::ssize_t>(j), i, k) = ms[j](i, k);
  return a;
}

Eigen::Matrix4d local_of(const Joint& j) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = j.rotation.toRotationMatrix() * j.scale.asDiagonal();
  m.topRightCorner<3, 1>() = j.translation;
  return m;
}

// (joints (N, 8) int32, weights (N, 8) float32) copies, or None.
py::object skin_arrays(const SkinWeights& s) {
  if (s.empty()) return py::none();
  const auto n = static_cast<py::ssize_t>(s.joints.rows());
  py::array_t<int32_t> j({n, py::ssize_t{8}});
  py::array_t<float> w({n, py::ssize_t{8}});
  std::memcpy(j.mutable_data(), s.joints.data(), sizeof(int32_t) * static_cast<size_t>(s.joints.size()));
  std::memcpy(w.mutable_data(), s.weights.data(), sizeof(float) * static_cast<size_t>(s.weights.size()));
  return py::make_tuple(j, w);
}

const char* path_name(ClipPath p) {
  return p == ClipPath::kTranslation ? "translation" : p == ClipPath::kRotation ? "rotation" : "scale";
}
const char* interpolation_name(ClipInterpolation i) {
  return i == ClipInterpolation::kLinear ? "LINEAR" : i == ClipInterpolation::kStep ? "STEP" : "CUBICSPLINE";
}

}  // namespace

CharacterTime character_time(const Model& model, const std::optional<std::string>& clip, double time,
                             const std::string& what) {
  CharacterTime t;
  if (!clip || clip->empty()) return t;
  if (model.character.empty())
    throw InputError(what + ": clip '" + *clip + "' given, but the model has no skeleton");
  t.clip = find_clip_or_throw(model.character, *clip, what);
  if (!std::isfinite(time)) throw InputError(what + ": the time is not finite");
  t.time = time;
  return t;
}

void bind_character(py::module_& m) {
  auto model = py::reinterpret_borrow<py::class_<Model, ModelPtr>>(m.attr("Model"));
  model.def_property_readonly(
      "skeleton",
      [](const Model& mo) -> py::object {
        const Skeleton& s = mo.character.skeleton;
        if (s.empty()) return py::none();
        py::dict d;
        py::list names;
        const auto n = static_cast<py::ssize_t>(s.joints.size());
        py::array_t<int32_t> parents(n);
        py::array_t<double> t({n, py::ssize_t{3}}), r({n, py::ssize_t{4}}), sc({n, py::ssize_t{3}});
        std::vector<Eigen::Matrix4d> local;
        for (py::ssize_t j = 0; j < n; ++j) {
          const Joint& jt = s.joints[static_cast<size_t>(j)];
          names.append(jt.name);
          parents.mutable_at(j) = jt.parent;
          for (int c = 0; c < 3; ++c) {
            t.mutable_at(j, c) = jt.translation[c];
            sc.mutable_at(j, c) = jt.scale[c];
          }
          r.mutable_at(j, 0) = jt.rotation.x();
          r.mutable_at(j, 1) = jt.rotation.y();
          r.mutable_at(j, 2) = jt.rotation.z();
          r.mutable_at(j, 3) = jt.rotation.w();
          local.push_back(local_of(jt));
        }
        std::vector<Eigen::Matrix4d> ib = s.inverse_bind;
        ib.resize(s.joints.size(), Eigen::Matrix4d::Identity());
        d["names"] = names;
        d["parents"] = parents;
        d["translations"] = t;
        d["rotations"] = r;
        d["scales"] = sc;
        d["local"] = matrices(local);
        d["rest"] = matrices(pose_joints(s, nullptr, 0.0));
        d["inverse_binds"] = matrices(ib);
        return d;
      },
      R"doc(The skeleton of a skinned model as a dict of copies, or None: names (list of J), parents (J,) int32
(-1 = a root; parents come first), translations (J, 3), rotations (J, 4) quaternions x y z w, scales
(J, 3) (the rest pose relative to the parent, glTF TRS), local (J, 4, 4) those as matrices, rest (J, 4, 4)
joint to model space at rest, inverse_binds (J, 4, 4) model to joint space at bind time.)doc");
  model.def_property_readonly(
      "clips",
      [](const Model& mo) {
        py::list out;
        for (const Clip& c : mo.character.clips) {
          py::dict d;
          d["name"] = c.name;
          d["duration"] = c.duration();
          py::list channels;
          for (const ClipChannel& ch : c.channels) {
            py::dict e;
            e["joint"] = mo.character.skeleton.joints.at(static_cast<size_t>(ch.joint)).name;
            e["path"] = path_name(ch.path);
            e["interpolation"] = interpolation_name(ch.interpolation);
            e["keys"] = ch.times.size();
            e["start"] = ch.times.empty() ? 0.0 : ch.times.front();
            e["end"] = ch.times.empty() ? 0.0 : ch.times.back();
            channels.append(e);
          }
          d["channels"] = channels;
          out.append(d);
        }
        return out;
      },
      "The animation clips as dicts: name, duration (s), channels (list of dicts: joint (name), path "
      "(\"translation\" / \"rotation\" / \"scale\"), interpolation (\"LINEAR\" / \"STEP\" / "
      "\"CUBICSPLINE\"), "
      "keys (count), start, end (s)).");
  model.def(
      "joint_transforms",
      [](const Model& mo, const std::optional<std::string>& clip, double time) {
        const CharacterTime t = character_time(mo, clip, time, "joint_transforms");
        if (mo.character.empty()) throw InputError("joint_transforms: the model has no skeleton");
        return matrices(pose_character(mo.character, t).joint_world);
      },
      py::arg("clip") = py::none(), py::arg("time") = 0.0,
      "Every joint's joint-to-model transform at `time` (s) of `clip` (None: the rest pose), (J, 4, 4).");
  model.def(
      "pose",
      [](const Model& mo, const std::optional<std::string>& clip, double time) {
        const CharacterTime t = character_time(mo, clip, time, "pose");
        return without_gil([&] {
          if (mo.character.empty()) return std::make_shared<Model>(mo);
          const CharacterField field(DeformationField{}, mo.character, {});
          return std::make_shared<Model>(
              deform_character_model(field, FieldView(OrbitView{}, Eigen::Vector3d(0, 0, 1)), t, mo));
        });
      },
      py::arg("clip") = py::none(), py::arg("time") = 0.0,
      "The model posed at `time` (s) of `clip` (None: the rest pose), as a still model (no skeleton): "
      "skinned meshes and bound splats (mu' = M mu + t, Sigma' = M Sigma M^T, SH turned by M's rotation), as "
      "`anamorph bake --clip --time` without layers. A model without a skeleton comes back as a copy.");
  model.def(
      "pose_mesh",
      [](const Model& mo, const std::optional<std::string>& clip, double time, size_t index) {
        const CharacterTime t = character_time(mo, clip, time, "pose_mesh");
        if (index >= mo.meshes.size())
          throw InputError("pose_mesh: mesh " + std::to_string(index) + " out of range (the model has " +
                           std::to_string(mo.meshes.size()) + ")");
        const Clip* c = t.clip < 0 ? nullptr : &mo.character.clips[static_cast<size_t>(t.clip)];
        return std::make_shared<TriMesh>(pose_mesh(mo.meshes[index], mo.character, c, t.time));
      },
      py::arg("clip") = py::none(), py::arg("time") = 0.0, py::arg("mesh") = 0,
      "Mesh `mesh` posed at `time` (s) of `clip` (linear blend skinning; normals by the cofactor).");

  auto mesh = py::reinterpret_borrow<py::class_<TriMesh, MeshPtr>>(m.attr("Mesh"));
  mesh.def_property_readonly(
      "skin", [](const TriMesh& t) { return skin_arrays(t.skin); },
      "Skin weights as (joints (V, 8) int32, weights (V, 8) float32) copies (unused influences weigh 0), or "
      "None for a mesh that is not skinned.");
  auto cloud = py::reinterpret_borrow<py::class_<SplatCloud, SplatPtr>>(m.attr("SplatCloud"));
  cloud.def_property_readonly(
      "skin", [](const SplatCloud& c) { return skin_arrays(splat_skin_weights(c)); },
      "Skin weights of splats bound to a skeleton (anamorph.bind) as (joints (N, 8) int32, weights (N, 8) "
      "float32) copies, or None. They are kept as the extra properties skin_joint_k / skin_weight_k.");

  m.def(
      "bind",
      [](const ModelPtr& splats, const ModelPtr& rigged, int max_influences,
         std::optional<double> max_distance, bool keep_mesh) {
        if (!splats || !splats->has_splats()) throw InputError("bind: the first model holds no splats");
        if (!rigged) throw InputError("bind: rigged is None");
        SplatBindOptions o;
        o.max_influences = max_influences;
        o.max_distance = max_distance.value_or(-1.0);
        o.keep_mesh = keep_mesh;
        SplatBindReport rep;
        auto out = without_gil([&] {
          return std::make_shared<Model>(bind_splats_to_skeleton(splats->splats, *rigged, o, &rep));
        });
        if (rep.beyond > 0)
          warn(std::to_string(rep.beyond) + " of " + std::to_string(rep.splats) +
               " splats lie farther than " + std::to_string(rep.limit) +
               " from the mesh's surface (farthest: " + std::to_string(rep.max_distance) + ")");
        return out;
      },
      py::arg("splats"), py::arg("rigged"), py::kw_only(), py::arg("max_influences") = 8,
      py::arg("max_distance") = py::none(), py::arg("keep_mesh") = false,
      R"doc(Binds a splat model to a skinned model's skeleton, as `anamorph bind`: each splat takes the skin
weights of the nearest point of the rigged mesh's surface (barycentric blend of the triangle's vertex
weights, the largest max_influences kept, renormalised). Returns a Model of the splats (with their
weights), the skeleton and clips (and the meshes with keep_mesh); save it as .ply to keep all of it.
max_distance: farthest a splat may lie from the surface (default 5% of the mesh's bounding-box
diagonal); more than half beyond it raises InputError, some beyond it a UserWarning.)doc");
}

}  // namespace anamorph::python
