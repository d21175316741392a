// Conversions between Python objects and the library's types for the `anamorph` module: NumPy arrays
// checked for shape, dtype and finiteness (with messages naming the argument), views and sizes given
// in degrees and pixels as on the command line, and the GIL-free call helper.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "anamorph/core/camera.h"
#include "anamorph/core/image.h"
#include "anamorph/model/model.h"

namespace anamorph::python {

namespace py = pybind11;

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;

// `obj` (an ndarray or anything np.asarray takes) as a C-contiguous float32 array, without a copy
// when it already is one. `shape` gives each dimension's size, −1 for any; `shape_text` is how the
// message writes it, e.g. "(N, 3)". Throws InputError naming `what` for a dtype that is not a real
// number (bool, complex, object, strings), the wrong number of dimensions or sizes, and, with
// `finite`, for the first row holding a NaN or an infinity.
FloatArray float_array(py::handle obj, const std::string& what, const std::vector<py::ssize_t>& shape,
                       const std::string& shape_text, bool finite = true);
// The same for integer arrays (int32; values outside int32 are an error).
IntArray int_array(py::handle obj, const std::string& what, const std::vector<py::ssize_t>& shape,
                   const std::string& shape_text);

// A view (azimuth, polar) in DEGREES, polar the elevation in [−90, 90] (the CLI's --view), as an
// OrbitView in radians. Throws InputError naming `what`.
OrbitView to_view(py::handle obj, const std::string& what = "view");
// A point (x, y, z) of three finite numbers, in double precision. Throws InputError naming `what`.
Eigen::Vector3d to_point(py::handle obj, const std::string& what);
// (azimuth, polar) in degrees of an OrbitView.
py::tuple from_view(const OrbitView& v);
// (width, height) in px, whole numbers in [1, 16384] (the CLI's --size). Throws InputError.
std::pair<int, int> to_size(py::handle obj, const std::string& what = "size");
// A pair of finite numbers (e.g. widths in degrees); InputError naming `what` and `expected`.
Eigen::Vector2d to_pair(py::handle obj, const std::string& what, const std::string& expected);
// (near, far) camera depths with 0 ≤ near < far (the CLI's --depth-range); InputError.
Eigen::Vector2d to_depth_range(py::handle obj, const std::string& what = "depth_range");
// (r, g, b) in [0, 1], or 0..255 when a component exceeds 1 (the CLI's --background).
Eigen::Vector3f to_color(py::handle obj, const std::string& what = "background");

// A read-only or writable NumPy view of `rows × cols` floats at `data` (row stride cols), kept alive
// by `owner`. cols = 0 gives a 1-D array.
py::array float_view(float* data, py::ssize_t rows, py::ssize_t cols, py::handle owner);

// Issues a Python UserWarning (`warnings.warn`) with `message`.
void warn(const std::string& message);

// A coverage mask (H, W) (uint8 0..255, bool, or floats in [0, 1]; an (H, W, 4) render's alpha) as a
// one-channel Image; sets width and height. Throws InputError naming "mask" for other shapes, dtypes
// and values (python/src/rigs.cpp).
Image mask_image(py::handle obj, int* width, int* height);

// The built-in or file model a Python argument names, for messages.
std::string describe(py::handle obj);

// Calls f() with the GIL released (long calls: file I/O, the field, rigs, rendering).
template <typename F>
auto without_gil(F&& f) {
  py::gil_scoped_release release;
  return f();
}

// Registration of each area, called from module.cpp.
void bind_errors(py::module_& m);
void bind_models(py::module_& m);
void bind_field(py::module_& m);
void bind_rigs(py::module_& m);
void bind_projects(py::module_& m);
void bind_render(py::module_& m);

}  // namespace anamorph::python
