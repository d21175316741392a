// Rendering from Python through the library's EGL renderer: anamorph.render (a model, or a project's
// model as deformed at the view, as `anamorph render [-p]`) into an (H, W, 4) uint8 array, and
// anamorph.turntable into a video or a folder of PNGs, as `anamorph turntable`.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstring>
#include <variant>

#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/video_io.h"
#include "anamorph/model/framing.h"
#include "anamorph/view/deformed_renderer.h"
#include "convert.h"
#include "handles.h"
#include "project_session.h"

namespace anamorph::python {

namespace {

py::array_t<uint8_t> to_array(Image&& img) {
  auto* owned = new Image(std::move(img));
  py::capsule free_it(owned, [](void* p) { delete static_cast<Image*>(p); });
  return py::array_t<uint8_t>(
      {static_cast<py::ssize_t>(owned->height), static_cast<py::ssize_t>(owned->width),
       static_cast<py::ssize_t>(owned->channels)},
      owned->data.data(), free_it);
}

Image hconcat(const Image& a, const Image& b) {
  Image out(a.width + b.width, a.height, a.channels, 255);
  for (int y = 0; y < a.height; ++y) {
    std::memcpy(out.pixel(0, y), a.pixel(0, y), static_cast<size_t>(a.width) * a.channels);
    std::memcpy(out.pixel(a.width, y), b.pixel(0, y), static_cast<size_t>(b.width) * b.channels);
  }
  return out;
}

// What to draw: a plain model, or a model with a field (a project's, or one passed along).
struct Scene {
  std::shared_ptr<Model> model;
  std::shared_ptr<DeformationField> field;  // null: draw the model as it is
};

Scene scene_of(py::handle what, py::handle field) {
  Scene s;
  if (py::isinstance<PyProject>(what)) {
    const auto p = what.cast<std::shared_ptr<PyProject>>();
    s.model = p->model;
    s.field = p->field;
  } else if (py::isinstance<Model>(what)) {
    s.model = what.cast<std::shared_ptr<Model>>();
  } else {
    throw InputError("render: expected a Model or a Project, got " + describe(what));
  }
  if (!field.is_none()) {
    if (!py::isinstance<DeformationField>(field))
      throw InputError("field: expected a Field, got " + describe(field));
    s.field = field.cast<std::shared_ptr<DeformationField>>();
  }
  if (!s.model || s.model->empty()) throw InputError("render: the model is empty");
  return s;
}

}  // namespace

void bind_render(py::module_& m) {
  m.def(
      "read_image",
      [](const std::filesystem::path& path) {
        return to_array(without_gil([&] { return read_image(path, true); }));
      },
      py::arg("path"),
      "Reads an image file (PNG, JPEG, BMP, TIFF) as an (H, W, C) uint8 array, C = 1, 3 or 4 as stored "
      "(RGB order). Raises IoError / FormatError.");
  m.def(
      "write_image",
      [](const std::filesystem::path& path, py::handle image) {
        py::array a = py::array::ensure(image);
        if (!a || a.dtype().kind() != 'u' || a.dtype().itemsize() != 1)
          throw InputError("image: expected a uint8 array of shape (H, W), (H, W, 3) or (H, W, 4)");
        if (a.ndim() == 2) a = a.attr("reshape")(a.shape(0), a.shape(1), 1);
        if (a.ndim() != 3 || (a.shape(2) != 1 && a.shape(2) != 3 && a.shape(2) != 4))
          throw InputError("image: expected a uint8 array of shape (H, W), (H, W, 3) or (H, W, 4)");
        const auto u = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(a);
        Image img(static_cast<int>(u.shape(1)), static_cast<int>(u.shape(0)), static_cast<int>(u.shape(2)));
        if (img.data.empty()) throw InputError("image: the array is empty");
        std::memcpy(img.data.data(), u.data(), img.data.size());
        without_gil([&] {
          write_image(path, img);
          return 0;
        });
      },
      py::arg("path"), py::arg("image"),
      "Writes an (H, W[, C]) uint8 array as an image, atomically; the format follows the extension (.png, "
      ".jpg, .bmp, .tif).");
  m.def(
      "render",
      [](py::handle what, py::handle view, py::handle size, double fov, std::optional<double> radius,
         std::optional<OrbitParams> camera, py::handle background, py::handle depth_range, py::handle field,
         bool deformed, const std::string& field_path) {
        const Scene s = scene_of(what, field);
        const OrbitView v = to_view(view);
        RenderOptions ro;
        ro.background = to_color(background);
        if (!depth_range.is_none()) ro.depth_range = to_depth_range(depth_range).cast<float>();
        OrbitParams params;
        if (camera) {
          params = *camera;
        } else {
          const auto [w, h] = to_size(size);
          params = frame_model(*s.model, {.radius = radius, .fov_deg = fov, .width = w, .height = h});
        }
        const FieldPath path = parse_field_path(field_path, "field_path");
        Image img = without_gil([&] {
          Gl& gl = Gl::instance();
          auto lock = gl.lock();
          const Camera cam = make_orbit_camera(v, params);
          if (!s.field || !deformed) return gl.renderer().render(*s.model, cam, ro).rgba;
          // As `anamorph render -p`: the model uploaded once, deformed for the view (DeformedRenderer).
          return gl.deformed(*s.model, path)->render(*s.field, v, cam, ro).rgba;
        });
        return to_array(std::move(img));
      },
      py::arg("what"), py::arg("view"), py::kw_only(), py::arg("size") = py::make_tuple(800, 800),
      py::arg("fov") = 50.0, py::arg("radius") = py::none(), py::arg("camera") = py::none(),
      py::arg("background") = py::make_tuple(1.0, 1.0, 1.0), py::arg("depth_range") = py::none(),
      py::arg("field") = py::none(), py::arg("deformed") = true, py::arg("field_path") = "auto",
      R"doc(Renders a Model, or a Project's model as deformed by its layers at view (as `anamorph render
[-p]`), headless through EGL. Returns an (H, W, 4) uint8 array: RGB over `background`, A = coverage.
view (azimuth, polar) degrees; size (width, height) px; fov vertical field of view, degrees; radius
of the orbit (default frames the model) or an explicit camera (an OrbitCamera); depth_range (near,
far): only draw those camera depths; field: a Field to deform a Model with; deformed=False draws a
project's model undeformed; field_path "auto", "cpu" or "gpu" (where the field runs). Raises
InputError for bad arguments and Error when no GL context can be made.)doc");

  m.def(
      "turntable",
      [](const std::shared_ptr<PyProject>& p, const std::filesystem::path& out, int frames, double polar,
         double start, bool side_by_side, py::handle size, double fov, double fps,
         const std::string& field_path) {
        if (!p) throw InputError("turntable: project is None");
        if (frames < 1 || frames > 100000)
          throw InputError("frames must lie in [1, 100000], got " + std::to_string(frames));
        if (!(std::abs(polar) <= 90)) throw InputError("polar must lie in [-90, 90] degrees");
        const auto [w, h] = to_size(size);
        const FieldPath path = parse_field_path(field_path, "field_path");
        without_gil([&] {
          // The CLI's turntable (apps/cli/turntable.cpp): one upload, the field evaluated per frame.
          const OrbitParams params = frame_model(*p->model, {.fov_deg = fov, .width = w, .height = h});
          VideoWriter writer(out, fps);
          Gl& gl = Gl::instance();
          auto lock = gl.lock();
          const std::unique_ptr<DeformedRenderer> deformed = gl.deformed(*p->model, path);
          DeformedRenderer& dr = *deformed;
          for (int i = 0; i < frames; ++i) {
            const OrbitView v{wrap_angle(deg_to_rad(start + 360.0 * i / frames)), deg_to_rad(polar)};
            const Camera cam = make_orbit_camera(v, params);
            Image frame = dr.render(*p->field, v, cam).rgba;
            if (side_by_side) frame = hconcat(dr.render_rest(cam).rgba, frame);
            writer.add_frame(frame);
          }
          writer.finish();
          return 0;
        });
      },
      py::arg("project"), py::arg("path"), py::kw_only(), py::arg("frames") = 72, py::arg("polar") = 10.0,
      py::arg("start") = 0.0, py::arg("side_by_side") = false, py::arg("size") = py::make_tuple(400, 400),
      py::arg("fov") = 50.0, py::arg("fps") = 24.0, py::arg("field_path") = "auto",
      R"doc(Writes a camera orbit around the project's deformed model to path (.mp4, .gif, or a folder
ending in '/' for numbered PNGs), as `anamorph turntable`: frames over 360 degrees from azimuth
`start` at elevation `polar` (degrees), optionally beside the undeformed model; size per model, px.
The file appears only when complete.)doc");
}

}  // namespace anamorph::python
