"""A shot rendered on a Dask cluster (python3-distributed): a 2-worker LocalCluster renders chunks of
frames with anamorph.shot, one task per chunk, gathered in order; the frames equal the single-process
render's bit for bit. Skips without dask.distributed (fails under ANAMORPH_REQUIRE_ALL=1)."""

import json
import os

import numpy as np
import pytest

import anamorph as am

try:
    from dask.distributed import Client, LocalCluster
except ImportError:  # pragma: no cover - depends on the machine
    Client = LocalCluster = None

KEYS = {"fps": 8, "keys": [{"t": 0, "view": [-30, 10]}, {"t": 0.5, "view": [0, 20]}, {"t": 1, "view": [30, 10]}]}


def render_chunk(project_file, path_file, first, last):
    """One farm task: open the project and render frames first..last (inclusive) of the shot."""
    return am.shot(am.Project.open(project_file), path_file, frames=(first, last), size=(32, 32), field_path="cpu")


def test_dask_local_cluster_renders_the_same_frames(cli_project, tmp_path):
    if LocalCluster is None:
        if os.environ.get("ANAMORPH_REQUIRE_ALL") == "1":
            pytest.fail("dask.distributed is not installed (Debian: python3-distributed)")
        pytest.skip("dask.distributed is not installed (Debian: python3-distributed)")
    path_file = tmp_path / "path.json"
    path_file.write_text(json.dumps(KEYS))
    whole = am.shot(am.Project.open(cli_project), path_file, size=(32, 32), field_path="cpu")
    assert len(whole) == 9
    chunks = [(a, min(a + 2, 8)) for a in range(0, 9, 3)]
    # Threads, not processes: the workers share this process (and its GL context, used in turn).
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        futures = client.map(render_chunk, [str(cli_project)] * len(chunks), [str(path_file)] * len(chunks),
                             [a for a, _ in chunks], [b for _, b in chunks], pure=False)
        results = client.gather(futures)
        assert len({w for w in client.scheduler_info()["workers"]}) == 2
    frames = [f for chunk in results for f in chunk]
    assert len(frames) == len(whole)
    for a, b in zip(frames, whole):
        np.testing.assert_array_equal(a, b)
