"""The add-on's math, free of bpy: the axis change between Anamorph's world and Blender's, a Blender
camera as Anamorph's field view (eye and orbit view), the vertical field of view of a Blender camera,
and the camera-path files that `anamorph shot` reads.

Axes. Anamorph's world is right-handed with Y up and a model's front facing +Z (the project's up axis
is already applied: a project's model is always Y-up). Blender's is right-handed with Z up and the
front view looking from -Y. One rotation of +90 degrees about X takes ours to Blender's:

    blender (x, y, z) = (x_a, -z_a, y_a)        ours (x, y, z) = (x_b, z_b, -y_b)

so an imported model stands upright in Blender and faces Blender's front view (-Y), as glTF's
importer does. A point is converted with `to_blender` / `from_blender`; nothing else changes (units,
handedness). Blender's camera axes are OpenGL's (x right, y up, looking down -z), as nerfstudio's.
"""

import json
import math
import os
import tempfile

import numpy as np

# Anamorph world -> Blender world (columns: where our x, y, z axes go). Orthonormal; its inverse is its
# transpose. Rows act on column vectors: p_b = AXIS @ p_a; on (N, 3) row arrays: P_b = P_a @ AXIS.T.
AXIS = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def to_blender(points):
    """(N, 3) or (3,) points or directions from Anamorph's world to Blender's (exact: a signed permutation)."""
    p = np.asarray(points)
    out = np.empty_like(p)
    out[..., 0] = p[..., 0]
    out[..., 1] = -p[..., 2]
    out[..., 2] = p[..., 1]
    return out


def from_blender(points):
    """(N, 3) or (3,) points or directions from Blender's world to Anamorph's (exact)."""
    p = np.asarray(points)
    out = np.empty_like(p)
    out[..., 0] = p[..., 0]
    out[..., 1] = p[..., 2]
    out[..., 2] = -p[..., 1]
    return out


# Anamorph's up axes (model/up_axis.h): a model file with up axis U is turned Y-up by p_yup = R_U p_file.
UP_AXIS_ROTATION = {
    "+y": np.eye(3),
    "-y": np.diag([1.0, -1.0, -1.0]),  # half a turn about X
    "+z": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),  # (x, y, z) -> (x, z, -y)
}


def to_file_frame(points, up):
    """(N, 3) or (3,) points or directions from the project's Y-up working frame to its model file's frame
    (the frame camera paths are written in: `anamorph shot` turns them Y-up with the project's up axis)."""
    r = UP_AXIS_ROTATION[up]
    return np.asarray(points, dtype=np.float64) @ r  # rows: p_file = R^T p_yup


def orbit_view(direction):
    """The orbit view (azimuth, polar) in degrees whose direction (from the target towards the eye) is
    `direction` (Anamorph's world): azimuth = atan2(x, z), polar = asin(y / |d|), as core/camera.h's
    eye = target + r (cos polar sin az, sin polar, cos polar cos az). At the poles the azimuth is 0."""
    d = np.asarray(direction, dtype=np.float64)
    n = float(np.linalg.norm(d))
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError("the camera has no viewing direction")
    d = d / n
    polar = math.degrees(math.asin(max(-1.0, min(1.0, d[1]))))
    horizontal = math.hypot(d[0], d[2])
    azimuth = 0.0 if horizontal < 1e-12 else math.degrees(math.atan2(d[0], d[2]))
    return azimuth, polar


def camera_in_object(object_matrix, camera_matrix):
    """The camera relative to an object, in Anamorph's world of the object's model.

    object_matrix, camera_matrix: 4x4 world matrices (Blender's world, anything np.asarray takes).
    Returns (eye (3,), forward (3,) unit, up (3,) unit, rotation (3, 3)) in the model's Y-up frame:
    eye the camera centre, forward its viewing direction (Blender camera's -Z), up its +Y, rotation
    the camera-to-world rotation with OpenGL camera axes (columns x right, y up, z backward).
    A non-uniformly scaled object gives directions only approximately (they are re-normalised)."""
    local = np.linalg.inv(np.asarray(object_matrix, dtype=np.float64)) @ np.asarray(camera_matrix, dtype=np.float64)
    eye = from_blender(local[:3, 3])
    rot = from_blender(local[:3, :3].T).T  # each column converted
    # Orthonormalise (object or camera scale, shear): x and y from the matrix, z = x × y.
    x = rot[:, 0] / np.linalg.norm(rot[:, 0])
    y = rot[:, 1] - x * float(np.dot(x, rot[:, 1]))
    y = y / np.linalg.norm(y)
    z = np.cross(x, y)
    rotation = np.column_stack([x, y, z])
    return eye, -z, y, rotation


def field_view(object_matrix, camera_matrix):
    """The field view of a Blender camera looking at an object: (view (azimuth, polar) degrees, eye (3,)),
    both in the object's model frame. The orbit view is the camera's backward direction (a camera that
    looks at its orbit target sees it along -view), the eye where it stands: the field weighs each layer
    by the direction of the eye about that layer's own target (as `anamorph render -p --target`)."""
    eye, forward, _, _ = camera_in_object(object_matrix, camera_matrix)
    return orbit_view(-forward), eye


def vertical_fov(lens, sensor_width, sensor_height, sensor_fit, width, height, pixel_aspect=1.0):
    """A Blender perspective camera's vertical field of view in degrees for a width x height render.

    Blender's rules: sensor_fit 'VERTICAL' fits sensor_height to the image height; 'HORIZONTAL' fits
    sensor_width to the width; 'AUTO' fits sensor_width to the larger of the two dimensions.
    pixel_aspect is render.pixel_aspect_x / pixel_aspect_y."""
    if not (lens > 0 and width > 0 and height > 0):
        raise ValueError("camera lens and render size must be positive")
    aspect = width * pixel_aspect / height  # image width over height in display units
    if sensor_fit == "VERTICAL":
        return math.degrees(2.0 * math.atan(sensor_height / (2.0 * lens)))
    half_w = sensor_width / (2.0 * lens)
    if sensor_fit == "HORIZONTAL" or aspect >= 1.0:
        return math.degrees(2.0 * math.atan(half_w / aspect))
    return math.degrees(2.0 * math.atan(half_w))


def camera_key(t, eye, forward, up, fov, distance):
    """One key of Anamorph's keyframe file: the camera at time t (s) at eye looking along forward,
    target = eye + forward * distance."""
    target = np.asarray(eye, dtype=np.float64) + np.asarray(forward, dtype=np.float64) * distance
    return {
        "t": float(t),
        "position": [float(v) for v in eye],
        "target": [float(v) for v in target],
        "up": [float(v) for v in up],
        "fov": float(fov),
    }


def keyframe_document(fps, keys):
    """Anamorph's keyframe file: {"fps": F, "keys": [{"t", "position", "target", "up", "fov"}]}."""
    return {"fps": float(fps), "keys": list(keys)}


def nerfstudio_document(fps, width, height, poses, fovs):
    """A nerfstudio camera_path.json: camera_path[] with camera_to_world (4x4 flattened row-major, OpenGL
    camera axes), fov (vertical, degrees) and aspect; render_width, render_height, fps, seconds.

    poses: per frame (rotation (3, 3) camera-to-world with OpenGL axes, eye (3,)); fovs: degrees."""
    path = []
    for (rotation, eye), fov in zip(poses, fovs):
        m = np.eye(4)
        m[:3, :3] = rotation
        m[:3, 3] = eye
        path.append({"camera_to_world": [float(v) for v in m.reshape(-1)], "fov": float(fov),
                     "aspect": float(width) / float(height)})
    return {
        "camera_type": "perspective",
        "render_width": int(width),
        "render_height": int(height),
        "camera_path": path,
        "fps": float(fps),
        "seconds": len(path) / float(fps),
        "smoothness_value": 0.0,
        "is_cycle": False,
    }


def write_json(path, document):
    """Writes `document` as JSON to path through a temporary in the same folder renamed over it, so that
    nothing half-written is left."""
    path = os.path.abspath(path)
    folder = os.path.dirname(path) or "."
    fd, tmp = tempfile.mkstemp(prefix=".anamorph-", suffix=".json", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(document, f, indent=1)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
