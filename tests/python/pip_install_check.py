"""ctest python.pip_install: `pip install --no-deps --no-build-isolation
--target DIR .` from the repository's top works offline and gives an
importable module with its stubs.

    pip_install_check.py TOP WORKDIR

It links the build's libpaintbake (PB_LIBRARY_DIR, from the environment) so
that only the extension's own files are compiled; the default build, which
compiles the library's sources too, is the same setup.py path with more
files.  Exit 77 (skip) when pip or setuptools is missing.
"""

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

SKIP = 77


def main():
    top, work = Path(sys.argv[1]), Path(sys.argv[2])
    # Looked up, not imported: importing pip and then setuptools in one
    # process trips setuptools' distutils shim.
    for module in ("pip", "setuptools", "numpy"):
        if importlib.util.find_spec(module) is None:
            print(f"SKIPPED: {sys.executable} has no {module}; "
                  f"Debian: apt-get install python3-{module}")
            return SKIP
    shutil.rmtree(work, ignore_errors=True)
    target = work / "target"
    env = dict(os.environ, PB_SETUPTOOLS_BUILD=str(work / "setuptools"),
               PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
                    "--no-cache-dir", "--target", str(target), "."], cwd=top, env=env,
                   check=True)
    for name in ("__init__.py", "__init__.pyi", "py.typed"):
        assert (target / "paintbake" / name).exists(), name
    smoke = (
        "import paintbake as pb, numpy as np\n"
        f"assert pb.__file__.startswith({str(target)!r}), pb.__file__\n"
        "m = pb.Mesh.parse('v 0 0 0\\nv 1 0 0\\nv 1 1 0\\nv 0 1 0\\nf 1 2 3 4\\n')\n"
        "g = pb.Subdiv(m).dice(rate=2)\n"
        "assert g.P.shape == (1, 4, 3) and np.isfinite(g.P).all()\n"
        "try:\n    pb.Mesh.read('/nonexistent.obj')\nexcept pb.IoError as e:\n"
        "    assert e.code == pb.ERR_IO\n"
        "print('pip-installed paintbake', pb.version(), 'ok')\n")
    clean = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    subprocess.run([sys.executable, "-c", smoke], env=dict(clean, PYTHONPATH=str(target)),
                   cwd=work, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
