"""Skinned characters from Python: the skeleton, skin weights and clips of a loaded glTF, posing equal to
`anamorph bake --clip --time`, `render(clip=, time=)` equal to `anamorph render --clip --time`, layers'
pose and anchor, a .glb round trip keeping joints, weights and clips, and splats bound to the skeleton
(`anamorph.bind`, as `anamorph bind`)."""

import numpy as np
import pytest

import anamorph as am
from conftest import EARS, run_cli

CLIP = "turn_and_wave"


@pytest.fixture(scope="module")
def character():
    return am.load("demo-character")


def splats_at_vertices(mesh, stride=1):
    v = np.ascontiguousarray(mesh.vertices[::stride], dtype=np.float32)
    n = len(v)
    rot = np.zeros((n, 4), np.float32)
    rot[:, 0] = 1
    return am.Model(am.SplatCloud(v, np.full((n, 3), np.log(0.01), np.float32), rot,
                                  np.full(n, 3.0, np.float32), np.full((n, 3), 0.5, np.float32)))


def test_skeleton_weights_and_clips(character):
    sk = character.skeleton
    assert sk["names"] == ["root", "body", "head", "ear_l", "ear_r", "arm_l", "arm_r"]
    assert sk["parents"].tolist() == [-1, 0, 1, 2, 2, 1, 1]
    assert sk["local"].shape == (7, 4, 4) and sk["inverse_binds"].shape == (7, 4, 4)
    # Rest pose = bind pose: each joint's rest transform times its inverse bind is the identity.
    np.testing.assert_allclose(sk["rest"] @ sk["inverse_binds"], np.broadcast_to(np.eye(4), (7, 4, 4)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(sk["rotations"], axis=1), 1.0)
    joints, weights = character.meshes[0].skin
    assert joints.shape == weights.shape == (len(character.meshes[0].vertices), 8)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-6)
    assert joints.max() < 7
    (clip,) = character.clips
    assert clip["name"] == CLIP and clip["duration"] == 4.0
    assert {c["joint"] for c in clip["channels"]} >= {"root", "arm_r"}
    assert {c["interpolation"] for c in clip["channels"]} >= {"LINEAR", "CUBICSPLINE"}
    assert am.load("demo-mesh").skeleton is None and am.load("demo-mesh").meshes[0].skin is None


def test_pose_mesh_equals_cli_bake(character, tmp_path):
    posed = character.pose_mesh(CLIP, 1.0)
    run_cli("new", "demo-character", "-o", tmp_path / "p.anamorph.json")
    run_cli("bake", tmp_path / "p.anamorph.json", "--view", "0,0", "--clip", CLIP, "--time", "1",
            "-o", tmp_path / "posed.ply")
    baked = am.load(tmp_path / "posed.ply").meshes[0]
    assert baked.vertices.shape == posed.vertices.shape
    np.testing.assert_allclose(baked.vertices, posed.vertices, atol=1e-6)
    assert np.abs(posed.vertices - character.meshes[0].vertices).max() > 0.1  # it moved
    # Model.pose gives the same mesh, as a still model; the joints at that time move the root's child.
    still = character.pose(CLIP, 1.0)
    assert still.skeleton is None
    np.testing.assert_array_equal(still.meshes[0].vertices, baked.vertices)
    world = character.joint_transforms(CLIP, 1.0)
    assert world.shape == (7, 4, 4)
    with pytest.raises(am.InputError, match="turn_and_wave"):
        character.pose("walk", 1.0)


def test_render_at_a_time_equals_cli(character, tmp_path):
    img = am.render(character, (20, 10), size=(120, 120), clip=CLIP, time=1.0)
    run_cli("render", "demo-character", "--view", "20,10", "--size", "120x120", "--clip", CLIP, "--time", "1",
            "-o", tmp_path / "cli.png")
    cli = am.read_image(tmp_path / "cli.png")
    assert np.abs(img.astype(int) - cli).max() <= 1
    rest = am.render(character, (20, 10), size=(120, 120))
    assert (np.abs(img[..., 3].astype(int) - rest[..., 3]) > 128).mean() > 0.01  # posed, not at rest


def test_glb_round_trip_keeps_joints_weights_and_clips(character, tmp_path):
    # glTF stores floats: the built-in (double) rig rounds once, then a file read and written again is
    # bit-exact.
    am.save(tmp_path / "bun.glb", character)
    first = am.load(tmp_path / "bun.glb")
    am.save(tmp_path / "again.glb", first)
    back = am.load(tmp_path / "again.glb")
    for key in ("parents", "translations", "rotations", "scales", "inverse_binds"):
        np.testing.assert_allclose(first.skeleton[key], character.skeleton[key], atol=1e-7)
        np.testing.assert_array_equal(back.skeleton[key], first.skeleton[key])
    assert back.skeleton["names"] == first.skeleton["names"] == character.skeleton["names"]
    for a, b, c in zip(back.meshes[0].skin, first.meshes[0].skin, character.meshes[0].skin):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(b, c)
    assert back.clips == first.clips
    assert [c["name"] for c in first.clips] == [c["name"] for c in character.clips]


def test_layer_pose_and_anchor(tmp_path):
    p = am.Project.create("demo-character", tmp_path / "c.anamorph.json")
    p.add_layer((0, 10), EARS, width=(20, 20))
    assert p.layers[0]["pose"] is None and p.layers[0]["anchor"] is None
    p.set_layer_pose(0, CLIP, 1.5)
    p.set_layer_anchor(0, "head")
    assert p.layers[0]["pose"] == (CLIP, 1.5) and p.layers[0]["anchor"] == "head"
    with pytest.raises(am.InputError, match="ear_l"):
        p.set_layer_anchor(0, "tail")
    with pytest.raises(am.InputError, match=CLIP):
        p.set_layer_pose(0, "walk", 1.0)
    p.save()
    again = am.Project.open(tmp_path / "c.anamorph.json")
    assert again.layers[0]["pose"] == (CLIP, 1.5) and again.layers[0]["anchor"] == "head"
    # The project's deformation at a time equals `anamorph bake --clip --time`.
    run_cli("bake", tmp_path / "c.anamorph.json", "--view", "0,10", "--clip", CLIP, "--time", "1.5",
            "-o", tmp_path / "baked.ply")
    baked = am.load(tmp_path / "baked.ply").meshes[0]
    mine = again.deform((0, 10), clip=CLIP, time=1.5).meshes[0]
    np.testing.assert_allclose(mine.vertices, baked.vertices, atol=1e-6)
    posed = again.model.pose_mesh(CLIP, 1.5)
    assert np.abs(mine.vertices - posed.vertices).max() > 0.02  # the layer acts at its own pose and view
    p.set_layer_pose(0, None)
    p.set_layer_anchor(0, None)
    assert p.layers[0]["pose"] is None and p.layers[0]["anchor"] is None


def test_turn_layer_at_a_time_equals_cli(tmp_path):
    """add_turn_layer(clip=, time=, anchor=) makes the layer `edit --add-turn-layer --clip --time --anchor`
    makes, on the character posed there; it turns the ear away from its view and rides on the head."""
    path = tmp_path / "t.anamorph.json"
    p = am.Project.create("demo-character", path)
    p.save()
    # At 2 s the bunny has turned half round: its face is seen from (180, 0); its left ear on the right.
    args = dict(pick=(115, 50), size=(200, 200), limit_az=(-60, 60), gain_el=0, name="ear")
    i = p.add_turn_layer((180, 0), clip=CLIP, time=2.0, anchor="head", **args)
    assert p.layers[i]["pose"] == (CLIP, 2.0) and p.layers[i]["anchor"] == "head"
    run_cli("edit", path, "--add-turn-layer", "--view", "180,0", "--size", "200x200", "--pick", "115,50",
            "--limit-az", "-60,60", "--gain-el", "0", "--name", "ear", "--clip", CLIP, "--time", "2",
            "--anchor", "head")
    cli = am.Project.open(path)
    assert cli.layers[0]["pose"] == (CLIP, 2.0) and cli.layers[0]["anchor"] == "head"
    for key in ("pivot", "box_centre", "box_half", "falloff"):
        assert cli.layers[0]["turn"][key] == pytest.approx(p.layers[i]["turn"][key], abs=1e-12), key
    posed = p.model.pose_mesh(CLIP, 2.0).vertices
    np.testing.assert_allclose(p.deform((180, 0), clip=CLIP, time=2.0).meshes[0].vertices, posed, atol=1e-5)
    turned = p.deform((220, 0), clip=CLIP, time=2.0).meshes[0].vertices
    assert np.abs(turned - posed).max() > 0.02
    # At 1 s the head looks toward azimuth 90: 40 degrees to the side of that the ear turns as much.
    at1 = p.deform((130, 0), clip=CLIP, time=1.0).meshes[0].vertices - p.model.pose_mesh(CLIP, 1.0).vertices
    assert np.abs(at1).max() == pytest.approx(np.abs(turned - posed).max(), rel=0.2)
    with pytest.raises(am.InputError, match="ear_l"):
        p.add_turn_layer((180, 0), clip=CLIP, time=2.0, anchor="tail", **args)
    with pytest.raises(am.InputError, match="no skeleton"):
        am.Project.create("demo", tmp_path / "d.anamorph.json").add_turn_layer((0, 0), pick=(100, 40), clip=CLIP)


def test_bind_equals_cli_and_poses_like_the_mesh(character, tmp_path):
    cloud = splats_at_vertices(character.meshes[0], stride=3)
    am.save(tmp_path / "cloud.ply", cloud)
    bound = am.bind(cloud, character)
    run_cli("bind", tmp_path / "cloud.ply", "--to", "demo-character", "-o", tmp_path / "bound.ply")
    cli = am.load(tmp_path / "bound.ply")
    for a, b in zip(bound.splats.skin, cli.splats.skin):
        np.testing.assert_array_equal(a, b)
    assert cli.skeleton["names"] == character.skeleton["names"] and cli.clips == character.clips
    # A splat on a vertex has that vertex's weights, and poses where the vertex does.
    joints, weights = character.meshes[0].skin
    sj, sw = bound.splats.skin
    for i in range(0, len(sj), 97):
        want = {int(j): w for j, w in zip(joints[3 * i], weights[3 * i]) if w != 0}
        got = {int(j): w for j, w in zip(sj[i], sw[i]) if w != 0}
        assert got == want
    posed = bound.pose(CLIP, 1.0)
    np.testing.assert_allclose(posed.splats.positions, character.pose_mesh(CLIP, 1.0).vertices[::3], atol=1e-5)
    assert posed.splats.skin is None
    # The bind pose leaves the cloud bit for bit; the python save / load round trip keeps it all.
    np.testing.assert_array_equal(bound.pose().splats.positions, cloud.splats.positions)
    am.save(tmp_path / "again.ply", cli)
    again = am.load(tmp_path / "again.ply")
    assert (tmp_path / "again.ply").read_bytes() == (tmp_path / "bound.ply").read_bytes()
    assert again.clips == cli.clips
    # A project on the bound cloud: deform at a time equals `anamorph bake --clip --time`.
    run_cli("new", tmp_path / "bound.ply", "-o", tmp_path / "b.anamorph.json")
    run_cli("bake", tmp_path / "b.anamorph.json", "--view", "0,0", "--clip", CLIP, "--time", "1",
            "-o", tmp_path / "posed.ply")
    p = am.Project.open(tmp_path / "b.anamorph.json")
    np.testing.assert_array_equal(p.deform((0, 0), clip=CLIP, time=1.0).splats.positions,
                                  am.load(tmp_path / "posed.ply").splats.positions)
    with pytest.raises(am.InputError, match="no skeleton"):
        am.bind(cloud, am.load("demo-mesh"))
