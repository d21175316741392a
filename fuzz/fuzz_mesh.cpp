// Fuzz target: the model loader's entry for meshes, load_model on a file with a mesh extension. The
// first byte picks the extension (.ply, .obj, .off, .gltf, .glb), the rest is the file. A .ply goes
// through the splat/mesh routing first, so corrupted splat PLYs that fall through to the mesh reader
// are covered too. Run with -timeout so that a hang is reported (scripts/fuzz.sh does).
#include "anamorph/io/model_io.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  if (size < 1) return 0;
  static const char* const kExtensions[] = {".ply", ".obj", ".off", ".gltf", ".glb"};
  const auto path = fuzz::write_temp(data + 1, size - 1, kExtensions[data[0] % 5]);
  fuzz::expect_clean("mesh", [&] {
    const Model model = load_model(path);
    if (model.has_splats()) fuzz::check_cloud("mesh", model.splats);
    for (const TriMesh& m : model.meshes) {
      if (!m.vertices.allFinite()) fuzz::fail("mesh", "a non-finite vertex was accepted");
      if (m.faces.size() > 0 && (m.faces.minCoeff() < 0 || m.faces.maxCoeff() >= m.vertices.rows()))
        fuzz::fail("mesh", "a face index out of range was accepted");
      if ((m.normals.rows() != 0 && m.normals.rows() != m.vertices.rows()) ||
          (m.uvs.rows() != 0 && m.uvs.rows() != m.vertices.rows()) ||
          (m.colors.rows() != 0 && m.colors.rows() != m.vertices.rows()))
        fuzz::fail("mesh", "per-vertex attributes of a different length");
    }
  });
  return 0;
}
