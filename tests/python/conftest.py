"""Shared fixtures of the Python module's tests: the CLI to compare against, and a small project
authored with the CLI (the demo bunny with 20K Gaussians and one edit: the ears pulled apart)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

CLI = os.environ.get("ANAMORPH_CLI", "")
DATA = Path(os.environ.get("ANAMORPH_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))

REQUIRE_ALL = os.environ.get("ANAMORPH_REQUIRE_ALL") == "1"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With ANAMORPH_REQUIRE_ALL=1 (CI) a skipped test fails: a broken install must not pass as a skip."""
    outcome = yield
    report = outcome.get_result()
    if REQUIRE_ALL and report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        why = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.longrepr = f"ANAMORPH_REQUIRE_ALL=1: this test may not skip here ({why})"


# The README's first edit, at the front view on a 400x400 rig (pixel positions of the demo's ears).
EARS = {
    "handles": [
        {"at": [162, 51], "translate": [-40, -30]},
        {"at": [238, 51], "translate": [40, -30]},
        {"at": [200, 285]},
        {"at": [168, 349]},
        {"at": [232, 349]},
        {"at": [200, 210]},
    ]
}
DEMO = "demo:20000"
FRONT = (0.0, 10.0)


def run_cli(*args, check=True):
    """Runs the CLI; returns the CompletedProcess (text output)."""
    if not CLI or not Path(CLI).exists():
        pytest.skip("the anamorph CLI is not built (ANAMORPH_CLI unset)")
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"anamorph {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
    return r


def cli_error(*args):
    """The CLI's one-line error message for a failing command, without the 'anamorph: error: ' prefix."""
    r = run_cli(*args, check=False)
    assert r.returncode != 0, f"anamorph {args} should have failed"
    line = [ln for ln in r.stderr.splitlines() if ln.startswith("anamorph: error: ")]
    assert line, r.stderr
    return line[-1][len("anamorph: error: "):]


@pytest.fixture(scope="session")
def ears_script(tmp_path_factory):
    path = tmp_path_factory.mktemp("script") / "ears.json"
    path.write_text(json.dumps(EARS))
    return path


@pytest.fixture(scope="session")
def cli_project(tmp_path_factory, ears_script):
    """A project made with the CLI: demo:20000 with the ears layer at the front view (width 20,20)."""
    d = tmp_path_factory.mktemp("cli_project")
    p = d / "bun.anamorph.json"
    run_cli("new", DEMO, "-o", p)
    run_cli("edit", p, "--add-layer", "--view", "0,10", "--width", "20,20", "--handles", ears_script)
    return p
