// Fuzz target: project files (project_from_json, the parser under load_project). An accepted project
// must write and parse back to the same JSON, and the field built from it must evaluate to finite
// points at its layers' views and at an unrelated view (or refuse the project with InputError).
#include <string>
#include <vector>

#include "anamorph/project/project.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace anamorph;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_clean("project", [&] {
    const Project project = project_from_json(text, "fuzz project");
    const std::string json = project_to_json(project);
    if (project_to_json(project_from_json(json, "fuzz project (rewritten)")) != json)
      fuzz::fail("project", "write + parse does not give back the same project");
    const DeformationField field = build_field(project);
    std::vector<OrbitView> views{{0.3, -0.2}};
    for (const ProjectLayer& l : project.layers) views.push_back(l.rig.view);
    for (const OrbitView& v : views) {
      for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.3, -0.5, 0.2)}) {
        Eigen::Matrix3d jac;
        const Eigen::Vector3d q = field.evaluate_point(p, v, &jac);
        if (!q.allFinite() || !jac.allFinite())
          fuzz::fail("project", "the field of an accepted project is not finite");
      }
    }
  });
  return 0;
}
