"""paintbake.render: the image against `paintbake render`'s PNG (decoded
here with zlib), baked against live, threads."""

import struct
import zlib

import numpy as np
import pytest

import paintbake as pb
from conftest import run_cli


def read_png_rgba8(path):
    """An 8-bit RGBA PNG (what `paintbake render -o x.png` writes)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunks.setdefault(kind, []).append(data[pos + 8:pos + 8 + length])
        pos += 12 + length
    width, height, depth, colour = struct.unpack(">IIBB", chunks[b"IHDR"][0][:10])
    assert (depth, colour) == (8, 6)
    raw = zlib.decompress(b"".join(chunks[b"IDAT"]))
    stride = width * 4
    out = np.zeros((height, stride), np.int32)
    previous = np.zeros(stride, np.int32)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        row = np.zeros(stride, np.int32)
        for x in range(stride):
            a = row[x - 4] if x >= 4 else 0
            b = previous[x]
            c = previous[x - 4] if x >= 4 else 0
            if kind == 0:
                p = 0
            elif kind == 1:
                p = a
            elif kind == 2:
                p = b
            elif kind == 3:
                p = (a + b) // 2
            else:
                pa, pb_, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                p = a if pa <= pb_ and pa <= pc else (b if pb_ <= pc else c)
            row[x] = (line[x] + p) & 255
        out[y] = row
        previous = row
    return out.reshape(height, width, 4)


def srgb8(linear):
    v = np.clip(linear, 0, 1)
    s = np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return np.floor(s * 255 + 0.5).astype(np.int32)


@pytest.fixture(scope="module")
def scene(demo):
    return pb.Scene.read(str(demo / "scene.json"))


def test_render_equals_cli(cli, demo, scene, tmp_path):
    pose = scene.subdivs[0].poses[0]
    view = pose["views"][0]
    with pb.Sampler(demo / "bake") as sampler:
        image = pb.render(pose["subdiv"], sampler, "character", "Cs", view["camera"], 96, 80,
                          threads=1)
    assert image.shape == (80, 96, 4) and image.dtype == np.float32
    run_cli(cli, "render", demo / "scene.json", "--subdiv", "character", "--var", "Cs",
            "--baked", demo / "bake", "--pose", pose["name"], "--view", view["name"],
            "--width", 96, "--height", 80, "--threads", 1, "-o", tmp_path / "cli.png")
    png = read_png_rgba8(tmp_path / "cli.png")
    np.testing.assert_array_equal(png[..., 3], np.round(image[..., 3] * 255).astype(np.int32))
    assert (image[..., 3] > 0).sum() > 500
    # 8-bit sRGB quantisation (the encoder may round differently by one step).
    assert np.abs(png[..., :3] - srgb8(image[..., :3])).max() <= 1


def test_live_and_baked_cover_the_same_pixels(demo, scene):
    pose = scene.subdivs[0].poses[1]
    camera = pb.Camera.look_at([0, 1, 4], [0, 1, 0], [0, 1, 0], fov_y_deg=35)
    live, stats = pb.render(pose["subdiv"], scene, 0, "Cs", camera, 64, 64, stats=True)
    with pb.Sampler(demo / "bake") as sampler:
        baked = pb.render(pose["subdiv"], sampler, 0, "Cs", camera, 64, 64)
    np.testing.assert_array_equal(live[..., 3], baked[..., 3])
    assert stats["quads_drawn"] > 0 and stats["pixels_covered"] == (live[..., 3] > 0).sum()
    assert np.abs(live[..., :3] - baked[..., :3]).mean() < 0.05


def test_thread_count_does_not_change_the_image(demo, scene):
    pose = scene.subdivs[0].poses[0]
    camera = pose["views"][2]["camera"]
    with pb.Sampler(demo / "bake") as sampler:
        one = pb.render(pose["subdiv"], sampler, 0, 1, camera, 72, 72, threads=1,
                        lighting="unlit", background=(0.1, 0.2, 0.3))
        two = pb.render(pose["subdiv"], sampler, 0, 1, camera, 72, 72, threads=2,
                        lighting="unlit", background=(0.1, 0.2, 0.3))
    np.testing.assert_array_equal(one, two)
    np.testing.assert_array_equal(one[0, 0], np.float32([0.1, 0.2, 0.3, 0]))


def test_render_errors(demo, scene):
    pose = scene.subdivs[0].poses[0]
    camera = pose["views"][0]["camera"]
    with pytest.raises(TypeError, match="Scene"):
        pb.render(pose["subdiv"], object(), 0, 0, camera, 8, 8)
    with pytest.raises(pb.LimitError):
        pb.render(pose["subdiv"], scene, 0, 0, camera, 20000, 8)
    with pytest.raises(ValueError, match="lighting"):
        pb.render(pose["subdiv"], scene, 0, 0, camera, 8, 8, lighting="flat")


def test_show_coverage_equals_cli(cli, demo, scene, tmp_path):
    """show_coverage=True is `render --coverage`: unpainted surface magenta."""
    pose = scene.subdivs[0].poses[0]
    view = pose["views"][3]
    with pb.Sampler(demo / "bake") as sampler:
        plain = pb.render(pose["subdiv"], sampler, "character", "Cs", view["camera"], 96, 80,
                          threads=1)
        image = pb.render(pose["subdiv"], sampler, "character", "Cs", view["camera"], 96, 80,
                          threads=1, show_coverage=True)
    run_cli(cli, "render", demo / "scene.json", "--subdiv", "character", "--var", "Cs",
            "--baked", demo / "bake", "--pose", pose["name"], "--view", view["name"],
            "--width", 96, "--height", 80, "--threads", 1, "--coverage",
            "-o", tmp_path / "cli.png")
    png = read_png_rgba8(tmp_path / "cli.png")
    np.testing.assert_array_equal(png[..., 3], np.round(image[..., 3] * 255).astype(np.int32))
    assert np.abs(png[..., :3] - srgb8(image[..., :3])).max() <= 1
    # the option changes pixels towards magenta (lit, blended with painted
    # surface at the edges of a hole), and some of them (the demo leaves
    # surface no view paints); alpha is unchanged
    changed = np.any(plain != image, axis=2)
    assert changed.sum() > 0
    np.testing.assert_array_equal(plain[..., 3], image[..., 3])
    rgb = image[changed][:, :3]
    assert (rgb[:, 1] <= np.minimum(rgb[:, 0], rgb[:, 2])).all()
    pure = (rgb[:, 1] == 0) & (rgb[:, 0] == rgb[:, 2]) & (rgb[:, 0] > 0)
    assert pure.sum() > 0
