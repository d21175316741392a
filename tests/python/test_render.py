"""Rendering from Python: images equal to `anamorph render` (plain and with -p), the undeformed switch,
and turntables written as `anamorph turntable` writes them."""

import numpy as np
import pytest

import anamorph as am
from conftest import DEMO, run_cli


def test_render_equals_cli(tmp_path):
    model = am.load(DEMO)
    img = am.render(model, (30, 10), size=(160, 120), background=(0.2, 0.3, 0.4))
    assert img.shape == (120, 160, 4) and img.dtype == np.uint8
    run_cli("render", DEMO, "--view", "30,10", "--size", "160x120", "--background", "0.2,0.3,0.4",
            "-o", tmp_path / "cli.png")
    cli = am.read_image(tmp_path / "cli.png")
    assert cli.shape == img.shape
    np.testing.assert_array_equal(img, cli)
    assert (img[..., 3] > 0).mean() > 0.1  # the bunny is in the picture


def test_render_project_equals_cli_render_p(cli_project, tmp_path):
    p = am.Project.open(cli_project)
    img = am.render(p, (0, 10), size=(200, 200))
    run_cli("render", DEMO, "-p", cli_project, "--view", "0,10", "--size", "200x200", "-o", tmp_path / "cli.png")
    np.testing.assert_array_equal(img, am.read_image(tmp_path / "cli.png"))
    rest = am.render(p, (0, 10), size=(200, 200), deformed=False)
    np.testing.assert_array_equal(rest, am.render(p.model, (0, 10), size=(200, 200)))
    assert np.abs(img.astype(int) - rest).max() > 100  # the ears moved
    # A Field passed with a Model is the same as the project.
    np.testing.assert_array_equal(am.render(p.model, (0, 10), size=(200, 200), field=p.field), img)


def test_render_depth_range_and_camera(tmp_path):
    model = am.load(DEMO)
    cam = am.frame(model, size=(100, 100))
    full = am.render(model, (0, 0), camera=cam)
    cut = cam.radius - 0.3  # only the parts in front of the bunny's middle (muzzle, belly, arms)
    near = am.render(model, (0, 0), camera=cam, depth_range=(0.0, cut))
    assert (near[..., 3] > 0).sum() < 0.9 * (full[..., 3] > 0).sum()
    run_cli("render", DEMO, "--view", "0,0", "--size", "100x100", "--depth-range", f"0,{cut!r}",
            "-o", tmp_path / "cli.png")
    np.testing.assert_array_equal(near, am.read_image(tmp_path / "cli.png"))


def test_turntable_to_folder_equals_cli(cli_project, tmp_path):
    p = am.Project.open(cli_project)
    am.turntable(p, str(tmp_path / "py") + "/", frames=3, size=(64, 64), side_by_side=True)
    run_cli("turntable", cli_project, "-o", str(tmp_path / "cli") + "/", "--frames", "3", "--size", "64x64",
            "--side-by-side")
    py_frames = sorted((tmp_path / "py").iterdir())
    cli_frames = sorted((tmp_path / "cli").iterdir())
    assert [f.name for f in py_frames] == [f.name for f in cli_frames] and len(py_frames) == 3
    for a, b in zip(py_frames, cli_frames):
        np.testing.assert_array_equal(am.read_image(a), am.read_image(b))
        assert am.read_image(a).shape[1] == 128  # side by side


def test_turntable_gif(cli_project, tmp_path):
    am.turntable(am.Project.open(cli_project), tmp_path / "t.gif", frames=2, size=(32, 32))
    assert (tmp_path / "t.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert [f.name for f in tmp_path.iterdir()] == ["t.gif"]  # no temporary left


def test_image_round_trip(tmp_path):
    img = np.random.default_rng(1).integers(0, 256, size=(7, 9, 4), dtype=np.uint8)
    am.write_image(tmp_path / "i.png", img)
    np.testing.assert_array_equal(am.read_image(tmp_path / "i.png"), img)
    am.write_image(tmp_path / "g.png", img[..., 0])
    assert am.read_image(tmp_path / "g.png").shape == (7, 9, 1)
