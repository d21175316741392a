# Imports a shot.glb with Blender's own glTF importer (headless) and checks, at each frame, what a
# Blender render of the scene would show: the imported camera's world position, view direction and up,
# and the evaluated (shape-keyed) positions of given vertices, against the values the test expects
# (the same EXPECT.json as three_playback.mjs, in glTF's Y-up frame; the importer's Y-up → Z-up turn,
# (x, y, z) → (x, −z, y), is applied to them here). The scene's frame rate is set to the shot's first,
# so that Blender frame i is shot frame i.
#
#   blender -b --factory-startup --python-exit-code 1 -P blender_playback.py -- \
#       --glb SHOT.glb --expect EXPECT.json --fps F
#
# Exit 0: all agree; 1: a mismatch or an import failure (each printed).
import json
import sys

import numpy

# Debian 12's Blender 3.4 importer uses numpy.bool, which NumPy ≥ 1.24 removed.
if "bool" not in numpy.__dict__:
    numpy.bool = bool

import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
args = {argv[i].lstrip("-"): argv[i + 1] for i in range(0, len(argv), 2)}
expect = json.load(open(args["expect"]))
tol = expect.get("tol", 1e-5)
fps = float(args["fps"])

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = round(fps)
scene.render.fps_base = round(fps) / fps
bpy.ops.import_scene.gltf(filepath=args["glb"])

failures = []


def to_blender(v):
    return Vector((v[0], -v[2], v[1]))


def near(got, want, what):
    d = max(abs(a - b) for a, b in zip(got, want))
    if not d <= tol:
        failures.append(f"{what}: Blender {tuple(round(x, 7) for x in got)} vs expected "
                        f"{tuple(round(x, 7) for x in want)} (|d| = {d:.3g})")


cameras = [o for o in scene.objects if o.type == "CAMERA"]
meshes = [o for o in scene.objects if o.type == "MESH"]
if len(cameras) != 1 or len(meshes) != 1:
    failures.append(f"{len(cameras)} cameras and {len(meshes)} mesh objects, expected 1 and 1")
else:
    camera, model = cameras[0], meshes[0]
    keys = model.data.shape_keys
    if keys is None or len(keys.key_blocks) != len(expect["frames"]) + 1:
        failures.append("the model has not one shape key per frame (+ Basis)")
    for i, f in enumerate(expect["frames"]):
        scene.frame_set(i)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        m = camera.matrix_world
        near(m.translation, to_blender(f["eye"]), f"frame {i}: camera position")
        near(m.to_3x3() @ Vector((0, 0, -1)), to_blender(f["forward"]), f"frame {i}: view direction")
        near(m.to_3x3() @ Vector((0, 1, 0)), to_blender(f["up"]), f"frame {i}: camera up")
        evaluated = model.evaluated_get(depsgraph)
        verts = evaluated.data.vertices
        for p, v, *want in f["vertices"]:
            if p != 0:
                continue  # one primitive per mesh object: the demo mesh has one
            near(evaluated.matrix_world @ verts[v].co, to_blender(want), f"frame {i}: vertex {v}")

for f in failures:
    print(f"FAIL {f}")
print(f"blender_playback: {len(expect['frames'])} frames, {len(failures)} mismatches "
      f"(Blender {bpy.app.version_string})")
sys.exit(1 if failures else 0)
