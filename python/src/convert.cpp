// Argument conversions of the `anamorph` module (see convert.h).
#include "convert.h"

#include <cmath>
#include <cstdint>
#include <sstream>

#include "anamorph/core/error.h"

namespace anamorph::python {

namespace {

std::string shape_of(const py::array& a) {
  std::ostringstream s;
  s << '(';
  for (py::ssize_t d = 0; d < a.ndim(); ++d) s << (d ? ", " : "") << a.shape(d);
  if (a.ndim() == 1) s << ',';
  s << ')';
  return s.str();
}

py::array as_array(py::handle obj, const std::string& what) {
  if (obj.is_none()) throw InputError(what + ": expected an array, got None");
  try {
    return py::array::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  throw InputError(what + ": expected an array, got " +
                   std::string(py::str(py::type::handle_of(obj).attr("__name__"))));
}

void check_shape(const py::array& a, const std::string& what, const std::vector<py::ssize_t>& shape,
                 const std::string& shape_text) {
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t d = 0; ok && d < shape.size(); ++d)
    ok = shape[d] < 0 || a.shape(static_cast<py::ssize_t>(d)) == shape[d];
  if (!ok)
    throw InputError(what + ": expected an array of shape " + shape_text + ", got shape " + shape_of(a));
}

}  // namespace

FloatArray float_array(py::handle obj, const std::string& what, const std::vector<py::ssize_t>& shape,
                       const std::string& shape_text, bool finite) {
  py::array a = as_array(obj, what);
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw InputError(what + ": expected an array of real numbers (float32 or float64), got dtype " +
                     std::string(py::str(a.dtype())));
  check_shape(a, what, shape, shape_text);
  if (kind == 'f' && a.dtype().itemsize() > 4) {
    // float64 → float32: values beyond float's range would become infinities silently.
    auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    const double* p = d.data();
    for (py::ssize_t i = 0; i < d.size(); ++i)
      if (std::isfinite(p[i]) && std::abs(p[i]) > 3.4028234663852886e38)
        throw InputError(what + ": value " + std::to_string(p[i]) + " does not fit in float32");
  }
  FloatArray f = FloatArray::ensure(a);
  if (!f) throw py::error_already_set();
  if (finite && f.size() > 0) {
    const float* p = f.data();
    const py::ssize_t n = f.size(), row = a.ndim() > 0 && a.shape(0) > 0 ? n / a.shape(0) : 1;
    for (py::ssize_t i = 0; i < n; ++i)
      if (!std::isfinite(p[i]))
        throw InputError(what + ": row " + std::to_string(i / row) + " is not finite (" +
                         std::to_string(p[i]) + ")");
  }
  return f;
}

IntArray int_array(py::handle obj, const std::string& what, const std::vector<py::ssize_t>& shape,
                   const std::string& shape_text) {
  py::array a = as_array(obj, what);
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u')
    throw InputError(what + ": expected an array of integers, got dtype " + std::string(py::str(a.dtype())));
  check_shape(a, what, shape, shape_text);
  auto wide = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  const int64_t* p = wide.data();
  for (py::ssize_t i = 0; i < wide.size(); ++i)
    if (p[i] < INT32_MIN || p[i] > INT32_MAX)
      throw InputError(what + ": value " + std::to_string(p[i]) + " does not fit in int32");
  return IntArray::ensure(a);
}

namespace {
std::vector<double> numbers(py::handle obj, size_t count, const std::string& what,
                            const std::string& expected) {
  std::vector<double> out;
  bool ok =
      !obj.is_none() && !py::isinstance<py::str>(obj) && py::hasattr(obj, "__len__") && py::len(obj) == count;
  if (ok) {
    for (py::handle item : obj) {
      if (py::isinstance<py::bool_>(item) ||
          !(py::isinstance<py::int_>(item) || py::isinstance<py::float_>(item) ||
            py::hasattr(item, "__float__"))) {
        ok = false;
        break;
      }
      const double v = item.cast<double>();
      if (!std::isfinite(v)) {
        ok = false;
        break;
      }
      out.push_back(v);
    }
  }
  if (!ok) throw InputError(what + ": expected " + expected + ", got " + describe(obj));
  return out;
}
}  // namespace

OrbitView to_view(py::handle obj, const std::string& what) {
  const auto v = numbers(obj, 2, what, "(azimuth, polar) in degrees, e.g. (30, 10)");
  if (std::abs(v[1]) > 90.0)
    throw InputError(what + ": polar angle (elevation) must lie in [-90, 90] degrees, got " +
                     std::to_string(v[1]));
  return {wrap_angle(deg_to_rad(v[0])), deg_to_rad(v[1])};
}

Eigen::Vector3d to_point(py::handle obj, const std::string& what) {
  const auto v = numbers(obj, 3, what, "(x, y, z), finite numbers");
  return {v[0], v[1], v[2]};
}

py::tuple from_view(const OrbitView& v) { return py::make_tuple(rad_to_deg(v.azimuth), rad_to_deg(v.polar)); }

std::pair<int, int> to_size(py::handle obj, const std::string& what) {
  const auto v = numbers(obj, 2, what, "(width, height) in pixels, e.g. (800, 600)");
  for (double d : v)
    if (d < 1 || d > 16384 || d != std::floor(d))
      throw InputError(what + ": image size must be whole numbers in [1, 16384], got " + describe(obj));
  return {static_cast<int>(v[0]), static_cast<int>(v[1])};
}

Eigen::Vector2d to_pair(py::handle obj, const std::string& what, const std::string& expected) {
  const auto v = numbers(obj, 2, what, expected);
  return {v[0], v[1]};
}

Eigen::Vector2d to_depth_range(py::handle obj, const std::string& what) {
  const auto v = numbers(obj, 2, what, "(near, far) camera depths, e.g. (1.5, 3)");
  if (!(v[0] >= 0 && v[0] < v[1])) throw InputError(what + ": need 0 <= near < far, got " + describe(obj));
  return {v[0], v[1]};
}

Eigen::Vector3f to_color(py::handle obj, const std::string& what) {
  const auto v = numbers(obj, 3, what, "(r, g, b) in 0..1 or 0..255");
  const bool bytes = v[0] > 1 || v[1] > 1 || v[2] > 1;
  Eigen::Vector3f c;
  for (int i = 0; i < 3; ++i) {
    if (v[i] < 0 || v[i] > 255) throw InputError(what + ": colour components must lie in 0..255");
    c[i] = static_cast<float>(bytes ? v[i] / 255.0 : v[i]);
  }
  return c;
}

py::array float_view(float* data, py::ssize_t rows, py::ssize_t cols, py::handle owner) {
  // An empty Eigen matrix has no storage to view: a fresh empty array of the same shape.
  if (data == nullptr || rows == 0)
    return cols == 0 ? py::array_t<float>(std::vector<py::ssize_t>{rows})
                     : py::array_t<float>(std::vector<py::ssize_t>{rows, cols});
  if (cols == 0) return py::array_t<float>({rows}, {static_cast<py::ssize_t>(sizeof(float))}, data, owner);
  return py::array_t<float>(
      {rows, cols}, {static_cast<py::ssize_t>(cols * sizeof(float)), static_cast<py::ssize_t>(sizeof(float))},
      data, owner);
}

void warn(const std::string& message) {
  if (PyErr_WarnEx(PyExc_UserWarning, message.c_str(), 1) != 0) throw py::error_already_set();
}

std::string describe(py::handle obj) {
  try {
    std::string r = py::repr(obj);
    if (r.size() > 80) r = r.substr(0, 77) + "...";
    return r;
  } catch (const py::error_already_set&) {
    return "an object";
  }
}

}  // namespace anamorph::python
