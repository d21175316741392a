"""Models from Python: splat arrays as views of the cloud's memory, clouds and meshes built from
arrays, and array <-> file round trips for every format we write (bit-exact where the format is)."""

import numpy as np
import pytest

import anamorph as am
from conftest import DATA, run_cli


def random_cloud(n=257, degree=3, seed=0):
    rng = np.random.default_rng(seed)
    k = (degree + 1) ** 2 - 1
    return dict(
        positions=rng.normal(size=(n, 3)).astype(np.float32),
        log_scales=rng.uniform(-6, -2, size=(n, 3)).astype(np.float32),
        rotations=rng.normal(size=(n, 4)).astype(np.float32),
        opacity_logits=rng.normal(size=n).astype(np.float32),
        sh_dc=rng.normal(size=(n, 3)).astype(np.float32),
        sh_rest=rng.normal(scale=0.1, size=(n, k, 3)).astype(np.float32) if k else None,
    )


def test_cloud_arrays_are_views_without_copies():
    model = am.load("demo:1000")
    splats = model.splats
    a, b = splats.positions, splats.positions
    assert a.dtype == np.float32 and a.shape == (1000, 3) and a.flags.c_contiguous
    assert np.shares_memory(a, b)  # both views of the cloud's one buffer
    assert np.shares_memory(model.splats.sh_rest, splats.sh_rest)
    assert splats.sh_rest.shape == (1000, 15, 3) and splats.sh_degree == 3
    a[0] = (5.0, 6.0, 7.0)  # writing into the view edits the model the library sees
    assert np.array_equal(model.splats.positions[0], [5, 6, 7])
    lo, hi = model.bounds
    assert np.allclose(hi, np.maximum(hi, [5, 6, 7])) and hi[2] == pytest.approx(7.0)
    del model, splats, b
    assert a[0, 1] == 6.0  # the view keeps the cloud alive


@pytest.mark.parametrize("degree", [0, 1, 3])
def test_ply_round_trip_is_bit_exact(tmp_path, degree):
    arrays = random_cloud(degree=degree)
    cloud = am.SplatCloud(**arrays)
    assert len(cloud) == 257 and cloud.sh_degree == degree
    am.save(tmp_path / "c.ply", am.Model(splats=cloud))
    back = am.load(tmp_path / "c.ply").splats
    for name in ("positions", "log_scales", "rotations", "opacity_logits", "sh_dc"):
        assert np.array_equal(getattr(back, name), arrays[name]), name
    if degree:
        assert np.array_equal(back.sh_rest, arrays["sh_rest"])
    assert np.allclose(back.scales, np.exp(arrays["log_scales"]))
    assert np.allclose(back.opacities, 1 / (1 + np.exp(-arrays["opacity_logits"])))


def test_gsplat_shapes_and_float64_are_accepted(tmp_path):
    a = random_cloud(n=50, degree=2)
    cloud = am.SplatCloud(
        a["positions"].astype(np.float64), a["log_scales"], a["rotations"],
        a["opacity_logits"][:, None], a["sh_dc"][:, None, :], a["sh_rest"].reshape(50, -1))
    assert cloud.sh_degree == 2
    assert np.array_equal(cloud.positions, a["positions"])
    assert np.array_equal(cloud.sh_rest, a["sh_rest"])
    assert np.array_equal(cloud.sh_dc, a["sh_dc"])


def test_dotsplat_round_trip_keeps_geometry(tmp_path):
    arrays = random_cloud(degree=0)
    am.save(tmp_path / "c.splat", am.Model(splats=am.SplatCloud(**arrays)))
    back = am.load(tmp_path / "c.splat").splats
    assert np.array_equal(back.positions, arrays["positions"])  # float32 in the format
    assert np.allclose(back.log_scales, arrays["log_scales"], atol=1e-5)
    assert back.sh_degree == 0


def test_property_assignment_copies_in():
    cloud = am.SplatCloud(**random_cloud(n=10, degree=0))
    new = np.zeros((10, 3), np.float32)
    cloud.positions = new
    assert np.array_equal(cloud.positions, new) and not np.shares_memory(cloud.positions, new)
    with pytest.raises(am.InputError, match=r"positions: expected an array of shape \(10, 3\)"):
        cloud.positions = np.zeros((9, 3))


def tetra_mesh():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
    return v, f


@pytest.mark.parametrize("ext", ["off", "ply", "obj", "glb"])
def test_mesh_round_trip(tmp_path, ext):
    v, f = tetra_mesh()
    mesh = am.Mesh(v, f.astype(np.int64), name="tetra")
    assert np.shares_memory(mesh.vertices, mesh.vertices) and mesh.faces.dtype == np.int32
    am.save(tmp_path / f"t.{ext}", am.Model(meshes=[mesh]))
    back = am.load(tmp_path / f"t.{ext}")
    assert back.splats is None and len(back.meshes) == 1
    m = back.meshes[0]
    # The same triangles over the same points (writers may renumber vertices).
    tri = lambda vv, ff: sorted(tuple(sorted(map(tuple, vv[t].round(6).tolist()))) for t in ff)
    assert tri(m.vertices, m.faces) == tri(v, f)


def test_up_axis_turns_on_load_and_back_on_save(tmp_path):
    arrays = random_cloud(n=40, degree=1)
    am.save(tmp_path / "a.ply", am.Model(splats=am.SplatCloud(**arrays)))
    turned = am.load(tmp_path / "a.ply", up="-y")
    p = turned.splats.positions
    assert np.array_equal(p[:, 0], arrays["positions"][:, 0])
    assert np.array_equal(p[:, 1], -arrays["positions"][:, 1])
    am.save(tmp_path / "b.ply", turned, up="-y")  # back to the file's frame: bit for bit
    assert (tmp_path / "a.ply").read_bytes() == (tmp_path / "b.ply").read_bytes()


def test_load_save_equals_cli_convert(tmp_path):
    src = DATA / "splats" / "donut_fused.ply"
    if not src.exists():
        pytest.skip(f"{src} is absent (the real test models live in ../shared/data)")
    model = am.load(src)
    assert len(model.splats) > 1000 and np.isfinite(model.splats.positions).all()
    am.save(tmp_path / "py.ply", model)
    run_cli("convert", src, tmp_path / "cli.ply")
    assert (tmp_path / "py.ply").read_bytes() == (tmp_path / "cli.ply").read_bytes()


def test_real_mesh_and_spz_load():
    spz, off = DATA / "splats" / "biker.spz", DATA / "meshes" / "cow.off"
    if not spz.exists() or not off.exists():
        pytest.skip("the real test models in ../shared/data are absent")
    s = am.load(spz).splats
    assert len(s) > 0 and np.isfinite(s.positions).all()
    m = am.load(off).meshes[0]
    assert m.faces.max() < len(m.vertices) and m.faces.shape[1] == 3


def test_demo_model_is_deterministic():
    a = am.demo_model(count=500, sh_degree=1, seed=3)
    b = am.demo_model(count=500, sh_degree=1, seed=3)
    assert np.array_equal(a.splats.positions, b.splats.positions)
    assert am.load("demo:500").splats.sh_degree == 3
    mesh = am.demo_model(splats=False, mesh_resolution=16)
    assert mesh.splats is None and len(mesh.meshes[0].faces) > 100


def test_ply_extras_round_trip_and_are_kept_on_save(tmp_path):
    n = 40
    cloud = am.SplatCloud(**random_cloud(n=n, degree=1))
    assert cloud.extras == {} and cloud.ply_comments == [] and cloud.ply_elements == []
    labels = np.arange(n, dtype=np.uint8)
    feature = np.linspace(-1, 1, n, dtype=np.float32)
    ids = np.arange(n, dtype=np.int32) * -3
    cloud.extras = {"label": labels, "feature_0": feature, "instance": ids, "conf": np.ones(n)}
    cloud.ply_comments = ["comment from python"]
    am.save(tmp_path / "e.ply", am.Model(splats=cloud))
    head = (tmp_path / "e.ply").read_bytes().split(b"end_header")[0].decode()
    assert head.endswith("property uchar label\nproperty float feature_0\nproperty int instance\n"
                         "property double conf\n")
    assert "comment from python\n" in head
    back = am.load(tmp_path / "e.ply").splats
    assert list(back.extras) == ["label", "feature_0", "instance", "conf"]
    assert back.extras["label"].dtype == np.uint8 and np.array_equal(back.extras["label"], labels)
    assert np.array_equal(back.extras["feature_0"], feature)
    assert back.extras["instance"].dtype == np.int32 and np.array_equal(back.extras["instance"], ids)
    assert back.extras["conf"].dtype == np.float64
    assert back.ply_comments == ["comment from python"]
    # Saved again: the same bytes.
    am.save(tmp_path / "f.ply", am.Model(splats=back))
    assert (tmp_path / "f.ply").read_bytes() == (tmp_path / "e.ply").read_bytes()
    # A format without room for them warns, naming them.
    with pytest.warns(UserWarning, match=r"dropped properties label \(uchar\), feature_0 \(float\)"):
        am.save(tmp_path / "e.spz", am.Model(splats=back))
    with pytest.raises(am.InputError, match=r"extras\['bad'\]: expected shape \(40,\)"):
        cloud.extras = {"bad": np.zeros(3, np.float32)}
    with pytest.raises(am.InputError, match="dtype int64 has no PLY type"):
        cloud.extras = {"wide": np.zeros(n, np.int64)}


def test_ply_elements_of_a_trainer_file_survive_load_and_save(tmp_path):
    header = ("ply\nformat binary_little_endian 1.0\ncomment cams\nelement camera 1\nproperty float fx\n"
              "element vertex 2\n" + "".join(f"property float {p}\n" for p in
              ["x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2",
               "rot_0", "rot_1", "rot_2", "rot_3"]) + "property ushort mask\nend_header\n")
    rows = np.zeros((2, 14), np.float32)
    rows[:, 10] = 1
    body = np.float32(600).tobytes()
    for r in range(2):
        body += rows[r].tobytes() + np.uint16(r + 7).tobytes()
    (tmp_path / "t.ply").write_bytes(header.encode() + body)
    cloud = am.load(tmp_path / "t.ply").splats
    assert cloud.ply_elements == [("camera", 1)]
    assert np.array_equal(cloud.extras["mask"], [7, 8])
    am.save(tmp_path / "u.ply", am.Model(splats=cloud))
    assert (tmp_path / "u.ply").read_bytes() == (tmp_path / "t.ply").read_bytes()
