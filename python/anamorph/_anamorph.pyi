"""Type stubs of the compiled core of the `anamorph` package (python/src/*.cpp)."""

from os import PathLike
from typing import Any, Iterable, Literal, Mapping, Sequence, overload

import numpy as np
import numpy.typing as npt

__version__: str

View = tuple[float, float]          # (azimuth, polar) degrees; any 2-sequence of numbers
Size = tuple[int, int]              # (width, height) px
ArrayLike = npt.ArrayLike
HandleScript = Mapping[str, Any] | Sequence[Mapping[str, Any]] | ArrayLike
StrPath = str | PathLike[str]

class Error(RuntimeError): ...
class InputError(Error, ValueError): ...
class IoError(Error, OSError): ...
class FormatError(IoError): ...

class SplatCloud:
    def __init__(
        self,
        positions: ArrayLike,
        log_scales: ArrayLike,
        rotations: ArrayLike,
        opacity_logits: ArrayLike,
        sh_dc: ArrayLike,
        sh_rest: ArrayLike | None = None,
        normals: ArrayLike | None = None,
    ) -> None: ...
    def __len__(self) -> int: ...
    @property
    def sh_degree(self) -> int: ...
    positions: npt.NDArray[np.float32]        # (N, 3) view
    log_scales: npt.NDArray[np.float32]       # (N, 3) view
    rotations: npt.NDArray[np.float32]        # (N, 4) view, (w, x, y, z)
    opacity_logits: npt.NDArray[np.float32]   # (N,) view
    sh_dc: npt.NDArray[np.float32]            # (N, 3) view
    @property
    def sh_rest(self) -> npt.NDArray[np.float32]: ...          # (N, K, 3) view
    @property
    def normals(self) -> npt.NDArray[np.float32] | None: ...   # (N, 3) view
    @property
    def scales(self) -> npt.NDArray[np.float32]: ...           # (N, 3) copy
    @property
    def opacities(self) -> npt.NDArray[np.float32]: ...        # (N,) copy
    extras: dict[str, npt.NDArray[Any]]       # name -> (N,) copy, dtype the PLY type; assign to replace
    ply_comments: list[str]                   # the PLY header's comment / obj_info lines
    @property
    def ply_elements(self) -> list[tuple[str, int]]: ...      # other PLY elements (name, rows), kept
    @property
    def skin(self) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.float32]] | None: ...  # (N, 8) each
    def copy(self) -> SplatCloud: ...

class Mesh:
    def __init__(
        self,
        vertices: ArrayLike,
        faces: ArrayLike,
        normals: ArrayLike | None = None,
        uvs: ArrayLike | None = None,
        colors: ArrayLike | None = None,
        name: str = "",
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def vertices(self) -> npt.NDArray[np.float32]: ...         # (V, 3) view
    @property
    def faces(self) -> npt.NDArray[np.int32]: ...              # (F, 3) view
    @property
    def normals(self) -> npt.NDArray[np.float32] | None: ...
    @property
    def uvs(self) -> npt.NDArray[np.float32] | None: ...
    @property
    def colors(self) -> npt.NDArray[np.float32] | None: ...
    @property
    def skin(self) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.float32]] | None: ...  # (V, 8) each

class Model:
    def __init__(self, splats: SplatCloud | None = None, meshes: Sequence[Mesh] | None = None) -> None: ...
    @property
    def splats(self) -> SplatCloud | None: ...
    @property
    def meshes(self) -> list[Mesh]: ...
    @property
    def source_path(self) -> str: ...
    @property
    def bounds(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def copy(self) -> Model: ...
    @property
    def skeleton(self) -> dict[str, Any] | None: ...
    @property
    def clips(self) -> list[dict[str, Any]]: ...
    def joint_transforms(self, clip: str | None = None, time: float = 0.0) -> npt.NDArray[np.float64]: ...
    def pose(self, clip: str | None = None, time: float = 0.0) -> Model: ...
    def pose_mesh(self, clip: str | None = None, time: float = 0.0, mesh: int = 0) -> Mesh: ...

def load(path: StrPath, up: str = "+y", keep_invalid: bool = False) -> Model: ...
def save(path: StrPath, model: Model, up: str = "+y") -> None: ...
def demo_model(
    splats: bool = True, count: int = 300000, sh_degree: int = 3, seed: int = 1, mesh_resolution: int = 48
) -> Model: ...
def bind(
    splats: Model,
    rigged: Model,
    *,
    max_influences: int = 8,
    max_distance: float | None = None,
    keep_mesh: bool = False,
) -> Model: ...

class Field:
    def __init__(self) -> None: ...
    @property
    def layer_count(self) -> int: ...
    @property
    def blend(self) -> Literal["composition", "vdg"]: ...
    @overload
    def evaluate(
        self,
        points: ArrayLike,
        view: View,
        jacobians: Literal[True] = True,
        out: tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]] | None = None,
        *,
        eye: ArrayLike | None = None,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    @overload
    def evaluate(
        self,
        points: ArrayLike,
        view: View,
        jacobians: Literal[False],
        out: npt.NDArray[np.float32] | None = None,
        *,
        eye: ArrayLike | None = None,
    ) -> npt.NDArray[np.float32]: ...
    def evaluate_point(
        self, point: ArrayLike, view: View
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def weights(self, view: View, *, eye: ArrayLike | None = None) -> npt.NDArray[np.float64]: ...
    def active_layers(self, view: View, *, eye: ArrayLike | None = None) -> list[int]: ...
    def is_identity(self, view: View, *, eye: ArrayLike | None = None) -> bool: ...
    def deform(self, model: Model, view: View, *, eye: ArrayLike | None = None) -> Model: ...

class OrbitCamera:
    def __init__(
        self, target: ArrayLike = (0.0, 0.0, 0.0), radius: float = 3.0, fov: float = 50.0, size: Size = (400, 400)
    ) -> None: ...
    @property
    def target(self) -> npt.NDArray[np.float64]: ...
    @property
    def radius(self) -> float: ...
    @property
    def fov(self) -> float: ...
    @property
    def size(self) -> Size: ...
    def project(self, points: ArrayLike, view: View) -> npt.NDArray[np.float64]: ...

def frame(model: Model, size: Size = (800, 800), fov: float = 50.0, radius: float | None = None) -> OrbitCamera: ...

class Rig:
    @staticmethod
    def build(
        mask: ArrayLike,
        view: View,
        camera: OrbitCamera,
        handles: ArrayLike | None = None,
        min_angle: float = 32.5,
        max_area: float = 20.0,
        threshold: int = 32,
        dilation: int = 3,
    ) -> Rig: ...
    @staticmethod
    def load(path: StrPath) -> Rig: ...
    def save(self, path: StrPath, model: str = "") -> None: ...
    def apply_handles(self, handles: HandleScript) -> dict[str, list[int]]: ...
    @overload
    def warp(
        self, points: ArrayLike, jacobians: Literal[True] = True
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @overload
    def warp(self, points: ArrayLike, jacobians: Literal[False]) -> npt.NDArray[np.float64]: ...
    @property
    def view(self) -> View: ...
    @property
    def camera(self) -> OrbitCamera: ...
    @property
    def vertices(self) -> npt.NDArray[np.float64]: ...
    @property
    def triangles(self) -> npt.NDArray[np.int32]: ...
    @property
    def weights(self) -> npt.NDArray[np.float64]: ...
    @property
    def deformed_vertices(self) -> npt.NDArray[np.float64]: ...
    @property
    def folded_triangles(self) -> list[int]: ...
    @property
    def handles(self) -> list[dict[str, Any]]: ...
    @property
    def bones(self) -> list[dict[str, Any]]: ...
    @property
    def cages(self) -> list[dict[str, Any]]: ...
    @property
    def cuts(self) -> list[list[tuple[float, float]]]: ...

class Project:
    @staticmethod
    def open(path: StrPath, model: str = "") -> Project: ...
    @staticmethod
    def create(model: str, path: StrPath, up: str = "+y") -> Project: ...
    def save(self, path: StrPath | None = None) -> None: ...
    @property
    def path(self) -> str: ...
    @property
    def model_path(self) -> str: ...
    @property
    def up(self) -> str: ...
    @property
    def model(self) -> Model: ...
    @property
    def field(self) -> Field: ...
    blend: Literal["composition", "vdg"]
    auto_identity_views: bool
    identity_views: list[View]
    def __len__(self) -> int: ...
    @property
    def layers(self) -> list[dict[str, Any]]: ...
    def enable_layer(self, index: int, enabled: bool = True) -> None: ...
    def disable_layer(self, index: int) -> None: ...
    def remove_layer(self, index: int) -> None: ...
    def move_layer(self, index: int, to: int) -> None: ...
    def rename_layer(self, index: int, name: str) -> None: ...
    def set_layer_pose(self, index: int, clip: str | None = None, time: float = 0.0) -> None: ...
    def set_layer_anchor(self, index: int, joint: str | None = None) -> None: ...
    def mirror_layer(
        self, index: int, plane: str | Sequence[float] = "auto"
    ) -> tuple[float, float, float, float]: ...
    def add_layer(
        self,
        view: View,
        handles: HandleScript,
        *,
        width: tuple[float, float] = (15.0, 15.0),
        geodesic: bool = False,
        depth_range: tuple[float, float] | None = None,
        depth_falloff: float = 0.05,
        name: str = "",
        size: Size = (400, 400),
        fov: float = 50.0,
        radius: float | None = None,
        min_angle: float = 32.5,
        max_area: float = 20.0,
        target: tuple[float, float, float] | None = None,
        region: ArrayLike | None = None,
        pick: tuple[float, float] | None = None,
        min_opacity: float = 0.1,
        select: str = "",
        select_depth: float = 0.0,
    ) -> int: ...
    def add_turn_layer(
        self,
        view: View,
        *,
        pick: tuple[float, float] | None = None,
        region: ArrayLike | None = None,
        pivot: tuple[float, float, float] | None = None,
        axis: tuple[float, float, float] | None = None,
        gain_az: float = 1.0,
        gain_el: float = 1.0,
        limit_az: tuple[float, float] = (-180.0, 180.0),
        limit_el: tuple[float, float] = (-90.0, 90.0),
        falloff: float | None = None,
        always_on: bool = True,
        width: tuple[float, float] = (15.0, 15.0),
        name: str = "",
        size: Size = (400, 400),
        fov: float = 50.0,
        radius: float | None = None,
        target: tuple[float, float, float] | None = None,
        select_depth: float = 0.0,
        clip: str | None = None,
        time: float = 0.0,
        anchor: str | None = None,
    ) -> int: ...
    def deform(self, view: View, *, clip: str | None = None, time: float | None = None) -> Model: ...
    def bake(
        self, view: View, path: StrPath, *, clip: str | None = None, time: float | None = None
    ) -> None: ...

def render(
    what: Model | Project,
    view: View,
    *,
    size: Size = (800, 800),
    fov: float = 50.0,
    radius: float | None = None,
    camera: OrbitCamera | None = None,
    background: tuple[float, float, float] = (1.0, 1.0, 1.0),
    depth_range: tuple[float, float] | None = None,
    field: Field | None = None,
    deformed: bool = True,
    field_path: Literal["auto", "cpu", "gpu"] = "auto",
    clip: str | None = None,
    time: float = 0.0,
) -> npt.NDArray[np.uint8]: ...
def turntable(
    project: Project,
    path: StrPath,
    *,
    frames: int = 72,
    polar: float = 10.0,
    start: float = 0.0,
    side_by_side: bool = False,
    size: Size = (400, 400),
    fov: float = 50.0,
    fps: float = 24.0,
    field_path: Literal["auto", "cpu", "gpu"] = "auto",
) -> None: ...
def shot(
    project: Project,
    path: StrPath,
    *,
    frames: tuple[int, int] | None = None,
    size: Size | None = None,
    out: StrPath | None = None,
    fps: float | None = None,
    side_by_side: bool = False,
    field_path: Literal["auto", "cpu", "gpu"] = "auto",
) -> list[npt.NDArray[np.uint8]] | None: ...
def read_image(path: StrPath) -> npt.NDArray[np.uint8]: ...
def write_image(path: StrPath, image: ArrayLike) -> None: ...
