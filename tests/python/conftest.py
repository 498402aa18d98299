"""Fixtures of the paintbake module's tests.

The ctests (tests/python/CMakeLists.txt) set PB_CLI (the built paintbake
program), PB_PY_DEMO (a demo scene and bake made once by the fixture test
python.demo_setup), PB_POINT_REF (the C loop of bench/python, which looks
points up through the C API) and PB_DICE_REF (tests/python/dice_ref.c, the C
API's dice printed exactly).  Run by hand (PYTHONPATH=<build>/python
/usr/bin/python3 -m pytest tests/python) the demo is made in a temporary
directory, once per session.
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

TEST_DATA = Path(__file__).resolve().parent.parent / "data"

# Under ASan the interpreter runs with leak reports off (CPython's own
# objects at exit), which the programs it starts would inherit: they are
# ours, so their leaks are reported.  The interpreter read its options at
# start-up; this changes only what its children get.
if "PB_CHILD_ASAN_OPTIONS" in os.environ:
    os.environ["ASAN_OPTIONS"] = os.environ["PB_CHILD_ASAN_OPTIONS"]


def _required_program(variable, name):
    path = os.environ.get(variable)
    if not path:
        path = shutil.which(name)
    if not path:
        pytest.fail(f"{variable} is not set and {name} is not on PATH")
    return path


@pytest.fixture(scope="session")
def cli():
    return _required_program("PB_CLI", "paintbake")


@pytest.fixture(scope="session")
def point_ref():
    return _required_program("PB_POINT_REF", "bench_point_c")


@pytest.fixture(scope="session")
def dice_ref():
    return _required_program("PB_DICE_REF", "python_dice_ref")


@pytest.fixture(scope="session")
def demo(cli, tmp_path_factory):
    """The directory of `paintbake demo --fast`: scene.json and bake/."""
    given = os.environ.get("PB_PY_DEMO")
    if given and (Path(given) / "bake" / "manifest.json").exists():
        return Path(given)
    out = tmp_path_factory.mktemp("demo") / "demo"
    subprocess.run([cli, "demo", "--fast", "--quiet", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return out


@pytest.fixture()
def mesh_path():
    def path(name):
        return str(TEST_DATA / "subdiv" / name)

    return path


def run_cli(cli, *args):
    """The standard output of one paintbake command, which must succeed."""
    done = subprocess.run([cli, *map(str, args)], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout
