"""paintbake.Scene: the tree against the scene file, eval() against
`paintbake eval` bit for bit, cameras against Camera.look_at."""

import json
import threading

import numpy as np
import pytest

import paintbake as pb
from conftest import run_cli
from helpers import as_float32, parse_listing


@pytest.fixture(scope="module")
def scene(demo):
    return pb.Scene.read(str(demo / "scene.json"))


def test_tree_matches_the_file(demo, scene):
    doc = json.loads((demo / "scene.json").read_text())
    assert scene.path == str(demo / "scene.json")
    assert [v["name"] for v in scene.variables] == [v["name"] for v in doc["variables"]]
    for got, want in zip(scene.variables, doc["variables"]):
        assert got["channels"] == want["channels"]
        assert got["default"] == tuple(float(x) for x in want["default"])
        assert got["colorspace"] == want.get("colorspace", "linear")
    assert [s.name for s in scene.subdivs] == [s["name"] for s in doc["subdivs"]]
    for subdiv, want in zip(scene.subdivs, doc["subdivs"]):
        mesh = pb.Mesh.read(str(demo / want["mesh"]))
        assert subdiv.face_count == mesh.face_count
        np.testing.assert_array_equal(subdiv.positions, mesh.positions)
        assert [p["name"] for p in subdiv.poses] == [p["name"] for p in want["poses"]]
        for pose, pose_want in zip(subdiv.poses, want["poses"]):
            assert pose["mesh_file"] == pose_want["mesh"]
            assert pose["subdiv"].name == pose_want["name"]
            np.testing.assert_array_equal(pose["subdiv"].positions,
                                          pb.Mesh.read(pose["mesh_path"]).positions)
            assert [v["name"] for v in pose["views"]] == [v["name"] for v in pose_want["views"]]
            for view, view_want in zip(pose["views"], pose_want["views"]):
                assert view["paint_files"] == view_want["paint"]
                c = view_want["camera"]
                camera = pb.Camera.look_at(c["eye"], c["look_at"], c["up"],
                                           fov_y_deg=c["fov_y_deg"])
                np.testing.assert_array_equal(view["camera"].world_to_camera,
                                              camera.world_to_camera)
                assert view["camera"].projection == "perspective"
                assert view["width"] > 0 and view["height"] > 0
    options = doc.get("options", {})
    assert scene.options["composite"] == options.get("composite", "blend")
    assert scene.options["max_resolution"] == options.get("max_resolution", 256)
    assert scene.subdiv("character").quad_count == scene.subdivs[0].quad_count


@pytest.mark.parametrize("var,level,mode", [("Cs", 2, "centers"), ("mask", 3, "vertices")])
def test_eval_equals_cli(cli, demo, scene, var, level, mode):
    args = ["eval", demo / "scene.json", "--subdiv", "character", "--var", var,
            "--level", level, "--threads", 1]
    if mode == "vertices":
        args.append("--vertices")
    header, rows, holes = parse_listing(run_cli(cli, *args))
    got = scene.eval("character", var, level=level, mode=mode)
    channels = scene.variables[[v["name"] for v in scene.variables].index(var)]["channels"]
    assert got.dtype == np.float32
    assert got.shape == (scene.subdivs[0].quad_count, len(pb.grid_uv(level=level, mode=mode)),
                         channels + 1)
    assert holes == []
    for ptex, fields in rows.items():
        want = as_float32([f for row in fields for f in row[2:]]).reshape(got.shape[1:])
        np.testing.assert_array_equal(got[ptex].view(np.uint32), want.view(np.uint32))


def test_eval_from_threads(scene):
    want = scene.eval(0, 1, 4)
    results = []
    threads = [threading.Thread(target=lambda: results.append(scene.eval(0, 1, 4)))
               for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 3
    for got in results:
        np.testing.assert_array_equal(got, want)


def test_subdivs_keep_the_scene_alive(demo):
    subdiv = pb.Scene.read(str(demo / "scene.json")).subdivs[0]
    pose = subdiv.poses[1]["subdiv"]
    assert subdiv.dice(level=1).P.shape == (subdiv.quad_count, 4, 3)
    assert pose.dice(level=1).P.shape == (subdiv.quad_count, 4, 3)


def test_unknown_names(scene):
    with pytest.raises(pb.NotFoundError, match="nope"):
        scene.eval("nope", "Cs", 2)
    with pytest.raises(pb.NotFoundError, match="nope"):
        scene.eval(0, "nope", 2)
    with pytest.raises(pb.NotFoundError):
        scene.subdiv(3)
