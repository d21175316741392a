// Triangle-mesh files: OBJ + MTL, OFF and glTF 2.0 through assimp; PLY by our own reader
// (mesh_ply.cpp), so untrusted PLY bytes never reach assimp's PLY importer.
//
// OFF header sanity checks (lying/truncated headers) live in mesh_file_checks.cpp.
//
// [SECTION] Reading: scene graph → TriMeshes (node transforms applied, one TriMesh per mesh instance)
// [SECTION] Writing: TriMeshes → an aiScene we own → assimp's exporter (OFF written here: assimp 5.2
//           has no OFF exporter)
//
// PLY is written as ASCII: assimp 5.2's binary PLY exporter declares vertex colours as uchar but
// writes floats (a corrupt file); its ASCII writer is right (colours as 8-bit, positions with 9
// significant digits, exact for float).
//
// Atomic writes: single-file formats (.ply, .glb, .off) are exported to a temporary beside the
// destination and renamed (write_atomically). Formats with sibling files (.obj + .mtl + textures,
// .gltf + .bin + textures) are exported into a temporary folder beside the destination under their
// final names, then each file is renamed into place, siblings first and the main file last, so the
// main file never appears before the files it names. assimp's logger is never created: it stays the
// NullLogger, so nothing is printed.
#include "anamorph/io/mesh_io.h"

#include <assimp/DefaultIOSystem.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <unistd.h>

#include <algorithm>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <system_error>

#include "anamorph/core/error.h"
#include "anamorph/io/atomic_file.h"
#include "anamorph/io/image_io.h"
#include "file_probe.h"
#include "gltf_detail.h"
#include "gltf_skin.h"
#include "mesh_file_checks.h"
#include "mesh_ply.h"

namespace anamorph {

namespace fs = std::filesystem;

namespace {

// The first n bytes of a file (fewer for a shorter one).
std::string first_bytes(const fs::path& path, size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string out(n, '\0');
  in.read(out.data(), static_cast<std::streamsize>(n));
  out.resize(static_cast<size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  return out;
}

// assimp opens the files that a model names (OBJ material libraries, glTF buffers and images, the
// model itself) through this: regular files only, so a name that is a directory, a device
// (/dev/zero, /dev/stdin) or a FIFO is "not found" instead of read. assimp's OBJ reader leaked the
// stream of a material library it opened but could not read (a directory; fuzz/regressions/mesh/).
class RegularFilesOnly : public Assimp::DefaultIOSystem {
 public:
  bool Exists(const char* file) const override { return regular(file) && DefaultIOSystem::Exists(file); }
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    return regular(file) ? DefaultIOSystem::Open(file, mode) : nullptr;
  }

 private:
  static bool regular(const char* file) {
    std::error_code ec;
    return file != nullptr && fs::is_regular_file(fs::path(file), ec);
  }
};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// ---------------------------------------------------------------------------------------------------
// [SECTION] Reading
// ---------------------------------------------------------------------------------------------------

std::string percent_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

class TextureLoader {
 public:
  TextureLoader(const aiScene& scene, fs::path model) : scene_(scene), model_(std::move(model)) {}

  // Loads the base-colour texture of a material; empty image when it names none.
  Image load(const aiMaterial& mat, std::string* name_out) {
    aiString tex;
    if (mat.GetTexture(aiTextureType_BASE_COLOR, 0, &tex) != AI_SUCCESS &&
        mat.GetTexture(aiTextureType_DIFFUSE, 0, &tex) != AI_SUCCESS)
      return {};
    std::string name = tex.C_Str();
    *name_out = name;
    if (name.empty()) return {};
    auto it = cache_.find(name);
    if (it != cache_.end()) return it->second;
    Image img = load_uncached(mat, name);
    cache_.emplace(name, img);
    return img;
  }

 private:
  Image load_uncached(const aiMaterial& mat, const std::string& name) {
    if (const aiTexture* t = scene_.GetEmbeddedTexture(name.c_str())) {
      const std::string what = quoted(model_) + " embedded texture '" + name + "'";
      if (t->mHeight == 0)  // compressed file (PNG, JPEG) of mWidth bytes
        return decode_image(reinterpret_cast<const uint8_t*>(t->pcData), t->mWidth, what);
      Image img(static_cast<int>(t->mWidth), static_cast<int>(t->mHeight), 4);
      for (size_t i = 0; i < static_cast<size_t>(t->mWidth) * t->mHeight; ++i) {
        const aiTexel& px = t->pcData[i];
        uint8_t* o = img.data.data() + 4 * i;
        o[0] = px.r, o[1] = px.g, o[2] = px.b, o[3] = px.a;
      }
      return img;
    }
    if (!name.empty() && name[0] == '*')
      throw FormatError("mesh " + quoted(model_) + ": material names embedded texture '" + name +
                        "' that the file does not hold");
    std::string rel = name;
    std::replace(rel.begin(), rel.end(), '\\', '/');
    const fs::path dir = model_.parent_path();
    std::vector<fs::path> candidates;
    for (const std::string& r : {rel, percent_decode(rel)}) {
      const fs::path p(r);
      candidates.push_back(p.is_absolute() ? p : dir / p);
    }
    candidates.push_back(dir / fs::path(rel).filename());
    std::error_code ec;
    for (const fs::path& c : candidates)
      if (fs::is_regular_file(c, ec)) return read_image(c);
    throw FormatError("mesh " + quoted(model_) + ": material '" + std::string(mat.GetName().C_Str()) +
                      "' names texture '" + name + "', which is missing (looked for " +
                      quoted(candidates.front()) + ")");
  }

  const aiScene& scene_;
  fs::path model_;
  std::map<std::string, Image> cache_;
};

Eigen::Vector4f base_color_factor(const aiMaterial& mat) {
  Eigen::Vector4f f = Eigen::Vector4f::Ones();
  if (std::string(mat.GetName().C_Str()) == AI_DEFAULT_MATERIAL_NAME) return f;  // file has none
  aiColor4D c;
  if (mat.Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS) return {c.r, c.g, c.b, c.a};
  if (mat.Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) f = {c.r, c.g, c.b, 1.f};
  float opacity = 1.f;
  if (mat.Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS) f[3] = opacity;
  return f;
}

// glTF colours are linear RGB, ours sRGB (gltf_detail.h): converted on the way in and out, so that
// other viewers show our .glb in the colours Anamorph shows, and glTF from other tools looks here as it
// does there.
using io_detail::linear_to_srgb;
using io_detail::srgb_to_linear;

struct ReadContext {
  const aiScene& scene;
  fs::path path;
  TextureLoader textures;
  std::vector<TriMesh> out;
  size_t non_triangle_meshes = 0;
  bool linear_colors = false;  // glTF: colours are linear RGB in the file
};

TriMesh convert_mesh(ReadContext& ctx, const aiMesh& m, const aiMatrix4x4& world,
                     const std::string& node_name) {
  TriMesh t;
  t.name = m.mName.length > 0 ? m.mName.C_Str() : node_name;
  const auto nv = static_cast<Eigen::Index>(m.mNumVertices);
  t.vertices.resize(nv, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    const aiVector3D p = world * m.mVertices[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw FormatError("mesh " + quoted(ctx.path) + ": vertex " + std::to_string(i) + " of '" + t.name +
                        "' is not finite (NaN or infinite coordinate)");
    t.vertices.row(i) << p.x, p.y, p.z;
  }
  aiMatrix3x3 normal_matrix(world);
  const bool flip = normal_matrix.Determinant() < 0;  // mirrored node: keep faces counter-clockwise
  normal_matrix.Inverse().Transpose();
  if (m.HasNormals()) {
    t.normals.resize(nv, 3);
    for (Eigen::Index i = 0; i < nv; ++i) {
      aiVector3D n = normal_matrix * m.mNormals[i];
      const float len = n.Length();
      if (len > 0 && std::isfinite(len))
        n /= len;
      else
        n = aiVector3D(0, 0, 0);
      t.normals.row(i) << n.x, n.y, n.z;
    }
  }
  if (m.HasTextureCoords(0)) {
    t.uvs.resize(nv, 2);
    for (Eigen::Index i = 0; i < nv; ++i) t.uvs.row(i) << m.mTextureCoords[0][i].x, m.mTextureCoords[0][i].y;
  }
  if (m.HasVertexColors(0)) {
    t.colors.resize(nv, 4);
    for (Eigen::Index i = 0; i < nv; ++i) {
      const aiColor4D& c = m.mColors[0][i];
      if (ctx.linear_colors)
        t.colors.row(i) << linear_to_srgb(c.r), linear_to_srgb(c.g), linear_to_srgb(c.b), c.a;
      else
        t.colors.row(i) << c.r, c.g, c.b, c.a;
    }
  }
  Eigen::Index nf = 0;
  for (unsigned f = 0; f < m.mNumFaces; ++f) nf += m.mFaces[f].mNumIndices == 3;
  t.faces.resize(nf, 3);
  Eigen::Index k = 0;
  for (unsigned f = 0; f < m.mNumFaces; ++f) {
    const aiFace& face = m.mFaces[f];
    if (face.mNumIndices != 3) continue;
    for (int j = 0; j < 3; ++j)
      if (face.mIndices[j] >= m.mNumVertices)
        throw FormatError("mesh " + quoted(ctx.path) + ": face " + std::to_string(f) + " refers to vertex " +
                          std::to_string(face.mIndices[j]) + " of " + std::to_string(m.mNumVertices));
    t.faces.row(k++) << static_cast<int>(face.mIndices[0]), static_cast<int>(face.mIndices[flip ? 2 : 1]),
        static_cast<int>(face.mIndices[flip ? 1 : 2]);
  }
  if (m.mMaterialIndex < ctx.scene.mNumMaterials) {
    const aiMaterial& mat = *ctx.scene.mMaterials[m.mMaterialIndex];
    t.base_color_factor = base_color_factor(mat);
    if (ctx.linear_colors)
      for (int c = 0; c < 3; ++c) t.base_color_factor[c] = linear_to_srgb(t.base_color_factor[c]);
    t.base_color_texture = ctx.textures.load(mat, &t.base_color_path);
  }
  return t;
}

void visit(ReadContext& ctx, const aiNode& node, const aiMatrix4x4& parent) {
  const aiMatrix4x4 world = parent * node.mTransformation;
  for (unsigned i = 0; i < node.mNumMeshes; ++i) {
    if (node.mMeshes[i] >= ctx.scene.mNumMeshes) continue;
    const aiMesh& m = *ctx.scene.mMeshes[node.mMeshes[i]];
    if (!(m.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) {
      ++ctx.non_triangle_meshes;
      continue;
    }
    TriMesh t = convert_mesh(ctx, m, world, node.mName.C_Str());
    if (t.faces.rows() > 0) ctx.out.push_back(std::move(t));
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) visit(ctx, *node.mChildren[c], world);
}

}  // namespace

namespace mesh_detail {

std::vector<TriMesh> read_meshes_probed(const io_detail::FileProbe& probe,
                                        std::vector<std::string>* warnings) {
  const fs::path& path = probe.path;
  if (probe.size == 0) throw FormatError("cannot read mesh " + quoted(path) + ": the file is empty");
  if (probe.ply) {
    // Our own reader: untrusted PLY bytes never reach assimp (its PLY reader crashes or hangs on
    // damaged headers).
    const io_detail::FileBytes bytes = io_detail::read_whole(probe);
    return read_mesh_ply(path, *probe.ply, bytes.data.data(), bytes.size, warnings);
  }
  const std::string ext = lower(path.extension().string());
  if (ext == ".ply")
    throw FormatError("cannot read mesh " + quoted(path) + ": does not start with the 'ply' magic line");
  if (ext != ".obj" && ext != ".off" && ext != ".gltf" && ext != ".glb")
    throw FormatError("cannot read mesh " + quoted(path) + ": unsupported extension '" + ext +
                      "' (supported: .obj, .ply, .off, .gltf, .glb)");
  // assimp picks an importer by content when the extension's importer declines the file, so content
  // that is not what the name says could reach any of its readers (an OFF header with a huge count in a
  // ".gltf" ran assimp's OFF reader out of memory: fuzz/regressions/mesh/). The name must match the
  // content for glTF/GLB, and an OFF header is checked whatever the name.
  const std::string head = first_bytes(path, 64);
  if (ext == ".glb" && head.compare(0, 4, "glTF") != 0)
    throw FormatError("cannot read mesh " + quoted(path) + ": not a GLB file (no 'glTF' magic)");
  const size_t first = head.find_first_not_of(" \t\r\n");
  if (ext == ".gltf" && (first == std::string::npos || head[first] != '{'))
    throw FormatError("cannot read mesh " + quoted(path) + ": not a glTF file (JSON starting with '{')");
  const size_t word_end = head.find_first_of(" \t\r\n#", first == std::string::npos ? 0 : first);
  const std::string word = first == std::string::npos ? "" : head.substr(first, word_end - first);
  if (ext == ".off" || (word.size() >= 3 && word.compare(word.size() - 3, 3, "OFF") == 0))
    check_off_counts(path);
  // A skinned glTF: tinygltf (gltf_skin.cpp), meshes in bind space with their weights.
  if ((ext == ".gltf" || ext == ".glb") && io_detail::gltf_has_skins(path)) {
    io_detail::SkinnedGltf s = io_detail::read_skinned_gltf(path);
    if (warnings) warnings->insert(warnings->end(), s.warnings.begin(), s.warnings.end());
    return std::move(s.meshes);
  }

  Assimp::Importer importer;
  importer.SetIOHandler(new RegularFilesOnly);  // the importer owns and deletes it
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType |
                         aiProcess_ValidateDataStructure;
  const aiScene* scene = nullptr;
  try {
    scene = importer.ReadFile(path.string(), flags);
  } catch (const std::exception& e) {
    throw FormatError("cannot read mesh " + quoted(path) + ": " + e.what());
  }
  if (!scene) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "assimp could not parse it";
    // assimp's validation rejects vertex-only meshes before we see them.
    if (why.find("contains no faces") != std::string::npos)
      throw FormatError("cannot read mesh " + quoted(path) +
                        ": no triangles (only vertices: a point cloud?)");
    throw FormatError("cannot read mesh " + quoted(path) + ": " + why);
  }
  ReadContext ctx{*scene, path, TextureLoader(*scene, path), {}, 0, ext == ".gltf" || ext == ".glb"};
  if (scene->mRootNode) visit(ctx, *scene->mRootNode, aiMatrix4x4());
  if (ctx.out.empty())
    throw FormatError("cannot read mesh " + quoted(path) + ": no triangles" +
                      (ctx.non_triangle_meshes > 0 ? " (only points or lines: a point cloud?)" : ""));
  return ctx.out;
}

}  // namespace mesh_detail

std::vector<TriMesh> read_meshes(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("cannot read mesh " + quoted(path) + ": no such file");
  if (!fs::is_regular_file(path, ec))
    throw IoError("cannot read mesh " + quoted(path) + ": not a regular file");
  return mesh_detail::read_meshes_probed(io_detail::probe_file(path), nullptr);
}

// ---------------------------------------------------------------------------------------------------
// [SECTION] Writing
// ---------------------------------------------------------------------------------------------------

namespace {

// Where each mesh's texture goes: "" for none, else a file name (sibling files) or "*k" (embedded).
struct TexturePlan {
  std::vector<std::string> ref;                                     // per mesh
  std::vector<std::pair<std::string, std::vector<uint8_t>>> files;  // name → PNG bytes, in order
};

TexturePlan plan_textures(const fs::path& path, const std::vector<TriMesh>& meshes, bool embed) {
  TexturePlan plan;
  plan.ref.resize(meshes.size());
  std::vector<size_t> owner;  // mesh index whose texture is file k (identical images are shared)
  size_t textured = 0;
  for (const TriMesh& m : meshes) textured += !m.base_color_texture.empty();
  for (size_t i = 0; i < meshes.size(); ++i) {
    const Image& img = meshes[i].base_color_texture;
    if (img.empty()) continue;
    size_t k = 0;
    for (; k < owner.size(); ++k) {
      const Image& o = meshes[owner[k]].base_color_texture;
      if (o.width == img.width && o.height == img.height && o.channels == img.channels && o.data == img.data)
        break;
    }
    if (k == owner.size()) {
      owner.push_back(i);
      std::string name = path.stem().string() + "_texture" + (textured > 1 ? std::to_string(k) : "") + ".png";
      plan.files.emplace_back(name, encode_image(img, ".png", name));
    }
    plan.ref[i] = embed ? "*" + std::to_string(k) : plan.files[k].first;
  }
  return plan;
}

std::unique_ptr<aiScene> build_scene(const std::vector<TriMesh>& meshes, const TexturePlan& plan, bool embed,
                                     bool gltf) {
  // glTF: colours in linear RGB, normals of unit length (the format requires both).
  const auto out_color = [&](float c) { return gltf ? srgb_to_linear(c) : c; };
  // Everything is allocated with new/new[]: aiScene's and aiMesh's destructors free it.
  auto scene = std::make_unique<aiScene>();
  const auto n = static_cast<unsigned>(meshes.size());
  scene->mRootNode = new aiNode("root");
  scene->mRootNode->mNumMeshes = n;
  scene->mRootNode->mMeshes = new unsigned[n];
  scene->mNumMeshes = n;
  scene->mMeshes = new aiMesh*[n]();
  scene->mNumMaterials = n;
  scene->mMaterials = new aiMaterial*[n]();
  for (unsigned i = 0; i < n; ++i) {
    const TriMesh& t = meshes[i];
    scene->mRootNode->mMeshes[i] = i;
    aiMesh* m = new aiMesh();
    scene->mMeshes[i] = m;
    m->mName = aiString(t.name.empty() ? "mesh" + std::to_string(i) : t.name);
    m->mMaterialIndex = i;
    m->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
    const auto nv = static_cast<unsigned>(t.vertices.rows());
    m->mNumVertices = nv;
    m->mVertices = new aiVector3D[nv];
    for (unsigned v = 0; v < nv; ++v)
      m->mVertices[v] = aiVector3D(t.vertices(v, 0), t.vertices(v, 1), t.vertices(v, 2));
    if (t.normals.rows() == nv) {
      auto normals = t.normals;
      if (gltf) io_detail::make_unit_normals(normals, t.vertices, t);
      m->mNormals = new aiVector3D[nv];
      for (unsigned v = 0; v < nv; ++v)
        m->mNormals[v] = aiVector3D(normals(v, 0), normals(v, 1), normals(v, 2));
    }
    if (t.uvs.rows() == nv) {
      m->mTextureCoords[0] = new aiVector3D[nv];
      m->mNumUVComponents[0] = 2;
      for (unsigned v = 0; v < nv; ++v) m->mTextureCoords[0][v] = aiVector3D(t.uvs(v, 0), t.uvs(v, 1), 0.f);
    }
    if (t.colors.rows() == nv) {
      m->mColors[0] = new aiColor4D[nv];
      for (unsigned v = 0; v < nv; ++v)
        m->mColors[0][v] = aiColor4D(out_color(t.colors(v, 0)), out_color(t.colors(v, 1)),
                                     out_color(t.colors(v, 2)), t.colors(v, 3));
    }
    const auto nf = static_cast<unsigned>(t.faces.rows());
    m->mNumFaces = nf;
    m->mFaces = new aiFace[nf];
    for (unsigned f = 0; f < nf; ++f) {
      m->mFaces[f].mNumIndices = 3;
      m->mFaces[f].mIndices = new unsigned[3];
      for (int j = 0; j < 3; ++j) m->mFaces[f].mIndices[j] = static_cast<unsigned>(t.faces(f, j));
    }
    aiMaterial* mat = new aiMaterial();
    scene->mMaterials[i] = mat;
    const aiString mat_name("material" + std::to_string(i));
    mat->AddProperty(&mat_name, AI_MATKEY_NAME);
    const Eigen::Vector4f c(out_color(t.base_color_factor[0]), out_color(t.base_color_factor[1]),
                            out_color(t.base_color_factor[2]), t.base_color_factor[3]);
    const aiColor4D base(c[0], c[1], c[2], c[3]);
    const aiColor3D diffuse(c[0], c[1], c[2]);
    const float opacity = c[3];
    mat->AddProperty(&base, 1, AI_MATKEY_BASE_COLOR);
    mat->AddProperty(&diffuse, 1, AI_MATKEY_COLOR_DIFFUSE);
    mat->AddProperty(&opacity, 1, AI_MATKEY_OPACITY);
    if (!plan.ref[i].empty()) {
      const aiString tex(plan.ref[i]);
      mat->AddProperty(&tex, AI_MATKEY_TEXTURE(aiTextureType_DIFFUSE, 0));
      mat->AddProperty(&tex, AI_MATKEY_TEXTURE(aiTextureType_BASE_COLOR, 0));
    }
  }
  if (embed && !plan.files.empty()) {
    const auto nt = static_cast<unsigned>(plan.files.size());
    scene->mNumTextures = nt;
    scene->mTextures = new aiTexture*[nt]();
    for (unsigned k = 0; k < nt; ++k) {
      const auto& bytes = plan.files[k].second;
      aiTexture* tex = new aiTexture();
      scene->mTextures[k] = tex;
      tex->mWidth = static_cast<unsigned>(bytes.size());
      tex->mHeight = 0;  // compressed
      tex->pcData = new aiTexel[(bytes.size() + sizeof(aiTexel) - 1) / sizeof(aiTexel)];
      std::memcpy(tex->pcData, bytes.data(), bytes.size());
      std::strcpy(tex->achFormatHint, "png");
      tex->mFilename = aiString(plan.files[k].first);
    }
  }
  return scene;
}

void export_scene(const aiScene& scene, const char* format, const fs::path& target, const fs::path& shown) {
  Assimp::Exporter exporter;
  aiReturn r = aiReturn_FAILURE;
  try {
    r = exporter.Export(&scene, format, target.string());
  } catch (const std::exception& e) {
    throw IoError("cannot write " + quoted(shown) + ": " + e.what());
  }
  if (r != aiReturn_SUCCESS)
    throw IoError("cannot write " + quoted(shown) + ": " + std::string(exporter.GetErrorString()));
}

// OFF (assimp 5.2 has no OFF exporter): all meshes in one vertex/face list; UVs, colours and
// textures are not part of plain OFF and are dropped.
std::string off_text(const std::vector<TriMesh>& meshes) {
  std::ostringstream s;
  s.precision(std::numeric_limits<float>::max_digits10);
  Eigen::Index nv = 0, nf = 0;
  for (const TriMesh& m : meshes) nv += m.vertices.rows(), nf += m.faces.rows();
  s << "OFF\n" << nv << ' ' << nf << " 0\n";
  for (const TriMesh& m : meshes)
    for (Eigen::Index v = 0; v < m.vertices.rows(); ++v)
      s << m.vertices(v, 0) << ' ' << m.vertices(v, 1) << ' ' << m.vertices(v, 2) << '\n';
  Eigen::Index base = 0;
  for (const TriMesh& m : meshes) {
    for (Eigen::Index f = 0; f < m.faces.rows(); ++f)
      s << "3 " << base + m.faces(f, 0) << ' ' << base + m.faces(f, 1) << ' ' << base + m.faces(f, 2) << '\n';
    base += m.vertices.rows();
  }
  return s.str();
}

// Exports into a fresh folder beside `path`, then renames every file into place (main file last).
void export_with_siblings(const fs::path& path, const aiScene& scene, const char* format,
                          const TexturePlan& plan) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError("cannot write " + quoted(path) + ": folder " + quoted(dir) + " does not exist");
  static std::atomic<unsigned> counter{0};
  const fs::path tmp = dir / ("." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                              std::to_string(counter++) + ".d");
  if (!fs::create_directory(tmp, ec))
    throw IoError("cannot write " + quoted(path) + ": cannot create temporary folder " + quoted(tmp) +
                  (ec ? ": " + ec.message() : std::string()));
  try {
    for (const auto& [name, bytes] : plan.files) {
      std::ofstream out(tmp / name, std::ios::binary);
      out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
      if (!out) throw IoError("cannot write texture " + quoted(dir / name) + " (disk full?)");
    }
    export_scene(scene, format, tmp / path.filename(), path);
    if (!fs::is_regular_file(tmp / path.filename(), ec))
      throw IoError("cannot write " + quoted(path) + ": the exporter produced no file");
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(tmp))
      if (entry.path().filename() != path.filename()) files.push_back(entry.path().filename());
    std::sort(files.begin(), files.end());
    files.push_back(path.filename());
    for (const fs::path& f : files) {
      fs::rename(tmp / f, dir / f, ec);
      if (ec) throw IoError("cannot write " + quoted(dir / f) + ": rename failed: " + ec.message());
    }
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  fs::remove_all(tmp, ec);
}

}  // namespace

void write_meshes(const fs::path& path, const std::vector<TriMesh>& meshes) {
  const std::string ext = lower(path.extension().string());
  if (ext != ".obj" && ext != ".ply" && ext != ".off" && ext != ".gltf" && ext != ".glb")
    throw FormatError("cannot write " + quoted(path) + ": unknown mesh extension '" + ext +
                      "' (supported: .obj, .ply, .off, .gltf, .glb)");
  io_detail::check_meshes_for_writing(path, meshes);
  if (ext == ".off") {
    write_file_atomically(path, off_text(meshes));
    return;
  }
  const bool embed = ext == ".glb";
  const TexturePlan plan = ext == ".ply" ? TexturePlan{std::vector<std::string>(meshes.size()), {}}
                                         : plan_textures(path, meshes, embed);
  const std::unique_ptr<aiScene> scene = build_scene(meshes, plan, embed, ext == ".gltf" || ext == ".glb");
  if (ext == ".ply" || ext == ".glb") {
    write_atomically(
        path, [&](const fs::path& tmp) { export_scene(*scene, ext == ".ply" ? "ply" : "glb2", tmp, path); });
  } else {
    export_with_siblings(path, *scene, ext == ".obj" ? "obj" : "gltf2", plan);
  }
}

namespace io_detail {

void check_meshes_for_writing(const fs::path& path, const std::vector<TriMesh>& meshes) {
  if (meshes.empty()) throw InputError("cannot write " + quoted(path) + ": no meshes given");
  for (size_t i = 0; i < meshes.size(); ++i) {
    const TriMesh& m = meshes[i];
    const std::string who =
        "cannot write " + quoted(path) + ": mesh " + std::to_string(i) + " ('" + m.name + "') ";
    const Eigen::Index nv = m.vertices.rows();
    if (nv == 0 || m.faces.rows() == 0) throw InputError(who + "has no triangles");
    if (!m.vertices.allFinite()) throw InputError(who + "has non-finite vertex coordinates");
    if (m.faces.minCoeff() < 0 || m.faces.maxCoeff() >= nv)
      throw InputError(who + "has a face index outside [0, " + std::to_string(nv) + ")");
    if ((m.normals.rows() != 0 && m.normals.rows() != nv) || (m.uvs.rows() != 0 && m.uvs.rows() != nv) ||
        (m.colors.rows() != 0 && m.colors.rows() != nv))
      throw InputError(who + "has normals/uvs/colors whose row count differs from its " + std::to_string(nv) +
                       " vertices");
    const Image& tex = m.base_color_texture;
    if (!tex.empty() && tex.data.size() != static_cast<size_t>(tex.width) * tex.height * tex.channels)
      throw InputError(who + "has an inconsistent texture image");
  }
}

}  // namespace io_detail

}  // namespace anamorph
