// Shared by the Python module's files: a clip and time given from Python as a CharacterTime.
#pragma once

#include <optional>
#include <string>

#include "anamorph/apply/character_field.h"
#include "anamorph/model/model.h"
#include "convert.h"

namespace anamorph::python {

// clip None / "" = the rest pose. InputError for a clip on a model without a skeleton, an unknown clip
// (listing the clips), a non-finite time.
CharacterTime character_time(const Model& model, const std::optional<std::string>& clip, double time,
                             const std::string& what);

// Model.skeleton / clips / pose / pose_mesh / joint_transforms, Mesh.skin, SplatCloud.skin, anamorph.bind
// (after bind_models: it adds to those classes).
void bind_character(py::module_& m);

}  // namespace anamorph::python
