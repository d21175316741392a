// Fuzz target: the skinned glTF reader (src/io/gltf_skin.cpp, tinygltf underneath), in memory: a file
// starting with the GLB magic is read as a GLB, anything else as glTF JSON; external files resolve
// nowhere. What it returns must hold together (faces and joints in range, parents first, weights
// summing to 1, keyframe times increasing), and posing it must run clean at a few times.
#include <cmath>
#include <cstring>

#include "anamorph/anim/skinning.h"
#include "fuzz_util.h"
#include "gltf_skin.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  fuzz::expect_clean("gltf_skin", [&] {
    const io_detail::SkinnedGltf s =
        io_detail::read_skinned_gltf_memory(data, size, binary, "fuzz.gltf", "/nonexistent-anamorph-fuzz");
    const Skeleton& sk = s.character.skeleton;
    const auto nj = static_cast<int>(sk.joints.size());
    if (sk.inverse_bind.size() != sk.joints.size()) fuzz::fail("gltf_skin", "inverse binds per joint");
    for (int j = 0; j < nj; ++j)
      if (sk.joints[static_cast<size_t>(j)].parent >= j) fuzz::fail("gltf_skin", "a parent after its child");
    for (const TriMesh& m : s.meshes) {
      if (!m.vertices.allFinite()) fuzz::fail("gltf_skin", "a non-finite vertex was accepted");
      if (m.faces.size() > 0 && (m.faces.minCoeff() < 0 || m.faces.maxCoeff() >= m.vertices.rows()))
        fuzz::fail("gltf_skin", "a face index out of range was accepted");
      if (m.skin.empty()) continue;
      if (m.skin.joints.rows() != m.vertices.rows())
        fuzz::fail("gltf_skin", "skin rows differ from vertices");
      if (m.skin.joints.minCoeff() < 0 || m.skin.joints.maxCoeff() >= nj)
        fuzz::fail("gltf_skin", "a joint index out of range was accepted");
      for (Eigen::Index v = 0; v < m.skin.weights.rows(); ++v)
        if (!(std::abs(m.skin.weights.row(v).cast<double>().sum() - 1.0) < 1e-4))
          fuzz::fail("gltf_skin", "weights not summing to 1 were accepted");
    }
    for (const Clip& c : s.character.clips)
      for (const ClipChannel& ch : c.channels) {
        if (ch.joint < 0 || ch.joint >= nj) fuzz::fail("gltf_skin", "a channel on a missing joint");
        for (size_t k = 1; k < ch.times.size(); ++k)
          if (!(ch.times[k] > ch.times[k - 1])) fuzz::fail("gltf_skin", "keyframe times not increasing");
        const size_t per = (ch.interpolation == ClipInterpolation::kCubicSpline ? 3u : 1u) *
                           static_cast<size_t>(ch.components());
        if (ch.values.size() != ch.times.size() * per) fuzz::fail("gltf_skin", "values per key");
      }
    const Clip* clip = s.character.clips.empty() ? nullptr : &s.character.clips[0];
    const double d = clip ? clip->duration() : 0.0;
    for (double t : {0.0, 0.37 * d, d})
      for (const TriMesh& m : s.meshes) (void)pose_mesh(m, s.character, clip, t);
  });
  return 0;
}
