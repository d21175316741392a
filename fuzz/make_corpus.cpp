// Writes the seed corpora of the fuzz targets into fuzz/corpus/<target>/: small valid files made with
// the library's own writers (gen-*), SPZ files encoded here (no SPZ writer in the library), and, when
// ../shared/data is there, a few rows cut from the real files (cut-*). Every seed is a few KB.
// Usage: fuzz_make_corpus CORPUS_DIR [SHARED_DATA_DIR]   (scripts/fuzz.sh --make-corpus runs it)
#include <zlib.h>
#include <zstd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "../tests/io/ksplat_encoder.h"  // the tests' .ksplat encoder (the library writes none)
#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/mesh_io.h"
#include "anamorph/io/model_io.h"
#include "anamorph/io/splat_io.h"
#include "anamorph/model/demo_character.h"
#include "anamorph/model/demo_model.h"
#include "anamorph/project/project.h"
#include "anamorph/rig/rig.h"
#include "anamorph/rig/rig_io.h"

namespace fs = std::filesystem;
using namespace anamorph;

namespace {

std::vector<uint8_t> read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& p, const std::vector<uint8_t>& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  if (!out) throw IoError("cannot write '" + p.string() + "'");
}

// The mesh and image targets read one selector byte before the file.
void write_with_prefix(const fs::path& p, uint8_t prefix, const fs::path& file) {
  std::vector<uint8_t> b = read_bytes(file);
  b.insert(b.begin(), prefix);
  write_bytes(p, b);
}

void put32(std::vector<uint8_t>& b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void put64(std::vector<uint8_t>& b, uint64_t v) {
  for (int i = 0; i < 8; ++i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
}

// SPZ attribute streams for n splats: positions as 24-bit fixed point of a small helix, the other
// attributes a deterministic byte pattern (any byte values decode).
std::vector<std::vector<uint8_t>> spz_streams(uint32_t n, int version, int degree, int frac) {
  std::vector<std::vector<uint8_t>> s(degree > 0 ? 6 : 5);
  for (uint32_t i = 0; i < n; ++i) {
    const double p[3] = {0.5 * std::cos(0.7 * i), 0.05 * i - 0.5, 0.5 * std::sin(0.7 * i)};
    for (double c : p) {
      const int32_t v = static_cast<int32_t>(std::lround(c * (1 << frac)));
      for (int k = 0; k < 3; ++k) s[0].push_back(static_cast<uint8_t>(v >> (8 * k)));
    }
  }
  const size_t per[6] = {
      0, 1, 3, 3, version >= 3 ? 4u : 3u, 3 * static_cast<size_t>((degree + 1) * (degree + 1) - 1)};
  uint32_t x = 12345;
  for (size_t k = 1; k < s.size(); ++k)
    for (size_t i = 0; i < per[k] * n; ++i) {
      x = x * 1664525u + 1013904223u;
      s[k].push_back(static_cast<uint8_t>(x >> 24));
    }
  return s;
}

std::vector<uint8_t> spz_gzip(uint32_t n, int version, int degree) {
  const int frac = 12;
  std::vector<uint8_t> raw;
  put32(raw, 0x5053474e);
  put32(raw, static_cast<uint32_t>(version));
  put32(raw, n);
  raw.push_back(static_cast<uint8_t>(degree));
  raw.push_back(frac);
  raw.push_back(0);  // flags
  raw.push_back(0);  // reserved
  for (const auto& s : spz_streams(n, version, degree, frac)) raw.insert(raw.end(), s.begin(), s.end());
  z_stream zs{};
  if (deflateInit2(&zs, 9, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) throw IoError("deflateInit2");
  std::vector<uint8_t> out(deflateBound(&zs, raw.size()) + 64);
  zs.next_in = raw.data();
  zs.avail_in = static_cast<uInt>(raw.size());
  zs.next_out = out.data();
  zs.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  if (rc != Z_STREAM_END) throw IoError("deflate failed");
  return out;
}

std::vector<uint8_t> spz_v4(uint32_t n, int degree) {
  const int frac = 12;
  const auto streams = spz_streams(n, 4, degree, frac);
  std::vector<uint8_t> b;
  put32(b, 0x5053474e);
  put32(b, 4);
  put32(b, n);
  b.push_back(static_cast<uint8_t>(degree));
  b.push_back(frac);
  b.push_back(0);                                     // flags
  b.push_back(static_cast<uint8_t>(streams.size()));  // number of streams
  put32(b, 32);                                       // table of contents right after the header
  b.resize(32, 0);
  std::vector<std::vector<uint8_t>> frames;
  for (const auto& s : streams) {
    std::vector<uint8_t> f(ZSTD_compressBound(s.size()));
    const size_t z = ZSTD_compress(f.data(), f.size(), s.data(), s.size(), 19);
    if (ZSTD_isError(z)) throw IoError(std::string("ZSTD_compress: ") + ZSTD_getErrorName(z));
    f.resize(z);
    put64(b, f.size());
    put64(b, s.size());
    frames.push_back(std::move(f));
  }
  for (const auto& f : frames) b.insert(b.end(), f.begin(), f.end());
  return b;
}

// Cuts a binary PLY with fixed-size rows (no list properties) to its first keep[e] rows of each
// element, rewriting the counts in the header.
std::vector<uint8_t> cut_ply(const fs::path& path, const std::vector<size_t>& keep) {
  const std::vector<uint8_t> b = read_bytes(path);
  const std::string text(b.begin(), b.end());
  const size_t end = text.find("end_header\n");
  if (end == std::string::npos) throw FormatError("'" + path.string() + "': no end_header");
  std::istringstream header(text.substr(0, end));
  std::string line, out;
  std::vector<size_t> row_bytes, counts;
  while (std::getline(header, line)) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "element") {
      std::string name;
      size_t count = 0;
      ls >> name >> count;
      const size_t e = counts.size();
      const size_t k = e < keep.size() ? std::min(keep[e], count) : 0;
      counts.push_back(k);
      row_bytes.push_back(0);
      out += "element " + name + " " + std::to_string(k) + "\n";
      continue;
    }
    if (word == "property") {
      std::string type;
      ls >> type;
      if (type == "list") throw FormatError("'" + path.string() + "': list properties are not cut here");
      const size_t size = (type == "double" || type == "float64") ? 8
                          : (type == "float" || type == "float32" || type == "int" || type == "uint" ||
                             type == "int32" || type == "uint32")
                              ? 4
                          : (type == "short" || type == "ushort" || type == "int16" || type == "uint16") ? 2
                                                                                                         : 1;
      row_bytes.back() += size;
    }
    out += line + "\n";
  }
  out += "end_header\n";
  std::vector<uint8_t> result(out.begin(), out.end());
  size_t at = end + std::strlen("end_header\n");
  std::vector<size_t> full_counts;
  {  // the original counts, to skip the rows that are not kept
    std::istringstream again(text.substr(0, end));
    while (std::getline(again, line))
      if (line.rfind("element ", 0) == 0) full_counts.push_back(std::stoul(line.substr(line.rfind(' ') + 1)));
  }
  for (size_t e = 0; e < counts.size(); ++e) {
    const size_t take = counts[e] * row_bytes[e];
    if (at + take > b.size()) throw FormatError("'" + path.string() + "': shorter than its header says");
    result.insert(result.end(), b.begin() + static_cast<std::ptrdiff_t>(at),
                  b.begin() + static_cast<std::ptrdiff_t>(at + take));
    at += full_counts[e] * row_bytes[e];
  }
  return result;
}

// The first `faces` faces of an OBJ with the vertices they use, renumbered (UV and normal indices
// dropped).
std::vector<uint8_t> cut_obj(const fs::path& path, int faces) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> vertices;
  std::vector<std::vector<int>> kept;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) vertices.push_back(line);
    if (line.rfind("f ", 0) == 0 && static_cast<int>(kept.size()) < faces) {
      std::istringstream ls(line.substr(2));
      std::string corner;
      kept.emplace_back();
      while (ls >> corner) kept.back().push_back(std::stoi(corner));  // "12/7/3" → 12
    }
  }
  std::vector<int> renumber(vertices.size() + 1, 0);
  std::string out, face_lines;
  int next = 0;
  for (const auto& f : kept) {
    face_lines += "f";
    for (int v : f) {
      if (v < 1 || v > static_cast<int>(vertices.size()))
        throw FormatError("'" + path.string() + "': bad face");
      if (renumber[v] == 0) {
        renumber[v] = ++next;
        out += vertices[v - 1] + "\n";
      }
      face_lines += " " + std::to_string(renumber[v]);
    }
    face_lines += "\n";
  }
  out += face_lines;
  return {out.begin(), out.end()};
}

std::string base64(const std::vector<uint8_t>& b) {
  static const char* const kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < b.size(); i += 3) {
    const uint32_t v = uint32_t(b[i]) << 16 | (i + 1 < b.size() ? uint32_t(b[i + 1]) << 8 : 0) |
                       (i + 2 < b.size() ? uint32_t(b[i + 2]) : 0);
    out += kDigits[v >> 18];
    out += kDigits[(v >> 12) & 63];
    out += i + 1 < b.size() ? kDigits[(v >> 6) & 63] : '=';
    out += i + 2 < b.size() ? kDigits[v & 63] : '=';
  }
  return out;
}

// The fuzz target writes one file, so the .gltf seed carries its buffer as a data URI.
void embed_gltf_buffer(const fs::path& gltf) {
  const std::vector<uint8_t> b = read_bytes(gltf);
  std::string text(b.begin(), b.end());
  const std::string bin = gltf.stem().string() + ".bin";
  const size_t at = text.find("\"" + bin + "\"");
  if (at == std::string::npos) throw FormatError("'" + gltf.string() + "' does not name " + bin);
  text.replace(
      at, bin.size() + 2,
      "\"data:application/octet-stream;base64," + base64(read_bytes(gltf.parent_path() / bin)) + "\"");
  write_bytes(gltf, {text.begin(), text.end()});
}

// The tetrahedron as a big-endian binary PLY with a colour per vertex, a face list and a scalar after it
// (the shapes the element reader walks that the 3DGS layout does not have).
std::vector<uint8_t> binary_tet_ply() {
  const std::string head =
      "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nelement face 4\nproperty list uchar int vertex_indices\n"
      "property short flags\nend_header\n";
  std::vector<uint8_t> b(head.begin(), head.end());
  auto be = [&](uint32_t v, int bytes) {
    for (int i = bytes - 1; i >= 0; --i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
  };
  const float xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int v = 0; v < 4; ++v) {
    for (float c : xyz[v]) {
      uint32_t u;
      std::memcpy(&u, &c, 4);
      be(u, 4);
    }
    be(static_cast<uint32_t>(60 * v), 1);
  }
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (int f = 0; f < 4; ++f) {
    be(3, 1);
    for (int i : faces[f]) be(static_cast<uint32_t>(i), 4);
    be(static_cast<uint32_t>(f), 2);
  }
  return b;
}

TriMesh tetrahedron() {
  TriMesh m;
  m.name = "tet";
  m.vertices.resize(4, 3);
  m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.faces.resize(4, 3);
  m.faces << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  m.uvs.resize(4, 2);
  m.uvs << 0, 0, 1, 0, 0, 1, 1, 1;
  m.colors.resize(4, 4);
  m.colors << 1, 0, 0, 1, 0, 1, 0, 1, 0, 0, 1, 1, 1, 1, 1, 0.5f;
  return m;
}

Rig small_rig() {
  Image mask(48, 48, 1, 0);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 48; ++x)
      if ((x - 24) * (x - 24) + (y - 26) * (y - 26) < 15 * 15) *mask.pixel(x, y) = 255;
  OrbitParams camera;
  camera.width = 48;
  camera.height = 48;
  RigOptions options;
  options.mesh.max_area_px2 = 60.0;
  options.mesh.min_angle_deg = 25.0;
  Rig rig = build_rig(mask, {0.3, 0.1}, camera, {{18.0, 24.0}, {30.0, 30.0}}, options);
  rig.handles[0].translation = {3.0, -2.0};
  rig.handles[1].rotation = 0.2;
  return rig;
}

void make(const fs::path& root, const fs::path& shared) {
  const fs::path tmp = root / ".tmp";
  fs::create_directories(tmp);
  auto dir = [&](const char* target) {
    fs::create_directories(root / target);
    return root / target;
  };

  // Splat PLYs in all three encodings, with different SH degrees and normals.
  DemoOptions demo;
  demo.splat_count = 5;
  demo.sh_degree = 1;
  SplatCloud cloud = make_demo_splats(demo);
  write_splats_ply(dir("splat_ply") / "gen-le.ply", cloud, {PlyEncoding::kBinaryLittleEndian});
  demo.sh_degree = 0;
  const SplatCloud dc = make_demo_splats(demo);
  write_splats_ply(dir("splat_ply") / "gen-be.ply", dc, {PlyEncoding::kBinaryBigEndian});
  demo.splat_count = 2;
  demo.sh_degree = 3;
  write_splats_ply(dir("splat_ply") / "gen-ascii.ply", make_demo_splats(demo), {PlyEncoding::kAscii});
  demo.splat_count = 24;
  demo.sh_degree = 0;
  write_splats_dotsplat(dir("splat_dotsplat") / "gen-24.splat", make_demo_splats(demo));
  demo.splat_count = 6;
  demo.sh_degree = 1;
  write_splats_gltf(dir("splat_gltf") / "gen-sh1.glb", make_demo_splats(demo));

  write_bytes(dir("splat_spz") / "gen-v2.spz", spz_gzip(12, 2, 1));
  write_bytes(dir("splat_spz") / "gen-v3.spz", spz_gzip(12, 3, 0));
  write_bytes(dir("splat_spz") / "gen-v4.spz", spz_v4(12, 1));
  write_bytes(dir("splat_spz") / "gen-v4-dc.spz", spz_v4(8, 0));
  // SOG: the bundle (selector byte 0) and the folder's files, length-prefixed (selector 1), see
  // fuzz_splat_sog.cpp.
  for (int degree : {0, 3}) {
    DemoOptions sog_demo;
    sog_demo.splat_count = 20;
    sog_demo.sh_degree = degree;
    const SplatCloud sog_cloud = make_demo_splats(sog_demo);
    const std::string tag = "gen-deg" + std::to_string(degree);
    write_splats_sog(tmp / "s.sog", sog_cloud);
    std::vector<uint8_t> bundle{0};
    const std::vector<uint8_t> zip = read_bytes(tmp / "s.sog");
    bundle.insert(bundle.end(), zip.begin(), zip.end());
    write_bytes(dir("splat_sog") / (tag + ".sog.bin"), bundle);
    fs::remove_all(tmp / "sogdir");
    write_splats_sog(tmp / "sogdir" / "meta.json", sog_cloud);
    std::vector<uint8_t> folder{1};
    for (const char* name : {"meta.json", "means_l.webp", "means_u.webp", "quats.webp", "scales.webp",
                             "sh0.webp", "shN_centroids.webp", "shN_labels.webp"}) {
      const std::vector<uint8_t> b =
          fs::exists(tmp / "sogdir" / name) ? read_bytes(tmp / "sogdir" / name) : std::vector<uint8_t>{};
      const auto len = static_cast<uint32_t>(b.size());
      for (int k = 0; k < 4; ++k) folder.push_back(static_cast<uint8_t>(len >> (8 * k)));
      folder.insert(folder.end(), b.begin(), b.end());
    }
    write_bytes(dir("splat_sog") / (tag + ".folder.bin"), folder);
  }

  // .ksplat at each compression level (one with two sections and partial buckets), and a PLY with
  // extra properties, other elements and comments (kept by the reader).
  demo.splat_count = 6;
  for (int level = 0; level <= 2; ++level) {
    demo.sh_degree = level;
    const std::string bytes = test::encode_ksplat(
        make_demo_splats(demo),
        {.level = level, .sections = level == 1 ? 2 : 1, .bucket_capacity = 2, .spare = 1});
    std::ofstream(dir("splat_ksplat") / ("gen-l" + std::to_string(level) + ".ksplat"), std::ios::binary)
        << bytes;
  }
  demo.splat_count = 3;
  demo.sh_degree = 0;
  SplatCloud extras = make_demo_splats(demo);
  extras.extras.push_back({"label", "uchar", {1, 2, 3}});
  extras.ply_comments = {"comment seed", "obj_info seed"};
  extras.extra_elements.push_back({"camera",
                                   1,
                                   {{"fx", "float", ""}, {"ids", "int", "uchar"}},
                                   {0, 0, 0x80, 0x3f, 2, 1, 0, 0, 0, 2, 0, 0, 0}});
  extras.extra_elements_before = 1;
  write_splats_ply(dir("splat_ply") / "gen-extras.ply", extras);

  // Meshes: the selector byte picks the extension (see fuzz_mesh.cpp: ply obj off gltf glb).
  const std::vector<TriMesh> tet{tetrahedron()};
  const char* exts[] = {".ply", ".obj", ".off", ".gltf", ".glb"};
  for (uint8_t k = 0; k < 5; ++k) {
    const fs::path file = tmp / (std::string("tet") + exts[k]);
    write_meshes(file, tet);
    if (k == 3) embed_gltf_buffer(file);
    write_with_prefix(dir("mesh") / (std::string("gen-tet") + exts[k]), k, file);
  }
  write_with_prefix(dir("mesh") / "gen-splats.ply", 0, root / "splat_ply" / "gen-le.ply");

  // The skinned glTF reader (fuzz_gltf_skin.cpp, no selector byte): the demo character, coarse, as GLB
  // and as glTF with its buffer embedded (the writer embeds it).
  const Model character = make_demo_character({.mesh_resolution = 8});
  save_model(dir("gltf_skin") / "gen-character.glb", character);
  save_model(dir("gltf_skin") / "gen-character.gltf", character);

  // The PLY element reader shared by both (fuzz_ply_elements.cpp): the splat PLYs, the tetrahedron as
  // ASCII (assimp's writer) and as binary big endian with a face list.
  for (const char* f : {"gen-le.ply", "gen-be.ply", "gen-ascii.ply"})
    fs::copy_file(root / "splat_ply" / f, dir("ply_elements") / f, fs::copy_options::overwrite_existing);
  fs::copy_file(tmp / "tet.ply", dir("ply_elements") / "gen-tet-ascii.ply",
                fs::copy_options::overwrite_existing);
  write_bytes(dir("ply_elements") / "gen-tet-be.ply", binary_tet_ply());

  // Images: masks (grey) and references (RGB, RGBA) in the formats write_image knows; the selector
  // byte's low bit asks for the stored channels.
  Image grey(12, 10, 1), rgb(9, 7, 3), rgba(8, 8, 4);
  for (size_t i = 0; i < grey.data.size(); ++i) grey.data[i] = static_cast<uint8_t>(i * 37);
  for (size_t i = 0; i < rgb.data.size(); ++i) rgb.data[i] = static_cast<uint8_t>(i * 53);
  for (size_t i = 0; i < rgba.data.size(); ++i) rgba.data[i] = static_cast<uint8_t>(i * 29);
  const struct {
    const Image* image;
    const char* name;
    uint8_t keep;
  } images[] = {{&grey, "mask.png", 1},
                {&rgba, "rgba.png", 0},
                {&rgb, "rgb.jpg", 0},
                {&grey, "mask.bmp", 1},
                {&rgb, "rgb.tif", 1}};
  for (const auto& im : images) {
    const fs::path file = tmp / im.name;
    write_image(file, *im.image);
    write_with_prefix(dir("image") / (std::string("gen-") + im.name), im.keep, file);
  }

  // A rig, a project holding it, handle scripts.
  const Rig rig = small_rig();
  const std::string rig_json = rig_to_json(rig, "bun.ply");
  write_bytes(dir("rig") / "gen-rig.json", {rig_json.begin(), rig_json.end()});
  Project project;
  project.model_path = "demo";
  ProjectLayer layer;
  layer.name = "layer";
  layer.rig = rig;
  layer.depth.use_range = true;
  layer.depth.near = 2.5;
  layer.depth.far = 3.5;
  project.layers.push_back(layer);
  std::string json = project_to_json(project);
  write_bytes(dir("project") / "gen-one-layer.anamorph.json", {json.begin(), json.end()});
  project.layers.clear();
  project.blend = BlendMode::kVdg;
  json = project_to_json(project);
  write_bytes(dir("project") / "gen-empty-vdg.anamorph.json", {json.begin(), json.end()});
  const std::string scripts[] = {
      R"({"handles": [{"at": [100, 120], "translate": [5, -3], "rotate_deg": 10}, {"at": [300.5, 200]}]})",
      R"({"handles": [{"at": [0, 480], "rotate_deg": -45.5}, {"at": [640, 0], "translate": [1e3, 0]}]})",
      R"({"handles": []})"};
  for (size_t i = 0; i < std::size(scripts); ++i)
    write_bytes(dir("handle_script") / ("gen-" + std::to_string(i) + ".json"),
                {scripts[i].begin(), scripts[i].end()});

  // Cuts of the real files (their layouts: non-standard orders, chunked compressed PLY, OBJ with UVs).
  if (fs::is_directory(shared)) {
    write_bytes(dir("splat_ply") / "cut-pc_short.ply", cut_ply(shared / "splats/pc_short.ply", {3}));
    write_bytes(dir("splat_ply") / "cut-donut_fused.ply", cut_ply(shared / "splats/donut_fused.ply", {6}));
    write_bytes(dir("compressed_ply") / "cut-guitar.compressed.ply",
                cut_ply(shared / "splats/guitar.compressed.ply", {1, 256}));
    std::vector<uint8_t> obj = cut_obj(shared / "meshes/spot_triangulated.obj", 40);
    obj.insert(obj.begin(), 1);
    write_bytes(dir("mesh") / "cut-spot.obj", obj);
  } else {
    std::printf("fuzz_make_corpus: no %s, the cut-* seeds are left as they are\n", shared.string().c_str());
  }
  fs::remove_all(tmp);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: fuzz_make_corpus CORPUS_DIR [SHARED_DATA_DIR]\n");
    return 2;
  }
  try {
    make(argv[1], argc > 2 ? fs::path(argv[2]) : fs::path(argv[1]) / "../../../shared/data");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_make_corpus: %s\n", e.what());
    return 1;
  }
  return 0;
}
