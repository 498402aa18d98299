"""Builds paintbake's C extension for pip (metadata: pyproject.toml).

By default the extension is compiled together with the library's sources
(src/*/*.c), so the installed module needs no libpaintbake beside it, only
the system libraries the library uses (libpng, libtiff, OpenEXRCore, cJSON,
zlib), found with pkg-config.  With PB_LIBRARY_DIR=<dir holding
libpaintbake.so> (e.g. a CMake build's src/) the extension links that library
instead, with an rpath to it.  Nothing is downloaded.  setuptools' own
build files go to build-setuptools/ (PB_SETUPTOOLS_BUILD names another
directory), away from CMake's build/.
"""

import os
import re
import shlex
import subprocess
from glob import glob
from pathlib import Path

import numpy
from setuptools import Extension, setup

TOP = Path(__file__).resolve().parent


def relative(paths):
    return sorted(os.path.relpath(p, TOP) for p in paths)


def version():
    text = (TOP / "CMakeLists.txt").read_text()
    return re.search(r"project\(paintbake VERSION ([0-9.]+)", text).group(1)


def pkg_config(option, *packages):
    try:
        out = subprocess.run(["pkg-config", option, *packages], check=True,
                             stdout=subprocess.PIPE, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return []
    return shlex.split(out)


def system_libraries():
    """Include dirs and libraries of libpng, libtiff, OpenEXRCore, cJSON, zlib, libdeflate
    (the library uses OpenEXR's C core only, not its C++ libraries)."""
    packages = ("libpng", "libtiff-4", "zlib", "libdeflate", "libcjson", "OpenEXR")
    includes = [f[2:] for f in pkg_config("--cflags-only-I", *packages)]
    names = [f[2:] for f in pkg_config("--libs-only-l", *packages)]
    keep = [n for n in names if not n.startswith(("OpenEXR", "Iex", "IlmThread", "Imath"))]
    keep += [n for n in names if n.startswith("OpenEXRCore")] or ["OpenEXRCore-3_1"]
    if not includes:
        includes = ["/usr/include/OpenEXR", "/usr/include/Imath", "/usr/include/libpng16",
                    "/usr/include/cjson"]
        keep = ["png16", "tiff", "z", "deflate", "cjson", "OpenEXRCore-3_1"]
    return includes, keep


def extension():
    sources = relative(glob(str(TOP / "python" / "src" / "*.c")))
    include_dirs = ["include", numpy.get_include()]
    library_dirs, runtime_dirs = [], []
    macros = []
    library_dir = os.environ.get("PB_LIBRARY_DIR")
    if library_dir:
        libraries = ["paintbake", "m"]
        library_dirs = runtime_dirs = [os.path.abspath(library_dir)]
    else:
        sources += relative(glob(str(TOP / "src" / "*" / "*.c")))
        includes, libraries = system_libraries()
        include_dirs += ["src", *includes]
        libraries += ["m"]
        macros = [("PB_BUILDING_LIBRARY", None), ("PB_VERSION_STRING", f'"{version()}"')]
    return Extension(
        "paintbake._paintbake",
        sources=sources,
        include_dirs=include_dirs,
        define_macros=macros,
        libraries=libraries,
        library_dirs=library_dirs,
        runtime_library_dirs=runtime_dirs,
        extra_compile_args=["-std=c11", "-fvisibility=hidden", "-pthread",
                            "-Wno-missing-field-initializers"],
        extra_link_args=["-pthread"],
    )


BUILD_BASE = os.environ.get("PB_SETUPTOOLS_BUILD", "build-setuptools")
os.makedirs(BUILD_BASE, exist_ok=True)

setup(
    version=version(),
    ext_modules=[extension()],
    options={"build": {"build_base": BUILD_BASE}, "build_ext": {"parallel": 2},
             "egg_info": {"egg_base": BUILD_BASE}},
)
