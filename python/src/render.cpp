// Rendering from Python through the library's EGL renderer: anamorph.render (a model, or a project's
// model as deformed at the view, as `anamorph render [-p]`) into an (H, W, 4) uint8 array, and
// anamorph.turntable into a video or a folder of PNGs, as `anamorph turntable`; anamorph.shot along a
// camera path, as `anamorph shot` (project/shot.h), into arrays or files.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstring>
#include <variant>

#include "anamorph/apply/character_field.h"
#include "anamorph/core/error.h"
#include "anamorph/io/image_io.h"
#include "anamorph/io/video_io.h"
#include "anamorph/model/framing.h"
#include "anamorph/project/project.h"
#include "anamorph/project/shot.h"
#include "anamorph/view/deformed_renderer.h"
#include "character.h"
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
  std::shared_ptr<PyProject> project;  // when `what` is a project
  std::shared_ptr<Model> model;
  std::shared_ptr<DeformationField> field;  // null: draw the model as it is
};

Scene scene_of(py::handle what, py::handle field) {
  Scene s;
  if (py::isinstance<PyProject>(what)) {
    const auto p = what.cast<std::shared_ptr<PyProject>>();
    s.project = p;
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
         bool deformed, const std::string& field_path, const std::optional<std::string>& clip, double time) {
        const Scene s = scene_of(what, field);
        const CharacterTime now = character_time(*s.model, clip, time, "render");
        // A skinned model: the character field (a project's layers with their poses and anchors, a Field's
        // layers in the rest pose, or none), posed at `now` and drawn still, as `anamorph render --clip
        // --time`.
        std::unique_ptr<CharacterField> character;
        if (!s.model->character.empty()) {
          DeformationField f = s.field && deformed ? *s.field : DeformationField{};
          std::vector<LayerBinding> bindings(f.layer_count());
          if (s.project && deformed) bindings = layer_bindings(s.project->project, s.model->character);
          character = std::make_unique<CharacterField>(f, s.model->character, std::move(bindings));
        }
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
          if (character)
            return gl.renderer()
                .render(deform_character_model(*character, FieldView(v, cam.eye()), now, *s.model), cam, ro)
                .rgba;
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
      py::arg("clip") = py::none(), py::arg("time") = 0.0,
      R"doc(Renders a Model, or a Project's model as deformed by its layers at view (as `anamorph render
[-p]`), headless through EGL. A skinned model is drawn posed at `time` (s) of `clip` (None: the rest
pose), each layer at its own pose and anchor (as `--clip --time`; on the CPU). Returns an (H, W, 4) uint8 array: RGB over `background`, A = coverage.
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

  m.def(
      "shot",
      [](const std::shared_ptr<PyProject>& p, const std::filesystem::path& path_file, py::handle frames,
         py::handle size, std::optional<std::filesystem::path> out, std::optional<double> fps,
         bool side_by_side, const std::string& field_path) -> py::object {
        if (!p) throw InputError("shot: project is None");
        ShotPathOptions po{.up = p->project.up, .fps = fps};
        if (!size.is_none()) std::tie(po.width, po.height) = to_size(size);
        std::string range_text;
        if (!frames.is_none()) {
          const auto [a, b] = frames.cast<std::pair<int, int>>();
          range_text = std::to_string(a) + ":" + std::to_string(b);
          if (a < 0 || b < 0)
            throw InputError("frames (" + range_text + ") must be non-negative frame numbers");
        }
        const FieldPath fp = parse_field_path(field_path, "field_path");
        if (out) video_kind_for(*out);
        std::vector<Image> images = without_gil([&] {
          const ShotSetup setup = read_shot_path(path_file, *p->model, po);
          const int count = setup.path.frame_count();
          const FrameRange range = parse_frame_range(range_text, count, "frames");
          const std::vector<ShotFrame> shot =
              shot_frames(setup.path, range, setup.width, setup.height, setup.framed.target);
          // The CLI's shot (apps/cli/cmd_shot.cpp): one upload, the field evaluated per frame.
          std::vector<Image> result;
          std::unique_ptr<VideoWriter> writer;
          const bool folder = out && video_kind_for(*out) == VideoKind::kFolder;
          if (folder) {
            std::error_code ec;
            std::filesystem::create_directories(*out, ec);
            if (ec) throw IoError("cannot create folder '" + out->string() + "'");
          } else if (out) {
            writer = std::make_unique<VideoWriter>(*out, setup.path.fps);
          }
          Gl& gl = Gl::instance();
          auto lock = gl.lock();
          DeformedRenderer dr(gl.renderer());
          dr.set_field_path(fp);
          dr.set_model(*p->model);
          for (const ShotFrame& f : shot) {
            Image image = dr.render(*p->field, f.view, f.camera).rgba;
            if (side_by_side) image = hconcat(dr.render_rest(f.camera).rgba, image);
            if (folder)
              write_image(shot_frame_file(out->string(), "frame", f.number, ".png", shot_frame_digits(count)),
                          image);
            else if (writer)
              writer->add_frame(image);
            else
              result.push_back(std::move(image));
          }
          if (writer) writer->finish();
          return result;
        });
        if (out) return py::none();
        py::list list;
        for (Image& im : images) list.append(to_array(std::move(im)));
        return list;
      },
      py::arg("project"), py::arg("path"), py::kw_only(), py::arg("frames") = py::none(),
      py::arg("size") = py::none(), py::arg("out") = py::none(), py::arg("fps") = py::none(),
      py::arg("side_by_side") = false, py::arg("field_path") = "auto",
      R"doc(Renders the project's deformed model along a camera path, as `anamorph shot` (our keyframe
file, nerfstudio camera_path.json, SuperSplat settings.json / document.json, or a .gltf/.glb camera
animation; docs/shots.md), the field evaluated for every frame's camera. frames (first, last): an
inclusive range of the shot's own frame numbers (default all); size (width, height) px (default the
path's render size, else 400x400); fps resamples the path. Returns a list of (H, W, 4) uint8 arrays,
one per frame in order, or writes them to out (.mp4, .gif, or a folder ending in '/' of
frame_NNNN.png named by the shot's frame numbers) and returns None.)doc");
}

}  // namespace anamorph::python
