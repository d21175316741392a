// `anamorph info MODEL`: what a file holds (format, counts, SH degree, bounds, attributes, warnings).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <memory>

#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/model.h"
#include "anamorph/model/splat_skin.h"
#include "cli_util.h"
#include "commands.h"

namespace anamorph::cli {

namespace {
const char* format_name(SplatFormat f) {
  switch (f) {
    case SplatFormat::kPly:
      return "3DGS PLY";
    case SplatFormat::kCompressedPly:
      return "PlayCanvas compressed PLY";
    case SplatFormat::kSplat:
      return "antimatter15 .splat";
    case SplatFormat::kSpz:
      return "Niantic SPZ";
    case SplatFormat::kKsplat:
      return "GaussianSplats3D .ksplat";
    case SplatFormat::kGltf:
      return "glTF KHR_gaussian_splatting";
    case SplatFormat::kSog:
      return "PlayCanvas SOG";
  }
  return "?";
}

// Bad values as found in the file, per kind, whether or not they were repaired on load.
void print_defects(const SplatDefects& d) {
  if (!d.any()) {
    std::printf("bad values: none\n");
    return;
  }
  std::printf("bad values (splats as found in the file; %s):\n",
              d.repaired ? "repaired or dropped on load" : "kept as stored, --keep-invalid");
  for (size_t k = 0; k < kSplatDefectKinds; ++k) {
    const auto kind = static_cast<SplatDefect>(k);
    if (d.count[k] > 0)
      std::printf("  %s: %zu (first: splat %zu) -> %s\n", splat_defect_name(kind), d.count[k], d.first[k],
                  d.repaired ? splat_defect_rule(kind) : "kept");
  }
  if (d.repaired) std::printf("  splats dropped: %zu\n", d.dropped);
}

// The skeleton as a tree (one joint a line, indented by depth), the repairs of the weights, the clips.
void print_character(const Model& m, size_t normalised) {
  const Skeleton& sk = m.character.skeleton;
  std::vector<int> depth(sk.joints.size(), 0);
  std::string roots;
  size_t skinned = 0, influences = 0;
  for (const auto& mesh : m.meshes)
    if (!mesh.skin.empty()) {
      ++skinned;
      for (Eigen::Index v = 0; v < mesh.skin.weights.rows(); ++v)
        influences =
            std::max(influences, static_cast<size_t>((mesh.skin.weights.row(v).array() > 0.f).count()));
    }
  for (size_t j = 0; j < sk.joints.size(); ++j) {
    const int p = sk.joints[j].parent;
    depth[j] = p < 0 ? 0 : depth[static_cast<size_t>(p)] + 1;
    if (p < 0) roots += (roots.empty() ? "'" : ", '") + sk.joints[j].name + "'";
  }
  std::printf("skeleton: %zu joints, root %s; %zu skinned mesh%s, up to %zu influences per vertex\n",
              sk.joints.size(), roots.c_str(), skinned, skinned == 1 ? "" : "es", influences);
  for (size_t j = 0; j < sk.joints.size(); ++j)
    std::printf("  %*s%s\n", 2 * depth[j], "", sk.joints[j].name.c_str());
  if (has_splat_skin(m.splats)) {  // anamorph bind
    const SkinWeights s = splat_skin_weights(m.splats);
    size_t k = 0;
    for (Eigen::Index i = 0; i < s.weights.rows(); ++i)
      k = std::max(k, static_cast<size_t>((s.weights.row(i).array() > 0.f).count()));
    std::printf("bound splats: %zu, up to %zu influences per splat\n", m.splats.size(), k);
  }
  std::printf("skin weights normalised on load: %zu vertices\n", normalised);
  std::printf("clips: %zu\n", m.character.clips.size());
  for (const Clip& c : m.character.clips)
    std::printf("  '%s': %g s, %zu channels\n", c.name.c_str(), c.duration(), c.channels.size());
}

void print_info(const std::string& path) {
  // One load: the format and the reader's warnings come from the same read as the model.
  ModelReadInfo ri;
  const bool builtin = is_builtin_model(path);
  const Model m = load_model_arg(path, &ri);
  std::printf("file: %s\n", path.c_str());
  if (!builtin) {
    if (ri.splats)
      std::printf("format: %s\n", format_name(ri.splat_format));
    else
      std::printf("format: %s mesh\n", ri.mesh_format.c_str());
    for (const auto& w : ri.warnings) std::printf("warning: %s\n", w.c_str());
    if (ri.splats) print_defects(ri.defects);
  }
  if (m.has_splats()) {
    const auto& s = m.splats;
    std::printf("splats: %zu\nsh degree: %d\n", s.size(), s.sh_degree);
    if (!s.extras.empty()) {
      std::printf("extra properties:");
      for (const auto& e : s.extras) std::printf(" %s(%s)", e.name.c_str(), e.type.c_str());
      std::printf("\n");
    }
    for (const ExtraElement& e : s.extra_elements) {
      std::printf("extra element: %s (%llu rows):", e.name.c_str(), static_cast<unsigned long long>(e.count));
      for (const auto& p : e.properties)
        if (p.count_type.empty())
          std::printf(" %s(%s)", p.name.c_str(), p.type.c_str());
        else
          std::printf(" %s(list %s %s)", p.name.c_str(), p.count_type.c_str(), p.type.c_str());
      std::printf("\n");
    }
    constexpr size_t kShownComments = 10;
    for (size_t i = 0; i < s.ply_comments.size() && i < kShownComments; ++i)
      std::printf("header: %s\n", s.ply_comments[i].c_str());
    if (s.ply_comments.size() > kShownComments)
      std::printf("header: ... and %zu more comment lines\n", s.ply_comments.size() - kShownComments);
  }
  size_t verts = 0, tris = 0;
  for (const auto& mesh : m.meshes) {
    verts += mesh.vertices.rows();
    tris += mesh.faces.rows();
    std::printf("mesh '%s': %ld vertices, %ld triangles%s%s%s%s\n", mesh.name.c_str(),
                static_cast<long>(mesh.vertices.rows()), static_cast<long>(mesh.faces.rows()),
                mesh.uvs.rows() ? ", uvs" : "", mesh.colors.rows() ? ", vertex colours" : "",
                mesh.base_color_texture.empty() ? "" : ", base-colour texture",
                mesh.skin.empty() ? "" : ", skinned");
    if (!mesh.base_color_texture.empty())
      std::printf("  texture: %s (%dx%d)\n", mesh.base_color_path.c_str(), mesh.base_color_texture.width,
                  mesh.base_color_texture.height);
  }
  if (!m.meshes.empty())
    std::printf("meshes: %zu (%zu vertices, %zu triangles)\n", m.meshes.size(), verts, tris);
  if (!m.character.empty()) print_character(m, ri.skin_weights_normalised);
  const Bounds b = m.bounds();
  if (b.valid) {
    std::printf("bounds: min (%g, %g, %g) max (%g, %g, %g)\n", b.min.x(), b.min.y(), b.min.z(), b.max.x(),
                b.max.y(), b.max.z());
    std::printf("centre: (%g, %g, %g) radius: %g\n", b.center().x(), b.center().y(), b.center().z(),
                b.radius());
  }
}
}  // namespace

void add_info_command(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("info", "Describe a model file (format, counts, SH degree, bounds)");
  cmd->add_option("MODEL", *path, "Model file, or demo / demo-mesh / demo-character")->required();
  cmd->callback([path] { print_info(*path); });
}

}  // namespace anamorph::cli
