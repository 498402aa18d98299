"""paintbake.Subdiv: the ptex map and dice() against `paintbake dice`'s
text output (the same %.9g), holes, poses and threads."""

import subprocess
import threading

import numpy as np
import pytest

import paintbake as pb
from conftest import run_cli
from helpers import g9, parse_listing


@pytest.mark.parametrize("name,rate,mode", [
    ("ngon5.obj", 3, "centers"),
    ("crease_1p5.obj", 4, "vertices"),
    ("hole_ngon.obj", 2, "vertices"),
    ("dart_v5.obj", 5, "centers"),
    ("character.obj", 2, "centers"),
])
def test_dice_equals_cli(cli, mesh_path, name, rate, mode):
    path = mesh_path(name)
    subdiv = pb.Subdiv(pb.Mesh.read(path))
    grid = subdiv.dice(rate=rate, mode=mode)
    points = rate * rate if mode == "centers" else (rate + 1) ** 2
    assert grid.P.shape == (subdiv.quad_count, points, 3)
    args = ["dice", path, "--rate", rate, "--threads", 1]
    if mode == "vertices":
        args.append("--vertices")
    header, rows, holes = parse_listing(run_cli(cli, *args))
    assert f"rate={rate} mode={mode}" in header
    np.testing.assert_array_equal(holes, np.flatnonzero(~subdiv.has_surface))
    uv = pb.grid_uv(rate=rate, mode=mode)
    for ptex in range(subdiv.quad_count):
        if ptex in holes:
            assert np.isnan(grid.P[ptex]).all()
            continue
        fields = rows[ptex]
        assert len(fields) == points
        want = [f for row in fields for f in row]
        got = np.concatenate([uv, grid.P[ptex], grid.dPdu[ptex], grid.dPdv[ptex]], axis=1)
        assert g9(got) == want, f"ptex {ptex}"


@pytest.mark.parametrize("name,rate,mode", [
    ("dart_v5.obj", 4, "vertices"),
    ("hole_ngon.obj", 3, "centers"),
    ("crease_chain_chaikin.obj", 5, "centers"),
])
def test_dice_equals_c_api_bit_for_bit(dice_ref, mesh_path, name, rate, mode):
    path = mesh_path(name)
    grid = pb.Subdiv(pb.Mesh.read(path)).dice(rate=rate, mode=mode)
    done = subprocess.run([dice_ref, path, str(rate), mode], check=True, stdout=subprocess.PIPE,
                          text=True)
    rows = [line.split() for line in done.stdout.splitlines()]
    ptex = np.array([int(r[0]) for r in rows])
    want = np.array([[float.fromhex(v) for v in r[1:]] for r in rows])
    points = grid.P.shape[1]
    got = np.concatenate([grid.P, grid.dPdu, grid.dPdv, grid.N], axis=2)
    surface = np.flatnonzero(np.isfinite(grid.P[:, 0, 0]))
    np.testing.assert_array_equal(ptex, np.repeat(surface, points))
    np.testing.assert_array_equal(got[surface].reshape(-1, 12).view(np.uint64),
                                  want.view(np.uint64))


def test_normals_are_unit_cross_products(mesh_path):
    grid = pb.Subdiv(pb.Mesh.read(mesh_path("crease_1p5.obj"))).dice(level=3)
    cross = np.cross(grid.dPdu, grid.dPdv)
    cross /= np.linalg.norm(cross, axis=-1, keepdims=True)
    np.testing.assert_allclose(grid.N, cross, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(grid.N, axis=-1), 1.0, atol=1e-12)


def test_ptex_map_equals_cli(cli, mesh_path):
    path = mesh_path("hole_ngon.obj")
    subdiv = pb.Subdiv(pb.Mesh.read(path))
    lines = [line.split() for line in run_cli(cli, "dice", path, "--map").splitlines()
             if not line.startswith("#")]
    want = np.array([[int(f) for f in line[:3]] for line in lines])
    np.testing.assert_array_equal(want[:, 0], np.arange(subdiv.quad_count))
    np.testing.assert_array_equal(subdiv.ptex_map(), want[:, 1:])
    for ptex, face, quad in want:
        assert subdiv.ptex_face(face, quad) == ptex
        assert subdiv.ptex_quad(ptex) == (face, quad)
    assert sum(subdiv.face_quad_count(f) for f in range(subdiv.face_count)) == subdiv.quad_count


def test_one_ptex_and_eval_agree_with_dice(mesh_path):
    subdiv = pb.Subdiv(pb.Mesh.read(mesh_path("ngon5.obj")))
    full = subdiv.dice(level=2, mode="vertices")
    one = subdiv.dice(level=2, mode="vertices", ptex=3)
    np.testing.assert_array_equal(one.P, full.P[3])
    at = subdiv.eval(3, pb.grid_uv(level=2, mode="vertices"))
    np.testing.assert_array_equal(at.P, full.P[3])
    np.testing.assert_array_equal(at.N, full.N[3])


def test_posed_surface_moves_with_its_positions(mesh_path):
    base = pb.Subdiv(pb.Mesh.read(mesh_path("ngon5.obj")))
    moved = base.posed(base.positions + [1.0, 2.0, 3.0])
    a, b = base.dice(level=2), moved.dice(level=2)
    # Catmull-Clark limits are affine combinations of the control points.
    np.testing.assert_allclose(b.P - a.P, np.broadcast_to([1.0, 2.0, 3.0], a.P.shape), atol=1e-12)
    np.testing.assert_allclose(a.dPdu, b.dPdu, atol=1e-12)
    del base  # the pose keeps its base alive
    assert moved.dice(level=1).P.shape[0] == moved.quad_count


def test_threads_share_one_subdiv(mesh_path):
    subdiv = pb.Subdiv(pb.Mesh.read(mesh_path("character.obj")))
    want = subdiv.dice(level=3).P
    results = [None] * 4

    def work(i):
        results[i] = subdiv.dice(level=3).P

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got in results:
        np.testing.assert_array_equal(got, want)


def test_bad_arguments(mesh_path):
    subdiv = pb.Subdiv(pb.Mesh.read(mesh_path("ngon5.obj")))
    with pytest.raises(TypeError):
        subdiv.dice()
    with pytest.raises(TypeError):
        subdiv.dice(level=1, rate=2)
    with pytest.raises(ValueError):
        subdiv.dice(rate=0)
    with pytest.raises(ValueError, match="mode"):
        subdiv.dice(rate=2, mode="corners")
    with pytest.raises(pb.NotFoundError):
        subdiv.ptex_quad(subdiv.quad_count)
    with pytest.raises(pb.NotFoundError):
        subdiv.dice(rate=2, ptex=subdiv.quad_count)
