"""Rigs from Python: built from a mask array with the CLI's options (equal to `anamorph rig`), handle
scripts as dicts or arrays (the script file's semantics), phi and D phi on (N, 2) points."""

import json

import numpy as np
import pytest

import anamorph as am
from conftest import run_cli


def disc_mask(w=200, h=160, r=60):
    y, x = np.mgrid[0:h, 0:w] + 0.5
    return ((x - w / 2) ** 2 + (y - h / 2) ** 2 < r * r).astype(np.uint8) * 255


def test_rig_from_mask_and_handles():
    cam = am.OrbitCamera(size=(200, 160))
    rig = am.Rig.build(disc_mask(), (0, 0), cam, handles=[[100, 80], [100, 40]])
    assert rig.view == (0.0, 0.0) and rig.camera.size == (200, 160)
    assert len(rig.handles) == 2 and rig.weights.shape == (len(rig.vertices), 2)
    assert np.allclose(rig.weights.sum(axis=1), 1.0)
    pts = np.array([[100.0, 80.0], [90.5, 70.25], [10.0, 10.0]])
    at_rest, jac = rig.warp(pts)
    assert np.allclose(at_rest, pts) and np.allclose(jac, np.eye(2))
    result = rig.apply_handles([{"at": [100, 40], "translate": [0, -10]}, {"at": [100, 80]}])
    assert sorted(result["updated"]) == [0, 1] and result["added"] == []
    moved, jac = rig.warp(pts)
    assert np.allclose(moved[0], [100, 80])  # pinned
    assert np.allclose(rig.warp(np.array([[100.0, 40.0]]), jacobians=False), [[100, 30]])
    assert np.allclose(rig.deformed_vertices[rig.handles[1]["vertex"]], [100, 30])
    # D phi against central differences inside the disc.
    h = 1e-4
    for c in range(2):
        e = np.zeros(2)
        e[c] = h
        inner = pts[1:2]  # not on a mesh edge or vertex, where phi has a kink
        fd = (rig.warp(inner + e, jacobians=False) - rig.warp(inner - e, jacobians=False)) / (2 * h)
        assert np.allclose(fd, jac[1:2, :, c], atol=1e-6)
    assert np.abs(jac[1] - np.eye(2)).max() > 1e-3  # the pose really moved it
    assert rig.folded_triangles == []


def test_mask_forms_agree():
    cam = am.OrbitCamera(size=(200, 160))
    m = disc_mask()
    a = am.Rig.build(m, (0, 0), cam)
    b = am.Rig.build(m > 0, (0, 0), cam)
    c = am.Rig.build(m.astype(np.float32) / 255, (0, 0), cam)
    rgba = np.zeros((160, 200, 4), np.uint8)
    rgba[..., 3] = m
    d = am.Rig.build(rgba, (0, 0), cam)
    for r in (b, c, d):
        assert np.array_equal(r.vertices, a.vertices) and np.array_equal(r.triangles, a.triangles)


def test_script_as_dicts_equals_array():
    cam = am.OrbitCamera(size=(200, 160))
    base = am.Rig.build(disc_mask(), (0, 0), cam)
    r1 = am.Rig.build(disc_mask(), (0, 0), cam)
    r1.apply_handles({"handles": [{"at": [100, 40], "translate": [3, -10], "rotate_deg": 15}, {"at": [100, 120]}]})
    r2 = base
    r2.apply_handles(np.array([[100, 40, 3, -10, 15], [100, 120, 0, 0, 0]]))
    assert np.array_equal(r1.deformed_vertices, r2.deformed_vertices)
    assert r1.handles[0]["rotate_deg"] == pytest.approx(15)


def test_rig_equals_cli_rig(tmp_path):
    model = am.load("demo:20000")
    cam = am.frame(model, size=(300, 300))
    image = am.render(model, (30, 10), camera=cam)
    rig = am.Rig.build(image[..., 3], (30, 10), cam, min_angle=30, max_area=40)
    run_cli("rig", "demo:20000", "--view", "30,10", "--size", "300x300", "--min-angle", "30", "--max-area", "40",
            "-o", tmp_path / "rig.json")
    cli = am.Rig.load(tmp_path / "rig.json")
    assert np.array_equal(rig.vertices, cli.vertices) and np.array_equal(rig.triangles, cli.triangles)
    assert cli.view == pytest.approx((30, 10))
    # Saved from Python, read by the CLI's warp.
    rig.save(tmp_path / "py_rig.json", model="demo:20000")
    (tmp_path / "s.json").write_text(json.dumps({"handles": [{"at": [150, 150]}]}))
    run_cli("warp", tmp_path / "py_rig.json", "--handles", tmp_path / "s.json", "-o", tmp_path / "warped.json")
    assert len(am.Rig.load(tmp_path / "warped.json").handles) == 1


def test_bones_cages_and_cuts():
    cam = am.OrbitCamera(size=(200, 160))
    rig = am.Rig.build(disc_mask(), (0, 0), cam, handles=[[70, 80]])
    result = rig.apply_handles([
        {"bone": [[100, 60], [100, 110]], "rotate_deg": 30, "translate": [2, 1]},
        {"bone": [[110, 115], [130, 125]], "parent": 0, "rotate_deg": -10},
        {"cage": [[130, 50], [150, 55], [140, 75]], "moves": [[0, 0], [4, 3], [0, 0]]},
        {"cut": [[60, 100], [80, 130]]},
    ])
    assert len(result["added"]) == 2 + 3
    assert [b["parent"] for b in rig.bones] == [None, 0]
    assert rig.bones[0]["bone"] == ((100.0, 60.0), (100.0, 110.0))
    assert rig.cages[0]["cage"][1] == (150.0, 55.0) and len(rig.cages[0]["handles"]) == 3
    assert rig.cuts == [[(60.0, 100.0), (80.0, 130.0)]]
    w = rig.weights
    assert w.min() >= 0 and w.max() <= 1 and np.allclose(w.sum(axis=1), 1.0)
    # Every rig vertex on the first bone turns 30 degrees about its first point.
    v = rig.vertices
    on = np.abs(v[:, 0] - 100) < 1e-6
    on &= (v[:, 1] >= 60) & (v[:, 1] <= 110)
    assert on.sum() >= 5
    assert np.all(w[on, rig.bones[0]["handle"]] == 1.0)
    a = np.radians(30)
    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    want = (v[on] - [100, 60]) @ r.T + [100, 60] + [2, 1]
    assert np.allclose(rig.deformed_vertices[on], want, atol=1e-9)
