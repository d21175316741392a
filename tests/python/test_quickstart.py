"""The README's Python example (python/examples/quickstart.py), run as a user runs it."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import anamorph as am

EXAMPLE = Path(__file__).resolve().parents[2] / "python" / "examples" / "quickstart.py"


def test_quickstart_runs_and_writes_a_project(tmp_path):
    r = subprocess.run([sys.executable, str(EXAMPLE), str(tmp_path)], capture_output=True, text=True,
                       env=os.environ.copy())
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stdout
    project = am.Project.open(tmp_path / "bun.anamorph.json")
    assert [l["name"] for l in project.layers] == ["ears"]
    assert project.model_path == "bun.ply"
    views = [am.read_image(tmp_path / f"view_{a}.png") for a in (0, 30, 90)]
    front = am.read_image(tmp_path / "front.png")
    # The edit shows at the front, and the side view is the undeformed model's.
    assert np.abs(views[0].astype(int) - front).max() > 100
    side = am.render(project, (90, 10), size=(400, 400), deformed=False)
    assert np.abs(views[2].astype(int) - side).max() <= 2
