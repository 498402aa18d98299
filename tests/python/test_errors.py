"""Exceptions: one class per pb_result code under paintbake.Error, with the
record's fields; each raised by a real failure where an input reaches it,
and every class through the same conversion (_raise_error)."""

import json
import shutil

import pytest

import paintbake as pb

CODES = {
    "InvalidArgumentError": (pb.ERR_INVALID_ARGUMENT, ValueError),
    "IoError": (pb.ERR_IO, OSError),
    "ParseError": (pb.ERR_PARSE, None),
    "InvalidInputError": (pb.ERR_INVALID_INPUT, None),
    "LimitError": (pb.ERR_LIMIT, None),
    "NoMemoryError": (pb.ERR_NO_MEMORY, MemoryError),
    "UnsupportedError": (pb.ERR_UNSUPPORTED, None),
    "NotFoundError": (pb.ERR_NOT_FOUND, LookupError),
    "CorruptError": (pb.ERR_CORRUPT, None),
    "VersionError": (pb.ERR_VERSION, None),
    "InternalError": (pb.ERR_INTERNAL, None),
    "CancelledError": (pb.ERR_CANCELLED, None),
}


@pytest.mark.parametrize("name", sorted(CODES))
def test_every_class(name):
    code, builtin = CODES[name]
    cls = getattr(pb, name)
    assert issubclass(cls, pb.Error) and cls.code == code
    assert pb.ERROR_CLASSES[code] is cls
    if builtin:
        assert issubclass(cls, builtin)
    with pytest.raises(cls) as caught:
        pb._raise_error(code, "what went wrong", file="some/file.obj", line=12,
                        location="faces[3]")
    e = caught.value
    assert type(e) is cls
    assert (e.code, e.message, e.file, e.line, e.location) == (
        code, "what went wrong", "some/file.obj", 12, "faces[3]")
    assert str(e) == "some/file.obj:12: faces[3]: what went wrong"


def test_every_code_has_a_class():
    assert sorted(pb.ERROR_CLASSES) == list(range(1, pb.ERR_CANCELLED + 1))
    with pytest.raises(ValueError):
        pb._raise_error(0, "ok is not an error")


def test_io(tmp_path):
    missing = tmp_path / "missing.obj"
    with pytest.raises(pb.IoError) as caught:
        pb.Mesh.read(missing)
    assert caught.value.file == str(missing) and caught.value.code == pb.ERR_IO
    with pytest.raises(OSError):
        pb.Sampler(tmp_path / "no_bake")


def test_parse(tmp_path):
    path = tmp_path / "bad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 zero\nf 1 2 3\n")
    with pytest.raises(pb.ParseError) as caught:
        pb.Mesh.read(path)
    assert (caught.value.file, caught.value.line) == (str(path), 3)
    assert "zero" in caught.value.message
    scene = tmp_path / "scene.json"
    scene.write_text('{"paintbake": 1,\n "variables": [\n')
    with pytest.raises(pb.ParseError):
        pb.Scene.read(scene)


def test_invalid_input(tmp_path):
    path = tmp_path / "index.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n")
    with pytest.raises(pb.InvalidInputError) as caught:
        pb.Mesh.read(path)
    assert caught.value.line == 4


def test_invalid_input_names_the_json_path(demo, tmp_path):
    doc = json.loads((demo / "scene.json").read_text())
    doc["subdivs"][0]["poses"][0]["views"][1]["camera"]["fov_y_deg"] = 200
    shutil.copytree(demo, tmp_path / "demo", ignore=shutil.ignore_patterns("bake"))
    (tmp_path / "demo" / "scene.json").write_text(json.dumps(doc))
    with pytest.raises(pb.InvalidInputError) as caught:
        pb.Scene.read(tmp_path / "demo" / "scene.json")
    assert caught.value.location.startswith("subdivs[0].poses[0].views[1].camera")


def test_limit(mesh_path):
    with pytest.raises(pb.LimitError):
        pb.Mesh.read(mesh_path("character.obj"), max_vertices=10)
    with pytest.raises(pb.LimitError):
        pb.Mesh.read(mesh_path("character.obj"), max_file_bytes=100)


def test_not_found(demo):
    with pytest.raises(pb.NotFoundError) as caught:
        pb.Sampler(demo / "bake").grid("character", "Ks", 0, 4)
    assert "Ks" in caught.value.message
    with pytest.raises(LookupError):
        pb.Sampler(demo / "bake").ptex(0, 100000, 0)


def test_version(demo, tmp_path):
    shutil.copytree(demo / "bake", tmp_path / "bake")
    manifest = tmp_path / "bake" / "manifest.json"
    doc = json.loads(manifest.read_text())
    doc["paintbake_bake"] = 99
    manifest.write_text(json.dumps(doc))
    with pytest.raises(pb.VersionError) as caught:
        pb.Sampler(tmp_path / "bake")
    assert caught.value.file == str(manifest)


def test_unsupported(demo, tmp_path):
    scene = pb.Scene.read(demo / "scene.json")
    with pytest.raises(pb.UnsupportedError):
        pb.bake(scene, tmp_path / "out", format="exr", data="uint8", max_resolution=2)


def test_invalid_argument(demo):
    sampler = pb.Sampler(demo / "bake")
    with pytest.raises(pb.InvalidArgumentError) as caught:
        sampler.point(0, 0, 0, 0, 0.5, float("nan"), 0.1, 0.1)
    assert caught.value.location == "lookup 0"
    with pytest.raises(pb.InvalidInputError):
        pb.Camera.look_at([0, 0, 0], [0, 0, 0], [0, 1, 0], fov_y_deg=30)


def test_corrupt_or_parse_on_a_damaged_tile(demo, tmp_path):
    shutil.copytree(demo / "bake", tmp_path / "bake")
    sampler = pb.Sampler(tmp_path / "bake")
    path = tmp_path / "bake" / sampler.files[0]["path"]
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 256] = bytes(256)
    path.write_bytes(bytes(data))
    with pytest.raises(pb.Error) as caught:
        sampler.grid(0, sampler.files[0]["variable"], None, 8)
    assert caught.value.code in (pb.ERR_CORRUPT, pb.ERR_PARSE, pb.ERR_IO)
    assert caught.value.file.endswith(sampler.files[0]["path"])
