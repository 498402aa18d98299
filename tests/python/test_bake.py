"""paintbake.bake: the files equal the CLI's bake, the progress callback,
cancelling (a callback returning False, its exception, Ctrl-C) leaves the
previous output untouched and no temporary directory behind."""

import filecmp
import os
import signal
import subprocess
import threading
import time

import pytest

import paintbake as pb


@pytest.fixture(scope="module")
def scene(demo):
    return pb.Scene.read(str(demo / "scene.json"))


def bake_files(directory):
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*") if p.is_file())


def leftovers(directory):
    return [p.name for p in directory.parent.iterdir() if p.name.startswith(directory.name + ".tmp")]


def test_files_equal_the_cli_bake(cli, demo, scene, tmp_path):
    ours, theirs = tmp_path / "ours", tmp_path / "theirs"
    stats = pb.bake(scene, ours, threads=2, max_resolution=16)
    subprocess.run([cli, "bake", demo / "scene.json", "-o", theirs, "--threads", "1",
                    "--max-res", "16", "--quiet"], check=True, stdout=subprocess.DEVNULL)
    files = bake_files(ours)
    assert files == bake_files(theirs) and "manifest.json" in files
    texture_files = [f for f in files if f != "manifest.json"]
    assert stats["file_count"] == len(texture_files)
    assert stats["quad_count"] == scene.subdivs[0].quad_count
    assert stats["quads_done"] == stats["quad_count"] - stats["hole_count"]
    assert stats["stage"] == "done"
    match, mismatch, errors = filecmp.cmpfiles(ours, theirs, texture_files, shallow=False)
    assert mismatch == [] and errors == []


def test_options_reach_the_bake(scene, tmp_path):
    out = tmp_path / "perquad"
    pb.bake(scene, out, layout="perquad", format="exr", data="float", sample="vertices",
            max_resolution=4, compression="piz")
    with pb.Sampler(out) as s:
        assert s.layout == "perquad" and s.sample_mode == "vertices"
        assert all(f["path"].endswith(".exr") for f in s.files)
        assert s.quads(0)[:, 2].max() <= 2


def test_progress_sees_every_stage(scene, tmp_path):
    seen = []
    pb.bake(scene, tmp_path / "out", max_resolution=8, progress=lambda s: seen.append(dict(s)),
            progress_interval=0.001)
    stages = [s["stage"] for s in seen]
    for stage in ("setup", "rates", "shade", "write", "done"):
        assert stage in stages
    assert seen[-1]["quads_done"] == seen[-1]["quad_count"]
    done = [s["quads_done"] for s in seen]
    assert done == sorted(done)


def test_callback_false_cancels(scene, tmp_path):
    out = tmp_path / "out"
    pb.bake(scene, out, max_resolution=4)
    before = {f: (out / f).read_bytes() for f in bake_files(out)}
    with pytest.raises(pb.CancelledError) as caught:
        pb.bake(scene, out, progress=lambda s: s["stage"] != "shade")
    assert caught.value.code == pb.ERR_CANCELLED
    assert {f: (out / f).read_bytes() for f in bake_files(out)} == before
    assert leftovers(out) == []


def test_callback_exception_propagates(scene, tmp_path):
    out = tmp_path / "out"

    def progress(stats):
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        pb.bake(scene, out, progress=progress)
    assert not out.exists()
    assert leftovers(out) == []


def test_keyboard_interrupt_cancels(scene, tmp_path):
    out = tmp_path / "out"
    pb.bake(scene, out, max_resolution=4)
    before = {f: (out / f).read_bytes() for f in bake_files(out)}
    started = threading.Event()

    def progress(stats):
        if stats["stage"] == "shade" and not started.is_set():
            started.set()
            # Ctrl-C from another thread while the bake runs in C.
            threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

    with pytest.raises(KeyboardInterrupt):
        pb.bake(scene, out, max_resolution=64, progress=progress, progress_interval=0.01)
    assert started.is_set()
    assert {f: (out / f).read_bytes() for f in bake_files(out)} == before
    assert leftovers(out) == []


def test_bad_options(scene, tmp_path):
    with pytest.raises(ValueError, match="layout"):
        pb.bake(scene, tmp_path / "x", layout="tiles")
    with pytest.raises(TypeError, match="callable"):
        pb.bake(scene, tmp_path / "x", progress=3)
    with pytest.raises(pb.InvalidArgumentError):
        pb.bake(scene, tmp_path / "x", max_resolution=3)
    not_a_bake = tmp_path / "mine"
    not_a_bake.mkdir()
    (not_a_bake / "precious.txt").write_text("keep")
    with pytest.raises(pb.InvalidArgumentError):
        pb.bake(scene, not_a_bake)
    assert (not_a_bake / "precious.txt").read_text() == "keep"


def test_keyboard_interrupt_without_callback(scene, tmp_path):
    """No callback given: the bake still checks for signals while it runs.
    Ctrl-C is sent once the bake's temporary directory shows it is running
    (and again every few milliseconds, in case the first one lands between
    two polls); the handler raises KeyboardInterrupt for the first only."""
    out = tmp_path / "out"
    stop, raised = threading.Event(), []

    def handler(signum, frame):
        if not raised:
            raised.append(signum)
            raise KeyboardInterrupt

    def interrupt_when_running():
        while not stop.is_set() and not leftovers(out):
            time.sleep(0.0005)
        while not stop.wait(0.005):
            os.kill(os.getpid(), signal.SIGINT)

    previous = signal.signal(signal.SIGINT, handler)
    thread = threading.Thread(target=interrupt_when_running)
    thread.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            # Per-quad files and a fine probe grid: long enough to be caught running.
            pb.bake(scene, out, layout="perquad", probe_rate=64, threads=1)
    finally:
        stop.set()
        thread.join()
        signal.signal(signal.SIGINT, previous)
    assert raised
    assert not out.exists()
    assert leftovers(out) == []
