"""Every attribute array of a splat cloud loaded from every format we read (.ply, .splat, .spz,
PlayCanvas compressed.ply), at SH degrees 0 to 3 where the format holds them: shape and dtype, and the
values against the cloud that was written (within each format's quantisation)."""

import os

import numpy as np
import pytest

import anamorph as am
from conftest import DATA, run_cli

N = 2000


def expect_arrays(cloud, n, degree):
    """The shapes and dtypes the API documents, for a cloud of n splats with SH degree `degree`."""
    k = (degree + 1) ** 2 - 1
    assert len(cloud) == n and cloud.sh_degree == degree
    shapes = {
        "positions": (n, 3),
        "log_scales": (n, 3),
        "rotations": (n, 4),
        "opacity_logits": (n,),
        "sh_dc": (n, 3),
        "sh_rest": (n, k, 3),
        "scales": (n, 3),
        "opacities": (n,),
    }
    for name, shape in shapes.items():
        a = getattr(cloud, name)
        assert isinstance(a, np.ndarray), name
        assert a.dtype == np.float32, (name, a.dtype)
        assert a.shape == shape, (name, a.shape, shape)
        assert np.isfinite(a).all(), name
    normals = cloud.normals
    assert normals is None or (normals.dtype == np.float32 and normals.shape == (n, 3))


def demo_cloud(degree):
    return am.demo_model(count=N, sh_degree=degree, seed=3).splats


def require(path):
    if not path.exists():
        if os.environ.get("ANAMORPH_REQUIRE_ALL") == "1":
            pytest.fail(f"{path} is missing (ANAMORPH_REQUIRE_ALL=1)")
        pytest.skip(f"{path} is missing (the shared data set is not here)")
    return path


@pytest.mark.parametrize("degree", [0, 1, 2, 3])
def test_ply_every_degree(tmp_path, degree):
    src = demo_cloud(degree)
    am.save(tmp_path / "c.ply", am.Model(splats=src))
    back = am.load(tmp_path / "c.ply").splats
    expect_arrays(back, N, degree)
    assert np.array_equal(back.sh_rest, src.sh_rest)  # the 3DGS PLY is float32: bit-exact
    assert np.array_equal(back.positions, src.positions)


@pytest.mark.parametrize("degree", [0, 1, 2, 3])
def test_spz_every_degree(tmp_path, degree):
    src = demo_cloud(degree)
    am.save(tmp_path / "c.spz", am.Model(splats=src))
    back = am.load(tmp_path / "c.spz").splats
    expect_arrays(back, N, degree)
    # .spz quantises SH to 8 bits (degree 1 in steps of 1/16, degrees 2 and 3 of 1/8, in [-1, 1]).
    assert np.allclose(back.sh_rest, np.clip(src.sh_rest, -1, 1), atol=0.08)


def test_spz_written_by_the_cli(tmp_path):
    run_cli("convert", f"demo:{N}", tmp_path / "c.spz")
    expect_arrays(am.load(tmp_path / "c.spz").splats, N, 3)


@pytest.mark.parametrize("degree", [0, 3])
def test_dotsplat_is_degree_0(tmp_path, degree):
    # .splat stores colour only: any cloud comes back at degree 0, sh_rest (N, 0, 3).
    am.save(tmp_path / "c.splat", am.Model(splats=demo_cloud(degree)))
    back = am.load(tmp_path / "c.splat").splats
    expect_arrays(back, N, 0)
    assert back.sh_rest.size == 0


def test_dotsplat_written_by_the_cli(tmp_path):
    run_cli("convert", f"demo:{N}", tmp_path / "c.splat")
    expect_arrays(am.load(tmp_path / "c.splat").splats, N, 0)


@pytest.mark.parametrize(
    "name", ["guitar.compressed.ply", "biker.spz", "donut_fused.ply", "pc_short.ply"])
def test_shared_data_files(name):
    path = require(DATA / "splats" / name)
    cloud = am.load(path).splats
    assert cloud is not None
    expect_arrays(cloud, len(cloud), cloud.sh_degree)
    if name.endswith(".compressed.ply"):
        # PlayCanvas compressed.ply: SH rest stored per degree, any of 0 to 3.
        assert cloud.sh_degree in (0, 1, 2, 3)
