"""Helpers of the paintbake module's tests: parsers of the CLI's text listings
(`paintbake dice`, `eval`, `sample`) and the random point lookups."""

import numpy as np


def parse_listing(text):
    """Header line, {ptex: rows of floats}, [hole ptex ids] of a listing
    whose data lines are `ptexface u v values...`."""
    lines = text.splitlines()
    assert lines and lines[0].startswith("# paintbake"), lines[:1]
    rows, holes = {}, []
    for line in lines[1:]:
        if line.startswith("# hole"):
            holes.append(int(line.split()[3]))
            continue
        fields = line.split()
        rows.setdefault(int(fields[0]), []).append(fields[1:])
    return lines[0], {k: v for k, v in rows.items()}, holes


def g9(values):
    """The %.9g text of every value, as the CLI prints it."""
    return ["%.9g" % v for v in np.asarray(values, dtype=np.float64).ravel()]


def as_float32(fields):
    """Fields printed with %.9g from float32 values, back to the exact float32."""
    return np.array([float(f) for f in fields], dtype=np.float64).astype(np.float32)


#: The record layout of bench_point_c's lookup file.
LOOKUP_DTYPE = np.dtype([("face", "<i8"), ("quad", "<i8"), ("u", "<f8"), ("v", "<f8"),
                         ("du", "<f8"), ("dv", "<f8")])


def random_lookups(sampler, subdiv, count, seed=1):
    """`count` point lookups spread over the quads with surface: u, v in
    [0, 1], micropolygon sizes from 1/64 to 2 (levels above and below the
    baked ones)."""
    rng = np.random.default_rng(seed)
    quads = sampler.quads(subdiv)
    quads = quads[quads[:, 2] >= 0]
    pick = quads[rng.integers(0, len(quads), count)]
    out = np.empty(count, LOOKUP_DTYPE)
    out["face"], out["quad"] = pick[:, 0], pick[:, 1]
    out["u"], out["v"] = rng.random(count), rng.random(count)
    out["du"] = 2.0 ** rng.uniform(-6, 1, count)
    out["dv"] = out["du"] * rng.uniform(0.5, 2, count)
    return out
