"""Anamorph: view-dependent deformation of 3D Gaussian splats and meshes, on NumPy arrays.

Pick a view, move handles on the render of the model in 2D, and the edit is lifted to 3D so that it
holds exactly from that view and fades away as the camera turns; edits stack as layers of a project.

    import anamorph as am
    project = am.Project.create("demo", "bun.anamorph.json")
    project.add_layer((0, 10), [{"at": (162, 51), "translate": (-40, -30)}, {"at": (200, 285)}])
    image = am.render(project, (0, 10), size=(400, 400))       # (400, 400, 4) uint8
    positions, jacobians = project.field.evaluate(points, (0, 10))
    project.save()

Conventions are the command line's: views are (azimuth, polar) in DEGREES (polar is the elevation in
[-90, 90]; azimuth 0 looks at the front from +Z, 90 from +X), image positions in px (x right, y down),
world Y up. Errors raise anamorph.InputError (a ValueError), anamorph.IoError / FormatError (OSErrors)
with the CLI's messages. Long calls release the GIL.
"""

from ._anamorph import (
    Error,
    FormatError,
    InputError,
    IoError,
    Field,
    Mesh,
    Model,
    OrbitCamera,
    Project,
    Rig,
    SplatCloud,
    __version__,
    bind,
    demo_model,
    frame,
    load,
    read_image,
    render,
    save,
    shot,
    turntable,
    write_image,
)


def deform(model, view, field):
    """The model as `field` deforms it seen from `view` (degrees): a new Model (field.deform)."""
    return field.deform(model, view)


__all__ = [
    "Error",
    "FormatError",
    "InputError",
    "IoError",
    "Field",
    "Mesh",
    "Model",
    "OrbitCamera",
    "Project",
    "Rig",
    "SplatCloud",
    "__version__",
    "bind",
    "deform",
    "demo_model",
    "frame",
    "load",
    "read_image",
    "render",
    "save",
    "shot",
    "turntable",
    "write_image",
]
