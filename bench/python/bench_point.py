"""Sampler.point (vectorised, one call over numpy arrays) against the plain C
loop over pb_sampler_point (bench_point_c) on the same lookups, same bake,
same run, and the ratio; the target is within 1.5x.

    PYTHONPATH=build/python /usr/bin/python3 bench/python/bench_point.py \\
        --c-loop build/bench/python/bench_point_c [--bake DIR] [--lookups 1000000]

Without --bake a demo bake is made with `paintbake demo --fast` (--cli).
Both sides warm the tile cache with one untimed pass; then --repeat rounds
each run one timed C pass (a fresh bench_point_c process) and one timed
Python pass, interleaved so a load change on a shared machine hits both, and
the fastest of each is kept, in wall time and in the thread's CPU time (the
ratio is given for both; CPU time is the one a loaded machine distorts
less).  The lookups are random points of random quads
with micropolygon sizes from 1/64 to 2 (benchmarks' usual spread), written
once to a file both sides read.  Both are checked to agree bit for bit.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import paintbake as pb

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "python"))
from helpers import random_lookups  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--c-loop", required=True, help="the bench_point_c program")
    parser.add_argument("--bake", help="a bake directory (default: a demo bake made here)")
    parser.add_argument("--cli", default="build/tools/paintbake/paintbake")
    parser.add_argument("--subdiv", default="character")
    parser.add_argument("--var", default="Cs")
    parser.add_argument("--lookups", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bake = args.bake
        if not bake:
            subprocess.run([args.cli, "demo", "--fast", "--quiet", str(tmp / "demo")], check=True,
                           stdout=subprocess.DEVNULL)
            bake = str(tmp / "demo" / "bake")
        sampler = pb.Sampler(bake)
        lookups = random_lookups(sampler, args.subdiv, args.lookups, seed=7)
        lookups.tofile(tmp / "lookups.bin")
        columns = [np.ascontiguousarray(lookups[f])
                   for f in ("face", "quad", "u", "v", "du", "dv")]

        out = sampler.point(args.subdiv, args.var, *columns)  # warm the cache
        c_wall = c_cpu = py_wall = py_cpu = float("inf")
        for _ in range(args.repeat):
            done = subprocess.run([args.c_loop, bake, args.subdiv, args.var,
                                   str(tmp / "lookups.bin"), "--repeat", "1", "--out",
                                   str(tmp / "c.bin")], check=True, stdout=subprocess.PIPE,
                                  text=True)
            fields = dict(f.split("=") for f in done.stdout.split())
            c_wall = min(c_wall, float(fields["c_seconds"]))
            c_cpu = min(c_cpu, float(fields["c_cpu_seconds"]))
            start, start_cpu = time.perf_counter(), time.thread_time()
            out = sampler.point(args.subdiv, args.var, *columns)
            py_cpu = min(py_cpu, time.thread_time() - start_cpu)
            py_wall = min(py_wall, time.perf_counter() - start)

        want = np.fromfile(tmp / "c.bin", np.float32).reshape(out.shape)
        same = np.array_equal(out.view(np.uint32), want.view(np.uint32))
        n = len(lookups)
        ratio = py_cpu / c_cpu
        print(f"lookups={n} c_cpu_seconds={c_cpu:.4f} ({c_cpu / n * 1e9:.1f} ns/lookup) "
              f"python_cpu_seconds={py_cpu:.4f} ({py_cpu / n * 1e9:.1f} ns/lookup) "
              f"ratio_cpu={ratio:.3f} c_wall_seconds={c_wall:.4f} "
              f"python_wall_seconds={py_wall:.4f} ratio_wall={py_wall / c_wall:.3f} "
              f"bitwise_equal={'yes' if same else 'NO'} "
              f"target=1.5 {'ok' if ratio <= 1.5 else 'OVER'}")
        return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
