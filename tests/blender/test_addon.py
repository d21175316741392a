"""The Blender add-on end to end, headless:

    blender -b --factory-startup --python-exit-code 1 -P tests/blender/test_addon.py -- \
        --cli build/apps/cli/anamorph --pythonpath build/python --addon-dir blender --work DIR

A demo-mesh project with one edit (the ears pulled apart at view 0,10) is made with the CLI and imported;
the scene camera orbits the model over 3 frames (views -30,5 / 0,10 / 35,20 about a target that is not
the layer's), and Cycles renders the animation. Each frame's silhouette (alpha > 0.5) matches
`anamorph render -p` from the same camera (XOR over union <= 0.02); at the key view the undeformed
render (the object's toggle off) matches the CLI's undeformed one and differs from the deformed one.
The camera path exports as Anamorph keyframes and as a nerfstudio camera_path.json holding the orbit
cameras; disabling the add-on gives back the original vertex positions bit for bit.

Exit 77 (skipped) when the CLI or the Python module is missing, except with ANAMORPH_REQUIRE_ALL=1.
"""

import argparse
import json
import math
import os
import subprocess
import sys

import bpy
import numpy as np

ADDON = "anamorph_blender"
SIZE = 96
FOV = 40.0
VIEWS = [(-30.0, 5.0), (0.0, 10.0), (35.0, 20.0)]  # frames 1, 2, 3; frame 2 is the layer's key view
KEY_FRAME = 2
# The README's first edit at the front view on a 400x400 rig (pixel positions of the demo's ears).
EARS = {"handles": [
    {"at": [162, 51], "translate": [-40, -30]},
    {"at": [238, 51], "translate": [40, -30]},
    {"at": [200, 285]},
    {"at": [168, 349]},
    {"at": [232, 349]},
    {"at": [200, 210]},
]}


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="test_addon.py")
    p.add_argument("--cli", default="")
    p.add_argument("--pythonpath", default="")
    p.add_argument("--addon-dir", required=True)
    p.add_argument("--work", required=True)
    return p.parse_args(argv)


def skip(why):
    if os.environ.get("ANAMORPH_REQUIRE_ALL") == "1":
        print(f"blender_addon: FAIL: {why} (ANAMORPH_REQUIRE_ALL=1)", flush=True)
        sys.exit(1)
    print(f"blender_addon: SKIP: {why}", flush=True)
    sys.exit(77)


failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def run(cli, *args):
    r = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"anamorph {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr.strip()}")
    return r


def silhouette(am, path, rgba):
    image = np.asarray(am.read_image(path))
    if image.ndim == 2:
        channel = image
    elif rgba:
        channel = image[..., 3]
    else:
        channel = image[..., 0]
    return channel > 127


def xor_over_union(a, b):
    union = np.logical_or(a, b).sum()
    return float(np.logical_xor(a, b).sum()) / float(max(union, 1))


def orbit_eye(target, radius, view):
    az, polar = math.radians(view[0]), math.radians(view[1])
    return np.asarray(target) + radius * np.array(
        [math.cos(polar) * math.sin(az), math.sin(polar), math.cos(polar) * math.cos(az)])


def main():
    args = parse_args()
    work = os.path.abspath(args.work)
    os.makedirs(work, exist_ok=True)
    if not args.cli or not os.path.exists(args.cli):
        skip(f"the anamorph CLI is not built ({args.cli or '--cli not given'})")
    if args.pythonpath:
        os.environ["ANAMORPH_PYTHONPATH"] = os.path.abspath(args.pythonpath)
        sys.path.insert(0, os.path.abspath(args.pythonpath))
    try:
        import anamorph as am
    except ImportError as e:
        skip(f"the anamorph Python module is not importable in Blender's Python {sys.version.split()[0]} ({e})")

    # The project, made with the CLI.
    project_path = os.path.join(work, "p.anamorph.json")
    handles = os.path.join(work, "h.json")
    with open(handles, "w") as f:
        json.dump(EARS, f)
    run(args.cli, "new", "demo-mesh", "-o", project_path)
    run(args.cli, "edit", project_path, "--add-layer", "--view", "0,10", "--size", "400x400", "--width", "20,20",
        "--handles", handles)
    project = am.Project.open(project_path)
    check(len(project) == 1 and len(project.model.meshes) == 1, "the CLI made a demo-mesh project with one layer")

    # The add-on registers.
    sys.path.insert(0, os.path.abspath(args.addon_dir))
    import addon_utils
    addon_utils.enable(ADDON, default_set=True, handle_error=None)
    check(ADDON in bpy.context.preferences.addons, "the add-on is enabled")
    check(hasattr(bpy.types, "ANAMORPH_OT_import_project") and hasattr(bpy.types.Object, "anamorph"),
          "its operators and the object settings are registered")
    from anamorph_blender import core

    scene = bpy.context.scene
    for obj in list(scene.objects):
        if obj.type == "MESH":
            bpy.data.objects.remove(obj)
    camera = scene.camera
    check(camera is not None, "the factory scene has a camera")

    # The import: the model's vertices, converted to Blender's axes once, kept as the rest attribute.
    result = bpy.ops.anamorph.import_project(filepath=project_path)
    check(result == {"FINISHED"}, f"import_project: {result}")
    obj = bpy.context.active_object
    mesh = obj.data
    model_mesh = project.model.meshes[0]
    rest_b = core.to_blender(np.asarray(model_mesh.vertices, dtype=np.float32))
    check(len(mesh.vertices) == len(rest_b) and len(mesh.polygons) == len(model_mesh.faces),
          f"the object has the model's {len(rest_b)} vertices and {len(model_mesh.faces)} triangles")
    loops = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", loops)
    check(np.array_equal(loops.reshape(-1, 3), np.asarray(model_mesh.faces)), "its faces are the model's")
    stored = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["anamorph_rest"].data.foreach_get("vector", stored)
    check(np.array_equal(stored.reshape(-1, 3), rest_b), "the rest positions are stored exactly")
    check(os.path.samefile(obj.anamorph.project_path, project_path), "the object holds the project's path")

    # Bad input is one error naming the file; nothing is added to the scene.
    splats_path = os.path.join(work, "splats.anamorph.json")
    run(args.cli, "new", "demo:2000", "-o", splats_path)
    objects_before = len(bpy.data.objects)
    for bad, words in [(splats_path, ["splats.anamorph.json", "no mesh", "splats"]),
                       (os.path.join(work, "missing.anamorph.json"), ["missing.anamorph.json"])]:
        try:
            bpy.ops.anamorph.import_project(filepath=bad)
            message = ""
        except RuntimeError as e:
            message = str(e)
        check(all(w in message for w in words) and len(bpy.data.objects) == objects_before,
              f"importing {os.path.basename(bad)} is refused: {message.strip()}")

    # The camera: an orbit about a target that is not the layer's, keyed on frames 1..3.
    framing = am.frame(project.model, size=(SIZE, SIZE), fov=FOV)
    target = np.asarray(project.model.bounds[0], dtype=np.float64) * 0.25 + \
        np.asarray(project.model.bounds[1], dtype=np.float64) * 0.75
    radius = float(framing.radius) * 1.1
    cam = camera.data
    cam.type = "PERSP"
    cam.sensor_fit = "VERTICAL"
    cam.lens = cam.sensor_height / (2.0 * math.tan(math.radians(FOV) / 2.0))
    cam.shift_x = cam.shift_y = 0.0
    cam.clip_start = 0.01
    cam.clip_end = 1000.0
    from mathutils import Vector
    camera.rotation_mode = "QUATERNION"
    for frame, view in enumerate(VIEWS, start=1):
        eye = orbit_eye(target, radius, view)
        camera.location = Vector(core.to_blender(eye))
        camera.rotation_quaternion = Vector(core.to_blender(target - eye)).to_track_quat("-Z", "Y")
        camera.keyframe_insert("location", frame=frame)
        camera.keyframe_insert("rotation_quaternion", frame=frame)
    scene.frame_start, scene.frame_end = 1, len(VIEWS)
    scene.render.fps, scene.render.fps_base = 24, 1.0

    # The per-frame field: what the handler writes is the field at the camera's eye and view.
    scene.frame_set(KEY_FRAME)
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    expected = project.field.evaluate(np.asarray(model_mesh.vertices, dtype=np.float32), VIEWS[KEY_FRAME - 1],
                                      jacobians=False, eye=orbit_eye(target, radius, VIEWS[KEY_FRAME - 1]))
    moved = float(np.abs(co.reshape(-1, 3) - rest_b).max())
    err = float(np.abs(co.reshape(-1, 3) - core.to_blender(expected)).max())
    check(moved > 1e-2, f"at the key view the vertices moved (by up to {moved:.4f})")
    check(err < 1e-4, f"and to the field's positions for the orbit camera (max error {err:.2e})")

    # A camera moved by hand (no frame change): the scene update deforms for it, as in the viewport.
    moved_view = (20.0, 0.0)
    eye = orbit_eye(target, radius, moved_view)
    saved = camera.location.copy(), camera.rotation_quaternion.copy()
    camera.location = Vector(core.to_blender(eye))
    camera.rotation_quaternion = Vector(core.to_blender(target - eye)).to_track_quat("-Z", "Y")
    bpy.context.view_layer.update()
    mesh.vertices.foreach_get("co", co)
    expected = project.field.evaluate(np.asarray(model_mesh.vertices, dtype=np.float32), moved_view,
                                      jacobians=False, eye=eye)
    err = float(np.abs(co.reshape(-1, 3) - core.to_blender(expected)).max())
    check(err < 1e-4, f"a camera moved without a frame change deforms the mesh for it (max error {err:.2e})")
    camera.location, camera.rotation_quaternion = saved
    scene.frame_set(1)

    # Cycles, CPU, a few samples: the animation rendered through the frame handlers.
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 0
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 1.0
    scene.render.film_transparent = True
    scene.render.resolution_x = scene.render.resolution_y = SIZE
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.use_persistent_data = False
    scene.render.filepath = os.path.join(work, "frame_####")
    bpy.ops.render.render(animation=True)

    t = ",".join(repr(float(v)) for v in target)
    for frame, view in enumerate(VIEWS, start=1):
        cli_png, cli_mask = os.path.join(work, f"cli_{frame}.png"), os.path.join(work, f"cli_{frame}_mask.png")
        run(args.cli, "render", "demo-mesh", "-p", project_path, "--view", f"{view[0]},{view[1]}", "--radius",
            repr(radius), "--target", t, "--fov", FOV, "--size", f"{SIZE}x{SIZE}", "--field", "cpu",
            "-o", cli_png, "--mask", cli_mask)
        ours = silhouette(am, os.path.join(work, f"frame_{frame:04d}.png"), rgba=True)
        theirs = silhouette(am, cli_mask, rgba=False)
        e = xor_over_union(ours, theirs)
        check(ours.sum() > 200 and e <= 0.02,
              f"frame {frame} (view {view}): Cycles' silhouette matches `anamorph render -p` "
              f"(XOR/union {e:.4f}, {int(ours.sum())} px)")

    # The undeformed shape at the key view: the toggle off, rendered again.
    obj.anamorph.enabled = False
    mesh.vertices.foreach_get("co", co)
    check(np.array_equal(co.reshape(-1, 3), rest_b), "the toggle off restores the rest positions exactly")
    scene.frame_set(KEY_FRAME)
    scene.render.filepath = os.path.join(work, "rest.png")
    bpy.ops.render.render(write_still=True)
    view = VIEWS[KEY_FRAME - 1]
    rest_mask = os.path.join(work, "cli_rest_mask.png")
    run(args.cli, "render", "demo-mesh", "--view", f"{view[0]},{view[1]}", "--radius", repr(radius), "--target", t,
        "--fov", FOV, "--size", f"{SIZE}x{SIZE}", "-o", os.path.join(work, "cli_rest.png"), "--mask", rest_mask)
    rest_ours = silhouette(am, os.path.join(work, "rest.png"), rgba=True)
    e = xor_over_union(rest_ours, silhouette(am, rest_mask, rgba=False))
    check(e <= 0.02, f"undeformed at the key view: Cycles matches `anamorph render` (XOR/union {e:.4f})")
    deformed = silhouette(am, os.path.join(work, f"frame_{KEY_FRAME:04d}.png"), rgba=True)
    d = xor_over_union(rest_ours, deformed)
    check(d > 0.05, f"the deformed key frame differs from the undeformed one where the layer acts "
          f"(XOR/union {d:.4f})")
    obj.anamorph.enabled = True
    mesh.vertices.foreach_get("co", co)
    check(float(np.abs(co.reshape(-1, 3) - rest_b).max()) > 1e-2, "the toggle on deforms again")

    # Field normals: the model's normals carried by the field, as the module's deform (anamorph bake).
    scene.frame_set(KEY_FRAME)
    obj.anamorph.field_normals = True
    key_eye = orbit_eye(target, radius, VIEWS[KEY_FRAME - 1])
    reference = project.field.deform(project.model, VIEWS[KEY_FRAME - 1], eye=key_eye).meshes[0]
    mesh.calc_normals_split()
    normals = np.empty(len(mesh.loops) * 3, dtype=np.float32)
    mesh.loops.foreach_get("normal", normals)
    want = core.to_blender(np.asarray(reference.normals, dtype=np.float64))[loops]
    rest_n = core.to_blender(np.asarray(model_mesh.normals, dtype=np.float64))[loops]
    dots = (normals.reshape(-1, 3) * want).sum(axis=1)
    turned = float(np.degrees(np.arccos(np.clip((want * rest_n).sum(axis=1), -1, 1))).max())
    check(mesh.use_auto_smooth and dots.min() > 0.9995 and turned > 5,
          f"field normals equal deform()'s (min cos {dots.min():.6f}; the field turned them by up to "
          f"{turned:.1f} degrees)")
    obj.anamorph.field_normals = False
    check(not mesh.use_auto_smooth, "field normals off: Blender's normals of the deformed surface")

    # The camera path, in the model's frame: the orbit eyes, targets on the viewing rays, the fov.
    keys_path, nerf_path = os.path.join(work, "path.json"), os.path.join(work, "camera_path.json")
    check(bpy.ops.anamorph.export_camera_path(filepath=keys_path, format="ANAMORPH") == {"FINISHED"},
          "export_camera_path ANAMORPH")
    check(bpy.ops.anamorph.export_camera_path(filepath=nerf_path, format="NERFSTUDIO") == {"FINISHED"},
          "export_camera_path NERFSTUDIO")
    with open(keys_path) as f:
        keys = json.load(f)
    with open(nerf_path) as f:
        nerf = json.load(f)
    check(keys["fps"] == 24.0 and len(keys["keys"]) == 3, "the keyframe file has fps 24 and 3 keys")
    check(len(nerf["camera_path"]) == 3 and nerf["render_width"] == SIZE and nerf["render_height"] == SIZE
          and nerf["fps"] == 24.0 and abs(nerf["seconds"] - 3 / 24) < 1e-12,
          "camera_path.json has 3 cameras, the render size, fps and seconds")
    for i, view in enumerate(VIEWS):
        eye = orbit_eye(target, radius, view)
        forward = (target - eye) / radius
        k = keys["keys"][i]
        to_target = np.asarray(k["target"]) - np.asarray(k["position"])
        ok = (abs(k["t"] - i / 24) < 1e-12 and np.abs(np.asarray(k["position"]) - eye).max() < 1e-4
              and np.abs(to_target / np.linalg.norm(to_target) - forward).max() < 1e-5
              and abs(k["fov"] - FOV) < 1e-4 and np.asarray(k["up"])[1] > 0.9)
        check(ok, f"key {i}: the orbit camera of view {view} ({k})")
        c = nerf["camera_path"][i]
        m = np.asarray(c["camera_to_world"]).reshape(4, 4)
        ok = (np.abs(m[:3, 3] - eye).max() < 1e-4 and np.abs(m[:3, 2] + forward).max() < 1e-5
              and np.abs(m[:3, :3].T @ m[:3, :3] - np.eye(3)).max() < 1e-5 and np.array_equal(m[3], [0, 0, 0, 1])
              and abs(c["fov"] - FOV) < 1e-4 and c["aspect"] == 1.0)
        check(ok, f"camera_path[{i}]: camera_to_world (OpenGL axes, row-major) of view {view}")

    # Disabling the add-on gives the original shape back, bit for bit.
    scene.frame_set(KEY_FRAME)
    mesh.vertices.foreach_get("co", co)
    check(float(np.abs(co.reshape(-1, 3) - rest_b).max()) > 1e-2, "before disabling, the mesh is deformed")
    addon_utils.disable(ADDON, default_set=True)
    mesh.vertices.foreach_get("co", co)
    check(np.array_equal(co.reshape(-1, 3), rest_b), "disabling the add-on restores the vertex positions exactly")
    check(ADDON not in bpy.context.preferences.addons and not hasattr(bpy.types.Object, "anamorph"),
          "the add-on is disabled and unregistered")
    scene.frame_set(1)
    mesh.vertices.foreach_get("co", co)
    check(np.array_equal(co.reshape(-1, 3), rest_b), "and no handler deforms the mesh any more")

    if failures:
        print(f"blender_addon: {len(failures)} check(s) failed", flush=True)
        sys.exit(1)
    print("blender_addon: all checks passed", flush=True)
    sys.exit(0)


main()
