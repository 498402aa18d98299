"""paintbake.Sampler: grid() against `paintbake sample` and point() against
the C API (bench_point_c), bit for bit; names and indices; threads sharing
one Sampler; stats and close."""

import json
import subprocess
import threading

import numpy as np
import pytest

import paintbake as pb
from conftest import run_cli
from helpers import as_float32, parse_listing, random_lookups


@pytest.fixture()
def sampler(demo):
    with pb.Sampler(demo / "bake") as s:
        yield s


@pytest.mark.parametrize("var,rate,mode", [
    ("Cs", 8, "centers"),
    ("Cs", 5, "centers"),
    ("mask", 16, "centers"),
    ("mask", 3, "vertices"),
    ("Cs", 32, "centers"),
])
def test_grid_equals_cli_sample(cli, demo, sampler, var, rate, mode):
    args = ["sample", demo / "bake", "--subdiv", "character", "--var", var, "--rate", rate,
            "--threads", 1]
    if mode == "vertices":
        args.append("--vertices")
    header, rows, holes = parse_listing(run_cli(cli, *args))
    channels = sampler.channels(var)
    assert f"channels={channels} rate={rate} mode={mode}" in header
    assert holes == []
    everything = sampler.grid("character", var, None, rate, mode=mode)
    for ptex, fields in rows.items():
        got = sampler.grid("character", var, ptex, rate, mode=mode)
        assert got.dtype == np.float32 and got.shape == (len(fields), channels + 1)
        want = as_float32([f for row in fields for f in row[2:]]).reshape(got.shape)
        np.testing.assert_array_equal(got.view(np.uint32), want.view(np.uint32))
        np.testing.assert_array_equal(everything[ptex].view(np.uint32), want.view(np.uint32))
    assert len(rows) == sampler.quad_count("character")


def test_point_equals_c_api(demo, sampler, point_ref, tmp_path):
    lookups = random_lookups(sampler, "character", 20000)
    lookups.tofile(tmp_path / "lookups.bin")
    subprocess.run([point_ref, demo / "bake", "character", "Cs", tmp_path / "lookups.bin",
                    "--repeat", "1", "--out", tmp_path / "values.bin"], check=True,
                   stdout=subprocess.DEVNULL)
    want = np.fromfile(tmp_path / "values.bin", np.float32).reshape(len(lookups), 4)
    got = sampler.point("character", "Cs", lookups["face"], lookups["quad"], lookups["u"],
                        lookups["v"], lookups["du"], lookups["dv"])
    assert got.dtype == np.float32 and got.shape == want.shape
    np.testing.assert_array_equal(got.view(np.uint32), want.view(np.uint32))


def test_point_at_centres_is_the_grid(sampler):
    """At a baked power-of-two rate a point at a micropolygon centre is the
    stored texel, which is what the grid copies."""
    quads = sampler.quads("character")
    uv = pb.grid_uv(level=3)
    for ptex in (0, 7, len(quads) - 1):
        face, quad, k = quads[ptex]
        assert k >= 3
        grid = sampler.grid("character", "mask", ptex, level=3)
        point = sampler.point("character", "mask", face, quad, uv[:, 0], uv[:, 1], 1 / 8, 1 / 8)
        np.testing.assert_array_equal(point.view(np.uint32), grid.view(np.uint32))


def test_names_indices_and_broadcast(sampler):
    by_name = sampler.point("character", "Cs", [0, 1, 2], 0, 0.25, 0.75, 0.1, 0.1)
    by_index = sampler.point(0, 0, np.array([0, 1, 2], np.uint32), [0, 0, 0], [0.25] * 3,
                             np.float32(0.75), 0.1, [0.1, 0.1, 0.1])
    np.testing.assert_array_equal(by_name, by_index)
    assert sampler.point(0, 1, 0, 0, 0.5, 0.5, 0.1, 0.1).shape == (1, 2)
    assert sampler.point(0, 1, [], [], [], [], [], []).shape == (0, 2)
    with pytest.raises(ValueError, match="values where the others have"):
        sampler.point(0, 0, [0, 1], [0, 0, 0], 0.5, 0.5, 0.1, 0.1)
    with pytest.raises(TypeError):
        sampler.point(0, 0, [[0]], 0, 0.5, 0.5, 0.1, 0.1)
    with pytest.raises(pb.InvalidArgumentError):
        sampler.point(0, 0, 0, 0, 1.5, 0.5, 0.1, 0.1)
    with pytest.raises(pb.NotFoundError):
        sampler.point(0, 0, -1, 0, 0.5, 0.5, 0.1, 0.1)


def test_manifest_tables(demo, sampler):
    manifest = json.loads((demo / "bake" / "manifest.json").read_text())
    assert sampler.variables == [v["name"] for v in manifest["variables"]]
    assert sampler.subdivs == [s["name"] for s in manifest["subdivs"]]
    assert sampler.sample_mode == manifest["sample"]
    assert sampler.layout == manifest["layout"]
    assert [f["path"] for f in sampler.files] == [f["path"] for f in manifest["files"]]
    quads = sampler.quads("character")
    assert len(quads) == sampler.quad_count(0) == len(manifest["subdivs"][0]["quads"])
    for ptex, (face, quad, k) in enumerate(quads):
        assert sampler.ptex("character", int(face), int(quad)) == ptex


def test_threads_share_one_sampler(demo):
    # A cache smaller than the bake's tiles: the threads evict each other's.
    sampler = pb.Sampler(demo / "bake", cache_bytes=1024 * 1024)
    lookups = random_lookups(sampler, "character", 20000, seed=3)
    args = [lookups[f] for f in ("face", "quad", "u", "v", "du", "dv")]
    want = pb.Sampler(demo / "bake").point("character", "Cs", *args)
    chunks = np.array_split(np.arange(len(lookups)), 8)
    results = [None] * len(chunks)
    grids = [None] * len(chunks)

    def work(i):
        index = chunks[i]
        results[i] = sampler.point("character", "Cs", *(a[index] for a in args))
        grids[i] = sampler.grid("character", "mask", None, 4)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(chunks))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_array_equal(np.concatenate(results).view(np.uint32), want.view(np.uint32))
    for g in grids[1:]:
        np.testing.assert_array_equal(g.view(np.uint32), grids[0].view(np.uint32))
    stats = sampler.stats
    assert stats["cache_cap"] == 1024 * 1024
    assert stats["cache_peak"] <= stats["cache_cap"]
    assert stats["evictions"] > 0
    # Evicted tiles wait to be freed in batches of a sixteenth of the cap.
    assert 0 <= stats["cache_retired"] < stats["cache_cap"] // 16


def test_stats_and_close(demo):
    sampler = pb.Sampler(demo / "bake")
    before = sampler.stats
    assert before["hits"] == 0 and before["misses"] == 0
    sampler.grid(0, 0, 0, 8)
    sampler.grid(0, 0, 0, 8)
    after = sampler.stats
    assert after["misses"] > 0 and after["hits"] > 0
    assert after["cache_bytes"] > 0 and after["files_open"] >= 1
    sampler.close()
    assert sampler.closed
    with pytest.raises(ValueError, match="closed"):
        sampler.grid(0, 0, 0, 8)
    sampler.close()  # twice is fine


def test_grid_errors(sampler):
    with pytest.raises(pb.NotFoundError, match="nope"):
        sampler.grid("nope", "Cs", 0, 4)
    with pytest.raises(pb.NotFoundError):
        sampler.grid(0, 5, 0, 4)
    with pytest.raises(pb.NotFoundError):
        sampler.grid(0, 0, 100000, 4)
    with pytest.raises(TypeError):
        sampler.grid(0, 0, 0)
    with pytest.raises(TypeError, match="name"):
        sampler.grid(0.5, 0, 0, 4)


def test_close_waits_for_running_lookups(demo):
    """close() refuses while another thread's lookup runs in C, and works after."""
    sampler = pb.Sampler(demo / "bake")
    lookups = random_lookups(sampler, "character", 1_000_000, seed=5)
    args = [lookups[f] for f in ("face", "quad", "u", "v", "du", "dv")]
    started, results = threading.Event(), []

    def work():
        started.set()
        results.append(sampler.point("character", "Cs", *args).shape)

    thread = threading.Thread(target=work)
    thread.start()
    started.wait()
    refused = 0
    while thread.is_alive():
        try:
            sampler.close()
            break
        except RuntimeError as e:
            assert "in use" in str(e)
            refused += 1
        thread.join(0.001)
    thread.join()
    assert results == [(len(lookups), 4)]
    assert refused > 0
    sampler.close()
    assert sampler.closed
