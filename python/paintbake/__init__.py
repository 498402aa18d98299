"""paintbake: projection paint on Catmull-Clark surfaces, baked into per-quad
mipmapped texture files, from Python.

The objects wrap the C library (libpaintbake) one for one:

- ``Mesh.read(path)``: an OBJ control mesh and its subdivision tags;
- ``Subdiv(mesh)``: its limit surface, split into quads (ptex faces) and diced
  into numpy arrays (``dice``);
- ``Scene.read(path)``: a projection-paint scene, its subdivs, poses, views
  and variables, and its live paint (``eval``);
- ``bake(scene, out, ...)``: the bake into texture files;
- ``Sampler(path)``: the bake read back by grid or, vectorised, by point;
- ``render(...)``: the preview renderer, returning an image array;
- ``Camera``: the cameras of views and renders.

Every C failure raises a subclass of ``paintbake.Error`` (one per result
code) carrying ``code``, ``message``, ``file``, ``line`` and ``location``.
Calls into the library release the GIL; Mesh, Subdiv, Scene and Sampler may
be shared by threads.  See docs/python.md.
"""

from ._paintbake import (  # noqa: F401
    MAX_DICE_RATE,
    Camera,
    CancelledError,
    CorruptError,
    DiceResult,
    Error,
    InternalError,
    InvalidArgumentError,
    InvalidInputError,
    IoError,
    LimitError,
    Mesh,
    NoMemoryError,
    NotFoundError,
    ParseError,
    Sampler,
    Scene,
    Subdiv,
    UnsupportedError,
    VersionError,
    _raise_error,
    bake,
    grid_uv,
    render,
    version,
)
from ._paintbake import (  # noqa: F401
    ERR_CANCELLED,
    ERR_CORRUPT,
    ERR_INTERNAL,
    ERR_INVALID_ARGUMENT,
    ERR_INVALID_INPUT,
    ERR_IO,
    ERR_LIMIT,
    ERR_NO_MEMORY,
    ERR_NOT_FOUND,
    ERR_PARSE,
    ERR_UNSUPPORTED,
    ERR_VERSION,
    OK,
)

__version__ = version()

#: The exception class of every pb_result code.
ERROR_CLASSES = {
    cls.code: cls
    for cls in (
        InvalidArgumentError,
        IoError,
        ParseError,
        InvalidInputError,
        LimitError,
        NoMemoryError,
        UnsupportedError,
        NotFoundError,
        CorruptError,
        VersionError,
        InternalError,
        CancelledError,
    )
}

__all__ = [
    "Camera",
    "DiceResult",
    "Mesh",
    "Sampler",
    "Scene",
    "Subdiv",
    "bake",
    "grid_uv",
    "render",
    "version",
    "Error",
    "ERROR_CLASSES",
    "MAX_DICE_RATE",
] + [cls.__name__ for cls in ERROR_CLASSES.values()]
