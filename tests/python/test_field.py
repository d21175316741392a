"""The field from Python: values equal to the CLI's bake, Jacobians against finite differences,
per-layer weights, and deform() equal to evaluate()."""

import numpy as np
import pytest

import anamorph as am
from conftest import FRONT, run_cli


@pytest.fixture(scope="module")
def project(cli_project):
    return am.Project.open(cli_project)


def test_evaluate_equals_cli_bake(project, cli_project, tmp_path):
    for view in [(0, 10), (12, 5), (-25, 20)]:
        out = tmp_path / f"bake_{view[0]}.ply"
        run_cli("bake", cli_project, "--view", f"{view[0]},{view[1]}", "-o", out)
        baked = am.load(out).splats.positions
        points = project.model.splats.positions
        pos, jac = project.field.evaluate(points, view)
        assert pos.shape == points.shape and jac.shape == (len(points), 3, 3)
        np.testing.assert_array_equal(pos, baked)
        moved = np.linalg.norm(pos - points, axis=1).max()
        assert moved > 0.05  # the ears moved: the comparison is not of an identity


def test_jacobians_match_finite_differences(project):
    points = project.model.splats.positions.astype(np.float64)
    pos, jac = project.field.evaluate(points, FRONT)
    moved = np.linalg.norm(pos - points, axis=1)
    sample = points[np.argsort(-moved)[:300]]  # where the edit acts most
    h = 1e-3
    fd = np.empty((len(sample), 3, 3))
    for c in range(3):
        step = np.zeros(3)
        step[c] = h
        plus = project.field.evaluate(sample + step, FRONT, jacobians=False).astype(np.float64)
        minus = project.field.evaluate(sample - step, FRONT, jacobians=False).astype(np.float64)
        fd[:, :, c] = (plus - minus) / (2 * h)
    _, j = project.field.evaluate(sample, FRONT)
    err = np.abs(fd - j).max(axis=(1, 2))
    assert np.abs(j - np.eye(3)).max() > 0.1  # a real deformation, not the identity
    # phi is piecewise affine: the few points within h of a triangle edge see a kink.
    assert np.quantile(err, 0.9) < 2e-2, np.quantile(err, [0.5, 0.9, 1.0])
    # The double-precision reference agrees with the float path.
    for p, jj in zip(sample[:20], j[:20]):
        q, jref = project.field.evaluate_point(p, FRONT)
        assert np.allclose(q, project.field.evaluate(p[None], FRONT, jacobians=False)[0], atol=2e-4)
        assert np.allclose(jref, jj, atol=2e-3)


def test_weights_per_layer(project):
    w = project.field.weights(FRONT)
    assert w.shape == (1,) and w[0] == pytest.approx(1.0)
    # One width (20 degrees) away in azimuth: exp(-1/2).
    assert project.field.weights((20, 10))[0] == pytest.approx(np.exp(-0.5), rel=1e-9)
    assert project.field.weights((180, 10))[0] < 1e-6
    assert project.field.is_identity((180, 10)) and project.field.active_layers(FRONT) == [0]


def test_identity_away_from_the_view_and_input_forms(project):
    points = project.model.splats.positions
    np.testing.assert_array_equal(project.field.evaluate(points, (180, 0), jacobians=False), points)
    a = project.field.evaluate(points, FRONT, jacobians=False)
    b = project.field.evaluate(points.astype(np.float64), FRONT, jacobians=False)  # converted once
    c = project.field.evaluate(np.asfortranarray(points), FRONT, jacobians=False)  # non-contiguous
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    assert project.field.evaluate(np.zeros((0, 3), np.float32), FRONT)[0].shape == (0, 3)


def test_deform_equals_evaluate(project):
    deformed = project.field.deform(project.model, FRONT)
    assert np.array_equal(deformed.splats.positions,
                          project.field.evaluate(project.model.splats.positions, FRONT, jacobians=False))
    assert np.array_equal(am.deform(project.model, FRONT, project.field).splats.positions,
                          deformed.splats.positions)
    assert np.array_equal(project.deform(FRONT).splats.positions, deformed.splats.positions)
    # The input is untouched, the covariances changed where the field stretches.
    assert not np.array_equal(deformed.splats.log_scales, project.model.splats.log_scales)


def test_field_is_a_snapshot(cli_project):
    p = am.Project.open(cli_project)
    before = p.field
    p.disable_layer(0)
    assert before.weights(FRONT)[0] == pytest.approx(1.0)  # the old snapshot is unchanged
    assert p.field.weights(FRONT)[0] == 0.0
    assert p.field.is_identity(FRONT)


def _orbit_eye(target, radius, view):
    az, polar = np.radians(view[0]), np.radians(view[1])
    return np.asarray(target, np.float64) + radius * np.array(
        [np.cos(polar) * np.sin(az), np.sin(polar), np.cos(polar) * np.cos(az)])


def test_eye_weighs_layers_about_their_target_as_the_cli(project, cli_project, tmp_path):
    """eye=: a camera that does not orbit the layer's target. The field at (view, eye) equals the CLI's
    bake with --target/--radius (the same camera), and differs from the bare view's."""
    points = project.model.splats.positions
    lo, hi = project.model.bounds
    target = (0.3 * np.asarray(lo, np.float64) + 0.7 * np.asarray(hi, np.float64))  # not the layer's target
    radius = 2.5
    view = (12.0, 5.0)
    eye = _orbit_eye(target, radius, view)
    out = tmp_path / "bake_eye.ply"
    run_cli("bake", cli_project, "--view", f"{view[0]},{view[1]}", "--target", ",".join(repr(float(v)) for v in target),
            "--radius", repr(radius), "-o", out)
    pos = project.field.evaluate(points, view, jacobians=False, eye=eye)
    np.testing.assert_array_equal(pos, am.load(out).splats.positions)
    assert np.abs(pos - project.field.evaluate(points, view, jacobians=False)).max() > 1e-4
    np.testing.assert_array_equal(project.field.deform(project.model, view, eye=eye).splats.positions, pos)
    _, jac = project.field.evaluate(points, view, eye=tuple(eye))  # any 3-sequence, with Jacobians
    assert jac.shape == (len(points), 3, 3)
    w = project.field.weights(view, eye=eye)
    assert w.shape == (1,) and w[0] != pytest.approx(project.field.weights(view)[0], rel=1e-6)
    assert project.field.active_layers(view, eye=eye) == [0]
    # An eye behind the model from the layer's key view: the layer is off, whatever view is passed.
    assert project.field.is_identity(FRONT, eye=_orbit_eye(target, radius, (180, 0)))
    for bad in [(0, 0), (0, 0, np.nan), "abc"]:
        with pytest.raises(am.InputError, match="eye"):
            project.field.evaluate(points[:4], view, eye=bad)
