// A project as the Python module holds it: the file's content, its model (Y-up) and its field,
// rebuilt after each change to the layers (shared by projects.cpp and render.cpp).
#pragma once

#include <memory>
#include <string>

#include "anamorph/field/deformation_field.h"
#include "anamorph/io/model_io.h"
#include "anamorph/model/model.h"
#include "anamorph/project/project.h"

namespace anamorph::python {

struct PyProject {
  std::string path;  // where it is saved ("" never: create() takes one)
  Project project;
  std::shared_ptr<Model> model;             // the undeformed model, Y-up
  std::shared_ptr<DeformationField> field;  // a new one after each change (held ones stay valid)
  ModelReadInfo read_info;

  void rebuild();
  static std::shared_ptr<PyProject> open(const std::string& path, const std::string& model_override);
};

}  // namespace anamorph::python
