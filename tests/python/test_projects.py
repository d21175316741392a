"""Projects from Python: a layer added from Python equals the CLI's `edit --add-layer`, layers listed,
enabled, reordered, renamed and removed, files that the CLI reads back, bake equal to `anamorph bake`."""

import json

import numpy as np
import pytest

import anamorph as am
from conftest import DEMO, EARS, FRONT, run_cli


def test_add_layer_equals_cli(cli_project, tmp_path):
    p = am.Project.create(DEMO, tmp_path / "py.anamorph.json")
    assert len(p) == 0 and p.field.is_identity(FRONT)
    index = p.add_layer(FRONT, EARS["handles"], width=(20, 20))
    assert index == 0
    cli = am.Project.open(cli_project)
    a, b = p.layers[0], cli.layers[0]
    assert a["name"] == b["name"] == "layer 1"
    assert a["width"] == (20.0, 20.0) and a["basis"] == "separable" and a["depth_range"] is None
    assert np.array_equal(a["rig"].vertices, b["rig"].vertices)
    assert np.array_equal(a["rig"].weights, b["rig"].weights)
    assert a["rig"].handles == b["rig"].handles
    pts = p.model.splats.positions
    np.testing.assert_array_equal(p.field.evaluate(pts, FRONT, jacobians=False),
                                  cli.field.evaluate(pts, FRONT, jacobians=False))
    # Handles as an array (x, y, dx, dy) are the same script.
    q = am.Project.create(DEMO, tmp_path / "q.anamorph.json")
    arr = np.array([h["at"] + h.get("translate", [0, 0]) for h in EARS["handles"]], np.float64)
    q.add_layer(FRONT, arr, width=(20, 20))
    assert np.array_equal(q.layers[0]["rig"].deformed_vertices, a["rig"].deformed_vertices)


def test_save_reopen_and_cli_reads_it(tmp_path):
    path = tmp_path / "p.anamorph.json"
    p = am.Project.create(DEMO, path)
    p.add_layer(FRONT, EARS, width=(20, 20), name="ears")
    p.add_layer((90, 0), [{"at": [200, 200], "translate": [15, 0]}, {"at": [200, 330]}], name="side",
                depth_range=(0.5, 50), depth_falloff=0.1, geodesic=True, size=(400, 400))
    p.save()
    listing = run_cli("edit", path, "--list").stdout
    assert "1. ears" in listing and "2. side" in listing and "depth range" in listing
    back = am.Project.open(path)
    assert [l["name"] for l in back.layers] == ["ears", "side"]
    assert back.layers[1]["basis"] == "geodesic" and back.layers[1]["depth_range"] == (0.5, 50.0)
    assert back.layers[1]["depth_falloff"] == 0.1
    # Reorder, disable, rename, remove; each shows in the field and in the file.
    back.move_layer(1, 0)
    assert [l["name"] for l in back.layers] == ["side", "ears"]
    back.disable_layer(-1)
    assert back.field.weights(FRONT)[1] == 0.0 and not back.layers[1]["enabled"]
    back.enable_layer(1)
    assert back.field.weights(FRONT)[1] == pytest.approx(1.0)
    back.rename_layer(0, "profile")
    back.remove_layer(1)
    (tmp_path / "moved").mkdir()
    back.save(tmp_path / "moved" / "p2.anamorph.json")
    again = am.Project.open(tmp_path / "moved" / "p2.anamorph.json")
    assert [l["name"] for l in again.layers] == ["profile"] and len(again) == 1
    stored = json.loads((tmp_path / "moved" / "p2.anamorph.json").read_text())
    assert stored["model"]["path"] == DEMO


def test_project_model_file_path_is_reanchored(tmp_path):
    am.save(tmp_path / "bun.ply", am.load("demo:3000"))
    p = am.Project.create(tmp_path / "bun.ply", tmp_path / "a" / "p.anamorph.json")
    (tmp_path / "a").mkdir()
    p.save()
    assert json.loads((tmp_path / "a" / "p.anamorph.json").read_text())["model"]["path"] == "../bun.ply"
    (tmp_path / "b" / "c").mkdir(parents=True)
    p.save(tmp_path / "b" / "c" / "p.anamorph.json")
    assert am.Project.open(tmp_path / "b" / "c" / "p.anamorph.json").model_path == "../../bun.ply"
    assert len(am.Project.open(tmp_path / "b" / "c" / "p.anamorph.json").model.splats) == 3000


def test_bake_equals_cli_bake(cli_project, tmp_path):
    p = am.Project.open(cli_project)
    p.bake((10, 10), tmp_path / "py.ply")
    run_cli("bake", cli_project, "--view", "10,10", "-o", tmp_path / "cli.ply")
    assert (tmp_path / "py.ply").read_bytes() == (tmp_path / "cli.ply").read_bytes()


def test_blend_and_identity_views(cli_project, tmp_path):
    p = am.Project.open(cli_project)
    p.blend = "vdg"
    p.auto_identity_views = False
    p.identity_views = [(180, 0), (90, 45)]
    assert p.field.blend == "vdg"
    p.save(tmp_path / "v.anamorph.json")
    stored = json.loads((tmp_path / "v.anamorph.json").read_text())
    assert stored["blend"] == "vdg" and stored["vdg"]["auto_identity_views"] is False
    assert am.Project.open(tmp_path / "v.anamorph.json").identity_views == [(180.0, 0.0), (90.0, 45.0)]
    assert "vdg identity views: automatic off (0), set 2" in run_cli("edit", tmp_path / "v.anamorph.json", "--list").stdout


def test_region_target_and_pick_equal_the_cli(tmp_path, ears_script):
    # A lasso around the ears (the top of the 400x400 front render): from Python as an (N, 2) array,
    # from the CLI as a polygon file; the same rig, the same field.
    lasso = [[120, 10], [280, 10], [280, 150], [120, 150]]
    (tmp_path / "lasso.json").write_text(json.dumps({"polygon": lasso}))
    cli_path = tmp_path / "cli.anamorph.json"
    run_cli("new", DEMO, "-o", cli_path)
    ears_only = tmp_path / "ears_only.json"
    ears_only.write_text(json.dumps({"handles": EARS["handles"][:2]}))
    run_cli("edit", cli_path, "--add-layer", "--view", "0,10", "--handles", ears_only, "--width", "20,20",
            "--region", tmp_path / "lasso.json", "--target", "0,0.1,0")
    cli = am.Project.open(cli_path)
    p = am.Project.create(DEMO, tmp_path / "py.anamorph.json")
    p.add_layer(FRONT, EARS["handles"][:2], width=(20, 20), region=np.array(lasso, np.float64),
                target=(0, 0.1, 0))
    a, b = p.layers[0]["rig"], cli.layers[0]["rig"]
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.weights, b.weights)
    # The rig lies inside the lasso (its bounding box), so it is much smaller than the whole silhouette.
    assert a.vertices[:, 1].max() <= 150 + 1e-9
    pts = p.model.splats.positions
    moved = p.field.evaluate(pts, FRONT, jacobians=False)
    np.testing.assert_array_equal(moved, cli.field.evaluate(pts, FRONT, jacobians=False))
    still = np.all(moved == pts, axis=1)
    assert still.sum() > 0.5 * len(pts)  # the body, outside the lasso, does not move at all
    # A mask of the wrong size, region and pick together, and a bad target are clear errors.
    with pytest.raises(am.InputError, match="mask"):
        p.add_layer(FRONT, EARS["handles"][:2], region=np.ones((10, 10), np.uint8))
    with pytest.raises(am.InputError, match="not both"):
        p.add_layer(FRONT, EARS["handles"][:2], region=np.array(lasso, float), pick=(200, 60))
    with pytest.raises(am.InputError, match="target"):
        p.add_layer(FRONT, EARS["handles"][:2], target=(0, float("nan"), 0))


def test_mirror_layer_equals_cli(tmp_path):
    path = tmp_path / "p.anamorph.json"
    p = am.Project.create(DEMO, path)
    p.add_layer((40, 0), [{"at": [200, 200], "translate": [15, 0]}, {"at": [200, 330]}], name="side")
    p.save()
    run_cli("edit", path, "--mirror-layer", "1", "--plane", "x")
    plane = p.mirror_layer(0, "x")
    assert plane[:3] == (1.0, 0.0, 0.0)
    cli = am.Project.open(path)
    assert p.layers[1]["name"] == "side (mirror)" == cli.layers[1]["name"]
    np.testing.assert_array_equal(p.layers[1]["rig"].deformed_vertices, cli.layers[1]["rig"].deformed_vertices)
    assert p.field.weights((-40, 0))[1] == pytest.approx(1.0)
    assert p.field.weights((40, 0))[1] < 1e-3
    with pytest.raises(am.InputError, match="out of range"):
        p.mirror_layer(5)
    with pytest.raises(am.InputError, match="zero"):
        p.mirror_layer(0, (0, 0, 0, 1))
    with pytest.raises(am.InputError, match="neither vertical nor horizontal"):
        p.mirror_layer(0, (1, 1, 0, 0))
    assert len(p) == 2


def statue_scene():
    """A red ball (the statue, radius 0.3 at (0, 0.5, 0)) on a grey plinth on a green ground, a blue wall
    behind: one connected silhouette (as the CLI's selection test builds it). Returns the model and each
    splat's part (0 statue, 1 plinth, 2 ground, 3 wall)."""
    pos, col, scale, part = [], [], [], []

    def add(p, c, r, k):
        pos.append(p), col.append(c), scale.append(r), part.append(k)

    n = 6000
    for i in range(n):
        y = 1 - 2 * (i + 0.5) / n
        rr, phi = np.sqrt(1 - y * y), i * 2.39996323
        add((0.3 * rr * np.cos(phi), 0.5 + 0.3 * y, 0.3 * rr * np.sin(phi)), (0.85, 0.15, 0.1), 0.012, 0)
    def frange(a, b, step):  # float32 steps, as the C++ scene's `for (float a = …; a <= b; a += step)`
        a, b, step = np.float32(a), np.float32(b), np.float32(step)
        while a <= b:
            yield float(a)
            a = np.float32(a + step)

    grey = (0.6, 0.6, 0.6)
    for a in frange(-0.25, 0.25, 0.025):
        for y in frange(-1, 0.2, 0.025):
            for p in ((a, y, 0.25), (a, y, -0.25), (0.25, y, a), (-0.25, y, a)):
                add(p, grey, 0.015, 1)
    for a in frange(-0.25, 0.25, 0.025):
        for b in frange(-0.25, 0.25, 0.025):
            add((a, 0.2, b), grey, 0.015, 1)
    for x in frange(-1.5, 1.5, 0.04):
        for z in frange(-1.2, 1.2, 0.04):
            add((x, -1, z), (0.3, 0.55, 0.2), 0.025, 2)
    for x in frange(-1.5, 1.5, 0.04):
        for y in frange(-1, 1.5, 0.04):
            add((x, y, -1.2), (0.25, 0.35, 0.8), 0.025, 3)
    m = len(pos)
    cloud = am.SplatCloud(
        positions=np.array(pos, np.float32),
        log_scales=np.repeat(np.log(np.array(scale, np.float32))[:, None], 3, axis=1),
        rotations=np.tile(np.array([1, 0, 0, 0], np.float32), (m, 1)),
        opacity_logits=np.full(m, np.log(0.95 / 0.05), np.float32),
        sh_dc=((np.array(col, np.float32) - 0.5) / 0.28209479177387814).astype(np.float32),
    )
    return am.Model(splats=cloud), np.array(part)


def test_pick_selects_the_statue_with_grabcut(tmp_path):
    model, part = statue_scene()
    am.save(tmp_path / "scene.ply", model)
    view = (0.0, -3.0)
    cam = am.frame(am.load(tmp_path / "scene.ply"), size=(400, 400))
    centre, top = cam.project(np.array([[0, 0.5, 0.3], [0, 0.65, 0.26]]), view)
    handles = [{"at": [round(top[0], 1), round(top[1], 1)], "translate": [10, 0]}]
    pick = (round(centre[0], 1), round(centre[1], 1))
    moved = {}
    for mode in ("grabcut", "connected"):
        p = am.Project.create(tmp_path / "scene.ply", tmp_path / f"{mode}.anamorph.json")
        p.add_layer(view, handles, pick=pick, select="" if mode == "grabcut" else mode)
        pts = p.model.splats.positions
        d = np.linalg.norm(p.field.evaluate(pts, view, jacobians=False) - pts, axis=1)
        moved[mode] = [d[part == k].max() for k in range(4)]
        if mode == "grabcut":
            assert p.layers[0]["depth_range"] is not None  # the statue's depth span
            p.save()
            cli = tmp_path / "cli.anamorph.json"
            run_cli("new", tmp_path / "scene.ply", "-o", cli)
            (tmp_path / "h.json").write_text(json.dumps({"handles": handles}))
            run_cli("edit", cli, "--add-layer", "--view", "0,-3", "--size", "400x400", "--pick",
                    f"{pick[0]},{pick[1]}", "--handles", tmp_path / "h.json")
            c = am.Project.open(cli)
            np.testing.assert_array_equal(p.layers[0]["rig"].vertices, c.layers[0]["rig"].vertices)
            assert p.layers[0]["depth_range"] == c.layers[0]["depth_range"]
    statue, plinth, ground, wall = moved["grabcut"]
    assert statue > 0.03 and plinth == 0 and ground == 0 and wall == 0, moved
    assert moved["connected"][1] + moved["connected"][3] > 0.01, moved  # the old pick takes them too
    with pytest.raises(am.InputError, match="grabcut"):
        p.add_layer(view, handles, pick=pick, select="magic")


def test_auto_mirror_line_mirrors_across_the_symmetry_plane(tmp_path):
    # The demo bunny is symmetric about x = 0: the automatic line in a front view is (nearly) the
    # image's centre column, so the mirrored ear handle lands at the other ear.
    p = am.Project.create(DEMO, tmp_path / "m.anamorph.json")
    script = {"mirror_line": "auto",
              "handles": [{"at": [160, 60], "translate": [-15, 0]}, {"mirror_of": 0}, {"at": [200, 330]}]}
    p.add_layer(FRONT, script, width=(20, 20))
    h = p.layers[0]["rig"].handles
    (x0, y0), (x1, y1) = h[0]["at"], h[1]["at"]
    assert abs(0.5 * (x0 + x1) - 200) < 3 and abs(y1 - y0) < 1.5
    assert h[1]["translate"][0] == pytest.approx(15, abs=0.5)
    # Without a model (a rig on its own) there is no automatic line.
    with pytest.raises(am.FormatError, match="auto"):
        p.layers[0]["rig"].apply_handles({"mirror_line": "auto", "handles": []})
def test_turn_layer_equals_cli(tmp_path):
    """add_turn_layer makes the layer `edit --add-turn-layer` makes; the ears turn, the feet stay."""
    path = tmp_path / "p.anamorph.json"
    p = am.Project.create(DEMO, path)
    p.save()
    i = p.add_turn_layer(FRONT, pick=(165, 75), limit_az=(-60, 60), gain_el=0, name="ears")
    t = p.layers[i]["turn"]
    assert t["limit_az"] == pytest.approx((-60, 60)) and t["gain_el"] == 0 and t["always_on"]
    run_cli("edit", path, "--add-turn-layer", "--view", "0,10", "--pick", "165,75", "--limit-az", "-60,60",
            "--gain-el", "0", "--name", "ears")
    cli = am.Project.open(path)
    for key in ("pivot", "box_centre", "box_half", "falloff"):
        assert cli.layers[0]["turn"][key] == pytest.approx(t[key], abs=1e-12), key
    pts = p.model.splats.positions
    turned = p.deform((40, 10)).splats.positions
    np.testing.assert_array_equal(p.deform(FRONT).splats.positions, pts)  # no turn at its own view
    feet = pts[:, 1] < pts[:, 1].min() + 0.2 * (pts[:, 1].max() - pts[:, 1].min())
    np.testing.assert_array_equal(turned[feet], pts[feet])
    assert np.abs(turned - pts).max() > 0.05
    with pytest.raises(am.InputError, match="--limit-az"):
        p.add_turn_layer(FRONT, pick=(165, 75), limit_az=(10, -10))
    with pytest.raises(am.InputError, match="pick"):
        p.add_turn_layer(FRONT)
