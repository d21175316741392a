"""Every error path of the module: our exception types (ValueError / OSError subclasses), the CLI's
messages for the same errors, and clear messages for bad arrays (shape, dtype, finiteness)."""

import json

import numpy as np
import pytest

import anamorph as am
from conftest import DEMO, EARS, FRONT, cli_error


def test_exception_hierarchy():
    assert issubclass(am.InputError, ValueError) and issubclass(am.InputError, am.Error)
    assert issubclass(am.IoError, OSError) and issubclass(am.IoError, am.Error)
    assert issubclass(am.FormatError, am.IoError) and issubclass(am.Error, RuntimeError)


def test_missing_file_same_message_as_cli(tmp_path):
    missing = tmp_path / "nope.ply"
    with pytest.raises(am.IoError) as e:
        am.load(missing)
    assert isinstance(e.value, OSError) and str(missing) in str(e.value)
    assert str(e.value) == cli_error("info", missing)


def test_malformed_ply_same_message_as_cli(tmp_path):
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1\npXoperty float y\nend_header\n")
    with pytest.raises(am.FormatError) as e:
        am.load(bad)
    assert "pXoperty" in str(e.value)
    assert str(e.value) == cli_error("info", bad)


def test_bad_project_files(tmp_path):
    newer = tmp_path / "newer.anamorph.json"
    newer.write_text(json.dumps({"format": "anamorph-project", "version": 99, "model": {"path": "demo"},
                                 "layers": []}))
    with pytest.raises(am.FormatError) as e:
        am.Project.open(newer)
    assert "newer" in str(e.value) and str(e.value) == cli_error("edit", newer, "--list")
    with pytest.raises(am.IoError):
        am.Project.open(tmp_path / "none.anamorph.json")
    with pytest.raises(am.FormatError):
        am.Rig.load(newer)


def test_views_and_sizes():
    field = am.Field()
    pts = np.zeros((2, 3), np.float32)
    with pytest.raises(am.InputError, match=r"view: polar angle \(elevation\) must lie in \[-90, 90\] degrees"):
        field.evaluate(pts, (0, 95))
    for bad in [(1,), "0,10", (0, float("nan")), (True, 0), None]:
        with pytest.raises(am.InputError, match=r"view: expected \(azimuth, polar\) in degrees"):
            field.weights(bad)
    model = am.load("demo:500")
    for bad in [(0, 10), (10.5, 10), (20000, 10)]:
        with pytest.raises(am.InputError, match="size: image size must be whole numbers in"):
            am.render(model, FRONT, size=bad)
    with pytest.raises(am.InputError, match=r"depth_range: need 0 <= near < far"):
        am.render(model, FRONT, size=(8, 8), depth_range=(3, 1))
    with pytest.raises(am.InputError, match="background: colour components must lie in 0..255"):
        am.render(model, FRONT, size=(8, 8), background=(300, 0, 0))
    with pytest.raises(am.InputError, match="render: expected a Model or a Project"):
        am.render("demo", FRONT)
    with pytest.raises(am.InputError, match="field_path"):
        am.render(model, FRONT, size=(8, 8), field_path="tpu")


def test_array_checks():
    field = am.Field()
    with pytest.raises(am.InputError, match=r"points: expected an array of shape \(N, 3\), got shape \(4, 2\)"):
        field.evaluate(np.zeros((4, 2)), FRONT)
    with pytest.raises(am.InputError, match=r"points: expected an array of real numbers .* got dtype complex128"):
        field.evaluate(np.zeros((4, 3), complex), FRONT)
    with pytest.raises(am.InputError, match="points: expected an array, got None"):
        field.evaluate(None, FRONT)
    with pytest.raises(am.InputError, match="point 2 is not finite"):
        field.evaluate(np.array([[0, 0, 0], [1, 1, 1], [np.nan, 0, 0]]), FRONT)
    with pytest.raises(am.InputError, match="does not fit in float32"):
        field.evaluate(np.array([[1e300, 0, 0]]), FRONT)
    n = 5
    ok = dict(positions=np.zeros((n, 3)), log_scales=np.zeros((n, 3)), rotations=np.tile([1.0, 0, 0, 0], (n, 1)),
              opacity_logits=np.zeros(n), sh_dc=np.zeros((n, 3)))
    am.SplatCloud(**ok)
    with pytest.raises(am.InputError, match=r"log_scales: row 3 is not finite"):
        am.SplatCloud(**{**ok, "log_scales": np.where(np.arange(15).reshape(5, 3) == 10, np.inf, 0.0)})
    with pytest.raises(am.InputError, match=r"rotations: expected an array of shape \(5, 4\), got shape \(5, 3\)"):
        am.SplatCloud(**{**ok, "rotations": np.zeros((n, 3))})
    with pytest.raises(am.InputError, match="sh_rest: 5 coefficients per channel is no SH degree"):
        am.SplatCloud(**ok, sh_rest=np.zeros((n, 5, 3)))
    with pytest.raises(am.InputError, match=r"faces: face 1 has vertex index 7 outside \[0, 3\)"):
        am.Mesh(np.zeros((3, 3)), [[0, 1, 2], [0, 1, 7]])
    with pytest.raises(am.InputError, match="faces: expected an array of integers, got dtype float64"):
        am.Mesh(np.zeros((3, 3)), np.zeros((1, 3)))
    with pytest.raises(am.InputError, match="mask: expected an array of shape"):
        am.Rig.build(np.zeros((4, 4, 4, 4)), FRONT, am.OrbitCamera(size=(4, 4)))
    with pytest.raises(am.InputError, match=r"mask: float values must lie in \[0, 1\]"):
        am.Rig.build(np.full((4, 4), 2.0), FRONT, am.OrbitCamera(size=(4, 4)))
    with pytest.raises(am.InputError, match="mask: its size 4x4 differs from the camera's 8x8"):
        am.Rig.build(np.zeros((4, 4), np.uint8), FRONT, am.OrbitCamera(size=(8, 8)))
    with pytest.raises(am.InputError, match="image: expected a uint8 array"):
        am.write_image("x.png", np.zeros((4, 4), np.float32))


def test_library_errors_keep_their_messages(tmp_path):
    with pytest.raises(am.InputError, match="covers nothing|nothing covered|no pixel"):
        am.Rig.build(np.zeros((50, 50), np.uint8), FRONT, am.OrbitCamera(size=(50, 50)))
    with pytest.raises(am.InputError):
        am.OrbitCamera(radius=-1)
    with pytest.raises(am.InputError):
        am.save(tmp_path / "x.obj", am.load("demo:100"))  # splats to a mesh format
    assert not (tmp_path / "x.obj").exists()  # no half-written file
    with pytest.raises(am.IoError):
        am.save(tmp_path / "x.xyz", am.load("demo:100"))
    with pytest.raises(am.InputError, match="'\\+w'|up"):
        am.load("demo:100", up="+w")
    with pytest.raises(am.InputError):
        am.load("demo:0")


def test_project_errors(tmp_path, ears_script):
    p = am.Project.create(DEMO, tmp_path / "p.anamorph.json")
    with pytest.raises(am.InputError, match=r"layer 0 out of range \(the project has 0 layers; indices from 0\)"):
        p.remove_layer(0)
    with pytest.raises(am.InputError, match="blend: expected"):
        p.blend = "mix"
    with pytest.raises(am.InputError, match="width"):
        p.add_layer(FRONT, EARS, width=(0, 20))
    # A bad handle script: the message of the CLI for the same script, naming "handles" for the file.
    bad = {"handles": [{"at": [162, 51], "translat": [1, 2]}]}
    with pytest.raises(am.FormatError) as e:
        p.add_layer(FRONT, bad)
    script = tmp_path / "bad.json"
    script.write_text(json.dumps(bad))
    cli_project = tmp_path / "c.anamorph.json"
    from conftest import run_cli
    run_cli("new", DEMO, "-o", cli_project)
    cli = cli_error("edit", cli_project, "--add-layer", "--view", "0,10", "--handles", script)
    assert str(e.value) == cli.replace(str(script), "handles"), (str(e.value), cli)
    with pytest.raises(am.FormatError, match="outside"):
        p.add_layer(FRONT, [{"at": [500, 10]}])
    with pytest.raises(am.InputError, match="handles: every value must be a finite number"):
        p.add_layer(FRONT, [{"at": [float("nan"), 10]}])
    with pytest.raises(am.InputError, match=r"handles: expected an array of shape \(N, 2\), \(N, 4\) or \(N, 5\)"):
        p.add_layer(FRONT, np.zeros((2, 3)))
    with pytest.raises(am.InputError, match="depth_range"):
        p.add_layer(FRONT, EARS, depth_range=(2, 1))
    assert len(p) == 0  # nothing was added by the failed calls
    with pytest.raises(am.InputError, match="frames must lie in"):
        am.turntable(p, tmp_path / "t.gif", frames=0)
    with pytest.raises(am.InputError):
        am.turntable(p, tmp_path / "t.avi", frames=1, size=(8, 8))
    assert not (tmp_path / "t.avi").exists()
    with pytest.raises(am.IoError):
        am.Project.create(tmp_path / "missing.ply", tmp_path / "q.anamorph.json")
