"""No leak under repeated open/close: Python-side allocations (tracemalloc,
which also sees numpy's array buffers) and the process's resident size,
which sees the C library's."""

import gc
import tracemalloc

import numpy as np
import pytest

import paintbake as pb


def resident_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def cycle(demo, mesh_file):
    mesh = pb.Mesh.read(mesh_file)
    subdiv = pb.Subdiv(mesh)
    subdiv.dice(level=2)
    with pb.Sampler(demo / "bake", cache_bytes=1 << 20) as sampler:
        sampler.grid("character", "Cs", None, 4)
        sampler.point("character", "mask", np.zeros(100, int), 0, np.linspace(0, 1, 100), 0.5,
                      0.05, 0.05)
        _ = sampler.stats, sampler.files
        try:
            sampler.grid("character", "nope", 0, 4)
        except pb.NotFoundError:
            pass
    try:
        pb.Mesh.read(demo / "missing.obj")
    except pb.IoError:
        pass


@pytest.fixture()
def mesh_file(mesh_path):
    return mesh_path("character.obj")


def test_tracemalloc_flat(demo, mesh_file):
    for _ in range(5):
        cycle(demo, mesh_file)
    gc.collect()
    tracemalloc.start()
    try:
        start, _ = tracemalloc.get_traced_memory()
        for _ in range(100):
            cycle(demo, mesh_file)
        gc.collect()
        end, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # A leaked array or exception per cycle would be kilobytes each.
    assert end - start < 64 * 1024, f"{end - start} bytes more after 100 cycles"


def test_resident_size_flat(demo, mesh_file):
    for _ in range(20):
        cycle(demo, mesh_file)
    gc.collect()
    start = resident_bytes()
    for _ in range(300):
        cycle(demo, mesh_file)
    gc.collect()
    growth = resident_bytes() - start
    # One cycle holds about 1 MiB of tiles and several of meshes and grids: a
    # leak of any of them per cycle would be hundreds of MiB.
    assert growth < 16 << 20, f"resident size grew by {growth >> 10} KiB over 300 cycles"


def test_scene_cycles(demo):
    path = str(demo / "scene.json")
    for _ in range(3):
        scene = pb.Scene.read(path)
        scene.eval(0, "mask", 2)
        del scene
    gc.collect()
    start = resident_bytes()
    for _ in range(12):
        scene = pb.Scene.read(path)
        scene.eval(0, "mask", 2)
        _ = [p["views"] for s in scene.subdivs for p in s.poses]
        del scene
    gc.collect()
    growth = resident_bytes() - start
    assert growth < 16 << 20, f"resident size grew by {growth >> 10} KiB over 12 scenes"
