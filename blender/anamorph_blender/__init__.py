"""Anamorph for Blender: a project's mesh model in the scene, deformed for the scene's camera on every
frame, so that viewport playback and final renders of the scene's own animated camera show the
view-dependent edits; and the camera's animation exported for `anamorph shot`.

Runs on Anamorph's Python module (`import anamorph`, built with -DANAMORPH_BUILD_PYTHON=ON): the
add-on finds it on Blender's sys.path, in the folder set in the add-on's preferences, or in the
folders of the environment variable ANAMORPH_PYTHONPATH. See docs/blender.md.
"""

bl_info = {
    "name": "Anamorph",
    "author": "Anamorph contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > Anamorph project; View3D > Sidebar > Anamorph",
    "description": "View-dependent deformation of an Anamorph project's mesh, following the scene camera",
    "category": "Import-Export",
}

import math
import os
import sys

import bpy
import numpy as np
from bpy.app.handlers import persistent
from bpy.props import BoolProperty, EnumProperty, PointerProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import core

REST = "anamorph_rest"  # the mesh attribute holding the rest positions (Blender object space, POINT domain)
REST_NORMAL = "anamorph_rest_normal"  # the model's normals, when it has them (Blender object space, POINT)

_module = None  # the imported `anamorph` module
_bindings = {}  # Object.as_pointer() -> _Binding (a new pointer after undo: a reload)


def anamorph_module():
    """The `anamorph` Python module; raises ImportError with what to set when it cannot be found."""
    global _module
    if _module is not None:
        return _module
    folders = []
    addon = bpy.context.preferences.addons.get(__package__)
    if addon is not None and addon.preferences is not None and addon.preferences.module_path:
        folders.append(bpy.path.abspath(addon.preferences.module_path))
    folders += [p for p in os.environ.get("ANAMORPH_PYTHONPATH", "").split(os.pathsep) if p]
    for folder in reversed(folders):
        folder = os.path.abspath(folder)
        if folder not in sys.path:
            sys.path.insert(0, folder)
    try:
        import anamorph
    except ImportError as e:
        raise ImportError(
            "the anamorph Python module was not found (" + str(e) + "): set the folder holding the "
            "`anamorph` package (e.g. build/python) in the add-on's preferences or in ANAMORPH_PYTHONPATH"
        ) from e
    _module = anamorph
    return _module


class _Binding:
    """What an object's per-frame update needs: the project's field, the rest positions (and normals,
    or None) in Anamorph's world as float32 (V, 3), output buffers, and the last field view written (to
    skip repeats)."""

    def __init__(self, path, field, rest, normals):
        self.path = path
        self.field = field
        self.rest = rest
        self.normals = normals
        self.out = np.empty_like(rest)
        self.jac = np.empty((len(rest), 3, 3), dtype=np.float32)
        self.key = None
        self.error = ""


def is_anamorph_object(obj):
    return (obj is not None and obj.type == "MESH" and obj.anamorph.project_path != ""
            and REST in obj.data.attributes)


def rest_positions(mesh, name=REST):
    """The rest positions (or with name=REST_NORMAL the rest normals) (V, 3) float32 in Blender object
    space, from the mesh's attribute."""
    attr = mesh.attributes[name]
    rest = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    attr.data.foreach_get("vector", rest)
    return rest.reshape(-1, 3)


def rest_normals(mesh):
    return rest_positions(mesh, REST_NORMAL) if REST_NORMAL in mesh.attributes else None


def field_normals(normals, jacobians):
    """Normals carried by the field: cof(J) n / |cof(J) n|, cof(J) = det(J) J^-T by cross products of
    J's columns (as src/apply/apply_mesh.cpp, without a division); a zero normal stays zero."""
    j = jacobians.astype(np.float64)
    cof = np.empty_like(j)
    cof[:, :, 0] = np.cross(j[:, :, 1], j[:, :, 2])
    cof[:, :, 1] = np.cross(j[:, :, 2], j[:, :, 0])
    cof[:, :, 2] = np.cross(j[:, :, 0], j[:, :, 1])
    n = np.einsum("nij,nj->ni", cof, normals.astype(np.float64))
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), n)


def _binding(obj):
    """The object's binding, loading its project on first use (or after its path changed)."""
    path = bpy.path.abspath(obj.anamorph.project_path)
    b = _bindings.get(obj.as_pointer())
    if b is not None and b.path == path and len(b.rest) == len(obj.data.vertices):
        return b
    rest = np.ascontiguousarray(core.from_blender(rest_positions(obj.data)), dtype=np.float32)
    normals = rest_normals(obj.data)
    if normals is not None:
        normals = np.ascontiguousarray(core.from_blender(normals), dtype=np.float32)
    try:
        project = anamorph_module().Project.open(path)
        field = project.field
        count = sum(len(m.vertices) for m in project.model.meshes)
        if count != len(rest):
            raise ValueError(f"{path}: the project's model has {count} vertices, the mesh "
                             f"'{obj.data.name}' {len(rest)} (was its geometry edited?)")
        b = _Binding(path, field, rest, normals)
    except Exception as e:  # the error is shown on the object and printed once, not raised per frame
        b = _Binding(path, None, rest, normals)
        b.error = str(e)
        print(f"anamorph: error: {obj.name}: {e}", file=sys.stderr)
    _bindings[obj.as_pointer()] = b
    return b


def _matrix(obj, depsgraph):
    """An object's world matrix (4x4 ndarray) as `depsgraph` evaluates it (the original's without one)."""
    if depsgraph is not None:
        obj = obj.evaluated_get(depsgraph)
    return np.array(obj.matrix_world, dtype=np.float64)


def write_positions(obj, positions_blender, normals_blender=None):
    """Writes vertex positions, and custom normals when given (else Blender's own normals are used)."""
    mesh = obj.data
    mesh.vertices.foreach_set("co", np.ascontiguousarray(positions_blender, dtype=np.float32).reshape(-1))
    if normals_blender is not None:
        mesh.use_auto_smooth = True
        mesh.auto_smooth_angle = math.pi
        mesh.normals_split_custom_set_from_vertices(np.ascontiguousarray(normals_blender, dtype=np.float32))
    mesh.update()


def restore(obj):
    """Puts the rest positions back (exactly: they are the stored float32 values), and the model's
    normals where they are in use."""
    if obj is None or obj.type != "MESH" or REST not in obj.data.attributes:
        return
    normals = rest_normals(obj.data) if obj.data.use_auto_smooth else None
    write_positions(obj, rest_positions(obj.data), normals)
    b = _bindings.get(obj.as_pointer())
    if b is not None:
        b.key = None


def deform(obj, scene, depsgraph=None):
    """Deforms obj for scene's active camera: the camera relative to the object gives the field view
    (eye and orbit view in the model's Y-up frame); the field moves every rest vertex, in one call."""
    if not obj.anamorph.enabled:
        return
    camera = scene.camera
    if camera is None:
        return
    b = _binding(obj)
    if b.field is None:
        return
    view, eye = core.field_view(_matrix(obj, depsgraph), _matrix(camera, depsgraph))
    cam_data = camera.evaluated_get(depsgraph).data if depsgraph is not None else camera.data
    # An orthographic camera has no eye: its direction alone weighs the layers.
    eye_arg = None if getattr(cam_data, "type", "PERSP") == "ORTHO" else eye  # any object can be the camera
    with_normals = obj.anamorph.field_normals and b.normals is not None
    key = (round(view[0], 9), round(view[1], 9), None if eye_arg is None else tuple(np.round(eye, 9)),
           with_normals)
    if key == b.key:
        return
    if with_normals:
        positions, jacobians = b.field.evaluate(b.rest, view, out=(b.out, b.jac), eye=eye_arg)
        write_positions(obj, core.to_blender(positions), core.to_blender(field_normals(b.normals, jacobians)))
    else:
        positions = b.field.evaluate(b.rest, view, jacobians=False, out=b.out, eye=eye_arg)
        if b.normals is not None and obj.data.use_auto_smooth:
            obj.data.use_auto_smooth = False  # Blender's normals of the deformed surface, not ours
        write_positions(obj, core.to_blender(positions))
    b.key = key


def deform_scene(scene, depsgraph=None):
    for obj in scene.objects:
        if is_anamorph_object(obj):
            try:
                deform(obj, scene, depsgraph)
            except Exception as e:  # a handler must not raise: print and go on
                print(f"anamorph: error: {obj.name}: {e}", file=sys.stderr)


@persistent
def _on_frame_change(scene, depsgraph=None):
    deform_scene(scene, depsgraph)


@persistent
def _on_depsgraph_update(scene, depsgraph=None):
    # The camera or the object moved (or anything else: the view key makes a repeat free).
    deform_scene(scene, depsgraph)


@persistent
def _on_render_pre(scene, depsgraph=None):
    deform_scene(scene, depsgraph)


@persistent
def _on_load_post(*_args):
    _bindings.clear()


_HANDLERS = (
    (bpy.app.handlers.frame_change_post, _on_frame_change),
    (bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
    (bpy.app.handlers.render_pre, _on_render_pre),
    (bpy.app.handlers.load_post, _on_load_post),
)


def _on_toggle(settings, context):
    obj = settings.id_data
    if settings.enabled:
        b = _bindings.get(obj.as_pointer())
        if b is not None:
            b.key = None
        if context.scene is not None:
            try:
                deform(obj, context.scene, context.evaluated_depsgraph_get())
            except Exception as e:
                print(f"anamorph: error: {obj.name}: {e}", file=sys.stderr)
    else:
        restore(obj)


class AnamorphObjectSettings(bpy.types.PropertyGroup):
    project_path: StringProperty(name="Project", subtype="FILE_PATH",
                                 description="The Anamorph project (.anamorph.json) whose field deforms this mesh")
    enabled: BoolProperty(name="Anamorph", default=True, update=_on_toggle,
                          description="Deform the mesh for the scene camera (off: the rest shape)")
    field_normals: BoolProperty(
        name="Field normals", default=False, update=_on_toggle,
        description="Shade with the model's normals carried by the field (J^-T n, as `anamorph bake`; "
                    "slower per frame) instead of Blender's normals of the deformed surface")


def _on_module_path(_prefs, _context):
    _bindings.clear()  # objects that failed for want of the module try again


class AnamorphPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__
    module_path: StringProperty(
        name="Python module folder", subtype="DIR_PATH", update=_on_module_path,
        description="Folder holding the `anamorph` package (e.g. <build>/python), when Blender's Python "
                    "does not find it by itself")

    def draw(self, context):
        self.layout.prop(self, "module_path")
        try:
            am = anamorph_module()
            self.layout.label(text=f"anamorph {am.__version__}: {os.path.dirname(am.__file__)}")
        except ImportError as e:
            self.layout.label(text=str(e), icon="ERROR")


def build_mesh(name, meshes):
    """A Blender mesh of Anamorph meshes (concatenated), converted to Blender's axes, with UVs and vertex
    colours when the model has them, smooth shaded, and the rest positions stored as an attribute."""
    vertices = np.concatenate([np.asarray(m.vertices, dtype=np.float32) for m in meshes])
    faces, offset = [], 0
    for m in meshes:
        faces.append(np.asarray(m.faces, dtype=np.int32) + offset)
        offset += len(m.vertices)
    faces = np.concatenate(faces)
    co = np.ascontiguousarray(core.to_blender(vertices), dtype=np.float32)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(co))
    mesh.vertices.foreach_set("co", co.reshape(-1))
    mesh.loops.add(faces.size)
    mesh.loops.foreach_set("vertex_index", faces.reshape(-1))
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.polygons.foreach_set("loop_total", np.full(len(faces), 3, dtype=np.int32))
    mesh.polygons.foreach_set("use_smooth", np.ones(len(faces), dtype=bool))
    if all(m.uvs is not None for m in meshes):
        uvs = np.concatenate([np.asarray(m.uvs, dtype=np.float32) for m in meshes])  # v up, as Blender's
        layer = mesh.uv_layers.new(name="UVMap")
        layer.data.foreach_set("uv", np.ascontiguousarray(uvs[faces.reshape(-1)]).reshape(-1))
    if all(m.colors is not None for m in meshes):
        colors = np.concatenate([np.asarray(m.colors, dtype=np.float32) for m in meshes])
        attr = mesh.attributes.new("Color", "FLOAT_COLOR", "POINT")
        attr.data.foreach_set("color", np.ascontiguousarray(colors).reshape(-1))
    rest = mesh.attributes.new(REST, "FLOAT_VECTOR", "POINT")
    rest.data.foreach_set("vector", co.reshape(-1))
    if all(m.normals is not None for m in meshes):
        normals = np.concatenate([np.asarray(m.normals, dtype=np.float32) for m in meshes])
        attr = mesh.attributes.new(REST_NORMAL, "FLOAT_VECTOR", "POINT")
        attr.data.foreach_set("vector", np.ascontiguousarray(core.to_blender(normals)).reshape(-1))
    mesh.update(calc_edges=True)
    mesh.validate()
    if len(mesh.vertices) != len(co):
        raise ValueError("the model's mesh is not valid in Blender (vertices were removed)")
    return mesh


def vertex_color_material(name):
    """A material showing the mesh's "Color" attribute as its base colour."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    bsdf = nodes.get("Principled BSDF")
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "Color"
    if bsdf is not None:
        mat.node_tree.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


class ANAMORPH_OT_import_project(bpy.types.Operator, ImportHelper):
    """Import an Anamorph project whose model is a mesh, deformed for the scene camera"""

    bl_idname = "anamorph.import_project"
    bl_label = "Import Anamorph project"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.anamorph.json;*.json", options={"HIDDEN"})

    def execute(self, context):
        try:
            am = anamorph_module()
            path = os.path.abspath(bpy.path.abspath(self.filepath))
            project = am.Project.open(path)
            model = project.model
            if not model.meshes:
                raise ValueError(f"{path}: the project's model has no mesh (Gaussian splats are out of "
                                 "scope in Blender, which has no native splats)")
            name = os.path.basename(path)
            for suffix in (".json", ".anamorph"):
                name = name[: -len(suffix)] if name.endswith(suffix) else name
            mesh = build_mesh(name, model.meshes)
        except Exception as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if model.splats is not None and len(model.splats):
            self.report({"WARNING"}, "the model's Gaussian splats are left out (Blender has no native splats)")
        if "Color" in mesh.attributes:
            mesh.materials.append(vertex_color_material(name))
        obj = bpy.data.objects.new(name, mesh)
        obj.anamorph.project_path = path
        context.collection.objects.link(obj)
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        deform(obj, context.scene, context.evaluated_depsgraph_get())
        return {"FINISHED"}


class ANAMORPH_OT_reload_project(bpy.types.Operator):
    """Reload the active object's project (after its layers were edited)"""

    bl_idname = "anamorph.reload_project"
    bl_label = "Reload Anamorph project"

    @classmethod
    def poll(cls, context):
        return is_anamorph_object(context.active_object)

    def execute(self, context):
        obj = context.active_object
        _bindings.pop(obj.as_pointer(), None)
        b = _binding(obj)
        if b.error:
            self.report({"ERROR"}, b.error)
            return {"CANCELLED"}
        deform(obj, context.scene, context.evaluated_depsgraph_get())
        return {"FINISHED"}


def reference_object(context):
    """The object whose model frame the exported camera path is written in: the active object when it
    is an Anamorph object, else the scene's first, else None (Blender's world, axes converted)."""
    if is_anamorph_object(context.active_object):
        return context.active_object
    return next((o for o in context.scene.objects if is_anamorph_object(o)), None)


def export_camera_path(context, filepath, fmt):
    """Writes the scene camera over frame_start..frame_end as Anamorph's keyframe file ('ANAMORPH') or a
    nerfstudio camera_path.json ('NERFSTUDIO'), in the reference object's model file's frame (its
    project's up axis undone, as `anamorph shot` reads paths)."""
    scene = context.scene
    if scene.camera is None:
        raise ValueError("the scene has no camera")
    render = scene.render
    fps = render.fps / render.fps_base
    width = round(render.resolution_x * render.resolution_percentage / 100)
    height = round(render.resolution_y * render.resolution_percentage / 100)
    pixel_aspect = render.pixel_aspect_x / render.pixel_aspect_y
    ref = reference_object(context)
    center = None
    up_axis = "+y"  # the reference object's model file's up axis (its project's)
    if ref is not None:
        up_axis = anamorph_module().Project.open(bpy.path.abspath(ref.anamorph.project_path)).up
        rest = core.from_blender(rest_positions(ref.data).astype(np.float64))
        center = 0.5 * (rest.min(axis=0) + rest.max(axis=0))
    keys, poses, fovs = [], [], []
    frame_now = scene.frame_current
    try:
        for frame in range(scene.frame_start, scene.frame_end + 1):
            scene.frame_set(frame)
            depsgraph = context.evaluated_depsgraph_get()
            camera = scene.camera.evaluated_get(depsgraph)
            if camera.data.type != "PERSP":
                raise ValueError(f"frame {frame}: the camera is not a perspective camera")
            obj_m = _matrix(ref, depsgraph) if ref is not None else np.eye(4)
            eye, forward, up, rotation = core.camera_in_object(obj_m, np.array(camera.matrix_world))
            data = camera.data
            fov = core.vertical_fov(data.lens, data.sensor_width, data.sensor_height, data.sensor_fit,
                                    width, height, pixel_aspect)
            distance = float(np.linalg.norm(center - eye)) if center is not None else float(np.linalg.norm(eye))
            if not distance > 0.0:
                distance = 1.0
            # Written in the model file's frame, as `anamorph shot` reads paths (it applies the up axis).
            eye_f, forward_f, up_f = (core.to_file_frame(v, up_axis) for v in (eye, forward, up))
            keys.append(core.camera_key((frame - scene.frame_start) / fps, eye_f, forward_f, up_f, fov, distance))
            poses.append((core.UP_AXIS_ROTATION[up_axis].T @ rotation, eye_f))
            fovs.append(fov)
    finally:
        scene.frame_set(frame_now)
    if fmt == "NERFSTUDIO":
        document = core.nerfstudio_document(fps, width, height, poses, fovs)
    else:
        document = core.keyframe_document(fps, keys)
    core.write_json(filepath, document)
    return len(keys)


class ANAMORPH_OT_export_camera_path(bpy.types.Operator, ExportHelper):
    """Write the scene camera's animation (frame start to end) for `anamorph shot`"""

    bl_idname = "anamorph.export_camera_path"
    bl_label = "Export camera path"
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})
    format: EnumProperty(
        name="Format",
        items=(("ANAMORPH", "Anamorph keyframes", "Anamorph's keyframe file: fps and keys (t, position, target, up, fov)"),
               ("NERFSTUDIO", "nerfstudio camera_path.json", "camera_path[] of camera_to_world matrices")),
        default="ANAMORPH")

    def execute(self, context):
        try:
            n = export_camera_path(context, bpy.path.abspath(self.filepath), self.format)
        except Exception as e:
            self.report({"ERROR"}, f"{self.filepath}: {e}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"wrote {self.filepath} ({n} frames)")
        return {"FINISHED"}


class ANAMORPH_PT_panel(bpy.types.Panel):
    bl_label = "Anamorph"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Anamorph"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        if is_anamorph_object(obj):
            layout.prop(obj.anamorph, "enabled")
            row = layout.row()
            row.enabled = REST_NORMAL in obj.data.attributes
            row.prop(obj.anamorph, "field_normals")
            layout.label(text=os.path.basename(obj.anamorph.project_path), icon="FILE")
            b = _bindings.get(obj.as_pointer())
            if b is not None and b.error:
                layout.label(text=b.error, icon="ERROR")
            layout.operator(ANAMORPH_OT_reload_project.bl_idname, text="Reload project")
        layout.operator(ANAMORPH_OT_import_project.bl_idname, text="Import project")
        layout.operator(ANAMORPH_OT_export_camera_path.bl_idname, text="Export camera path")


def _menu_import(self, context):
    self.layout.operator(ANAMORPH_OT_import_project.bl_idname, text="Anamorph project (.anamorph.json)")


def _menu_export(self, context):
    self.layout.operator(ANAMORPH_OT_export_camera_path.bl_idname, text="Anamorph camera path (.json)")


_CLASSES = (AnamorphObjectSettings, AnamorphPreferences, ANAMORPH_OT_import_project, ANAMORPH_OT_reload_project,
            ANAMORPH_OT_export_camera_path, ANAMORPH_PT_panel)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.anamorph = PointerProperty(type=AnamorphObjectSettings)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)
    for handlers, fn in _HANDLERS:
        if fn not in handlers:
            handlers.append(fn)


def unregister():
    for handlers, fn in _HANDLERS:
        if fn in handlers:
            handlers.remove(fn)
    # The original shapes come back: every object this add-on deformed gets its rest positions.
    for obj in bpy.data.objects:
        if obj.type == "MESH" and REST in obj.data.attributes:
            restore(obj)
    _bindings.clear()
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    del bpy.types.Object.anamorph
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
