"""anamorph.shot: the deformed model along a camera path, as `anamorph shot` renders it (the same
frames, bit for bit), as arrays or into a folder named by the shot's frame numbers; chunks of a shot
rendered apart (as a farm or a Dask cluster would) equal the whole."""

import json

import numpy as np
import pytest

import anamorph as am
from conftest import run_cli

KEYS = {
    "fps": 6,
    "keys": [
        {"t": 0, "view": [0, 10]},
        {"t": 0.5, "view": [30, 15]},
        {"t": 1, "position": [1.5, 0.6, 2.0], "target": [0, 0.3, 0], "fov": 45},
    ],
}


@pytest.fixture(scope="module")
def path_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("path") / "path.json"
    p.write_text(json.dumps(KEYS))
    return p


def test_shot_arrays_equal_cli_frames(cli_project, path_file, tmp_path):
    p = am.Project.open(cli_project)
    frames = am.shot(p, path_file, frames=(2, 4), size=(48, 40), field_path="cpu")
    assert len(frames) == 3 and frames[0].shape == (40, 48, 4) and frames[0].dtype == np.uint8
    run_cli("shot", cli_project, "--path", path_file, "--frames", "2:4", "--size", "48x40", "--field", "cpu",
            "-o", str(tmp_path / "cli") + "/")
    names = sorted(f.name for f in (tmp_path / "cli").iterdir())
    assert names == ["frame_0002.png", "frame_0003.png", "frame_0004.png"]
    for image, name in zip(frames, names):
        np.testing.assert_array_equal(image[..., :3], am.read_image(tmp_path / "cli" / name)[..., :3])
    # Into a folder: the same names.
    am.shot(p, path_file, frames=(2, 4), size=(48, 40), out=str(tmp_path / "py") + "/", field_path="cpu")
    assert sorted(f.name for f in (tmp_path / "py").iterdir()) == names


def test_chunks_equal_the_whole_shot(cli_project, path_file):
    p = am.Project.open(cli_project)
    whole = am.shot(p, path_file, size=(32, 32), field_path="cpu")
    assert len(whole) == 7  # 0 … 1 s at 6 fps
    chunks = [am.shot(p, path_file, frames=(a, min(a + 2, 6)), size=(32, 32), field_path="cpu") for a in (0, 3, 6)]
    joined = [f for c in chunks for f in c]
    assert len(joined) == len(whole)
    for a, b in zip(joined, whole):
        np.testing.assert_array_equal(a, b)
    # The camera moves: the first and last frames differ.
    assert np.abs(whole[0].astype(int) - whole[-1].astype(int)).mean() > 1


def test_shot_errors(cli_project, path_file, tmp_path):
    p = am.Project.open(cli_project)
    with pytest.raises(am.InputError, match="outside the shot's frames 0:6"):
        am.shot(p, path_file, frames=(5, 9), size=(8, 8))
    bad = tmp_path / "bad.json"
    bad.write_text('{"keys": [{"t": 1, "view": [0, 0]}, {"t": 0.5, "view": [10, 0]}]}')
    with pytest.raises(am.InputError, match="key 1: times must increase"):
        am.shot(p, bad, size=(8, 8))
    unknown = tmp_path / "unknown.json"
    unknown.write_text("{}")
    with pytest.raises(am.FormatError, match="unknown format"):
        am.shot(p, unknown)
