"""paintbake.Mesh: counts, tags and settings against the OBJ text."""

import numpy as np
import pytest

import paintbake as pb


def obj_statements(path, keyword):
    with open(path) as f:
        return [line.split()[1:] for line in f if line.split()[:1] == [keyword]]


@pytest.mark.parametrize("name", ["ngon5.obj", "crease_1p5.obj", "hole_ngon.obj",
                                  "corner_2.obj", "character.obj"])
def test_counts_and_positions(mesh_path, name):
    path = mesh_path(name)
    mesh = pb.Mesh.read(path)
    vertices = obj_statements(path, "v")
    faces = obj_statements(path, "f")
    assert mesh.vertex_count == len(vertices)
    assert mesh.face_count == len(faces)
    np.testing.assert_array_equal(
        mesh.positions, np.array([[float(x) for x in v[:3]] for v in vertices]))
    np.testing.assert_array_equal(mesh.face_sizes, [len(f) for f in faces])
    flat = [int(c.split("/")[0]) - 1 for f in faces for c in f]
    np.testing.assert_array_equal(mesh.face_vertices, flat)


def test_tags():
    text = "\n".join([
        "v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "v 2 0 0", "v 2 1 0",
        "f 1 2 3 4", "f 2 5 6 3",
        "t crease 2/1/0 1 2 2.5",
        "t corner 1/1/0 4 3.0",
        "t hole 1/0/0 1",
        "t interpolateboundary 1/0/0 2",
        "t creasemethod 0/0/1 chaikin",
    ]) + "\n"
    mesh = pb.Mesh.parse(text, "tags.obj")
    vertices, sharpness = mesh.creases
    np.testing.assert_array_equal(vertices, [[1, 2]])
    np.testing.assert_array_equal(sharpness, np.float32([2.5]))
    corners, corner_sharpness = mesh.corners
    np.testing.assert_array_equal(corners, [4])
    np.testing.assert_array_equal(corner_sharpness, np.float32([3.0]))
    np.testing.assert_array_equal(mesh.holes, [1])
    assert mesh.settings == {
        "boundary": "edge-only", "boundary_source": "tag",
        "crease_method": "chaikin", "crease_method_source": "tag",
        "triangles": "catmark", "triangles_source": "default",
    }


def test_unknown_tag_warns():
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nt vertexedit 0/0/0\n"
    with pytest.warns(UserWarning, match="vertexedit"):
        pb.Mesh.parse(text, "edit.obj")


def test_arrays_are_copies(mesh_path):
    mesh = pb.Mesh.read(mesh_path("ngon5.obj"))
    positions = mesh.positions
    positions[:] = 7
    assert not np.all(mesh.positions == 7)
