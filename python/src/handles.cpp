// Handle scripts from Python objects and the module's GL renderer (see handles.h).
#include "handles.h"

#include <pybind11/numpy.h>

#include <cmath>
#include <sstream>

#include "anamorph/core/error.h"
#include "convert.h"

namespace anamorph::python {

namespace {

// JSON text of a Python object (json.dumps; NumPy scalars and arrays through .tolist()).
std::string to_json(py::handle obj) {
  py::module_ json = py::module_::import("json");
  py::cpp_function numpy_default([](py::handle o) -> py::object {
    if (py::hasattr(o, "tolist")) return o.attr("tolist")();
    throw InputError("handles: a value of type " +
                     std::string(py::str(py::type::handle_of(o).attr("__name__"))) +
                     " is not a number, list or dict");
  });
  try {
    return json.attr("dumps")(obj, py::arg("allow_nan") = false, py::arg("default") = numpy_default)
        .cast<std::string>();
  } catch (py::error_already_set& e) {
    if (e.matches(PyExc_ValueError))
      throw InputError("handles: every value must be a finite number (NaN or infinity found)");
    throw;
  }
}

std::string number(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

}  // namespace

HandleScript handle_script(py::handle obj, int width, int height, const MirrorLineSource& auto_mirror_line) {
  std::string text;
  const bool listlike = py::isinstance<py::list>(obj) || py::isinstance<py::tuple>(obj);
  if (py::isinstance<py::dict>(obj)) {
    text = to_json(obj);
  } else if (listlike && (py::len(obj) == 0 || py::isinstance<py::dict>(obj[py::int_(0)]))) {
    py::dict d;
    d["handles"] = obj;
    text = to_json(d);
  } else {
    const FloatArray a = float_array(obj, "handles", {-1, -1}, "(N, 2), (N, 4) or (N, 5)");
    const py::ssize_t cols = a.shape(1);
    if (cols != 2 && cols != 4 && cols != 5)
      throw InputError(
          "handles: expected an array of shape (N, 2), (N, 4) or (N, 5) (x, y[, dx, dy[, rotate_deg]]), "
          "got " +
          std::to_string(cols) + " columns");
    std::ostringstream s;
    s << "{\"handles\": [";
    for (py::ssize_t i = 0; i < a.shape(0); ++i) {
      s << (i ? ", " : "") << "{\"at\": [" << number(a.at(i, 0)) << ", " << number(a.at(i, 1)) << "]";
      if (cols >= 4) s << ", \"translate\": [" << number(a.at(i, 2)) << ", " << number(a.at(i, 3)) << "]";
      if (cols == 5) s << ", \"rotate_deg\": " << number(a.at(i, 4));
      s << "}";
    }
    s << "]}";
    text = s.str();
  }
  return parse_handle_script(text, width, height, "handles", auto_mirror_line);
}

Gl& Gl::instance() {
  static Gl* gl = new Gl();  // never destroyed: GL teardown at interpreter exit is not needed
  return *gl;
}

GlLock Gl::lock() { return GlLock(*this, mutex_); }

GlLock::~GlLock() { gl_.release_current(); }

}  // namespace anamorph::python
