// The `anamorph` Python module (pybind11): the library on NumPy arrays. One file per area (models,
// field, rigs, projects, rendering); this one declares the module and its exception types.
//
// Exceptions: the library's errors keep their messages (the CLI prints the same text after
// "anamorph: error: ") and become
//   anamorph.Error        (RuntimeError)  any other library error (e.g. no GL context could be made)
//   anamorph.InputError   (Error, ValueError)  a value out of its domain
//   anamorph.IoError      (Error, OSError)     a file could not be opened, read or written
//   anamorph.FormatError  (IoError)            a file was read but is malformed
#include <pybind11/pybind11.h>

#include "anamorph/core/error.h"
#include "anamorph/version.h"
#include "character.h"
#include "convert.h"

namespace anamorph::python {

namespace {
// The exception classes, made once at import (kept alive by the module that holds them).
PyObject* g_error = nullptr;
PyObject* g_input_error = nullptr;
PyObject* g_io_error = nullptr;
PyObject* g_format_error = nullptr;

PyObject* make_class(py::module_& m, const char* name, py::tuple bases, const char* doc) {
  py::dict ns;
  ns["__doc__"] = doc;
  ns["__module__"] = "anamorph";
  py::object cls =
      py::reinterpret_borrow<py::object>(reinterpret_cast<PyObject*>(&PyType_Type))(name, bases, ns);
  m.attr(name) = cls;
  return cls.release().ptr();
}
}  // namespace

void bind_errors(py::module_& m) {
  py::object runtime = py::reinterpret_borrow<py::object>(PyExc_RuntimeError);
  g_error = make_class(m, "Error", py::make_tuple(runtime),
                       "Base of the errors Anamorph reports (a RuntimeError).");
  py::handle err(g_error);
  g_input_error = make_class(m, "InputError", py::make_tuple(err, py::handle(PyExc_ValueError)),
                             "A value given to Anamorph is out of its domain (a ValueError).");
  g_io_error = make_class(m, "IoError", py::make_tuple(err, py::handle(PyExc_OSError)),
                          "A file could not be opened, read or written (an OSError).");
  g_format_error = make_class(m, "FormatError", py::make_tuple(py::handle(g_io_error)),
                              "A file was read but its content is malformed (an IoError, so an OSError).");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const FormatError& e) {
      PyErr_SetString(g_format_error, e.what());
    } catch (const IoError& e) {
      PyErr_SetString(g_io_error, e.what());
    } catch (const InputError& e) {
      PyErr_SetString(g_input_error, e.what());
    } catch (const Error& e) {
      PyErr_SetString(g_error, e.what());
    }
  });
}

}  // namespace anamorph::python

PYBIND11_MODULE(_anamorph, m) {
  using namespace anamorph::python;
  m.doc() =
      "Anamorph: view-dependent deformation of 3D Gaussian splats and meshes (the compiled core of "
      "the `anamorph` package; import `anamorph`).";
  m.attr("__version__") = ANAMORPH_VERSION;
  bind_errors(m);
  bind_models(m);
  bind_character(m);
  bind_field(m);
  bind_rigs(m);
  bind_projects(m);
  bind_render(m);
}
