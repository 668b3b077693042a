"""pamip: parameterization-aware MIP-maps for textures on triangle meshes.

Mip chains computed over the mesh's surface instead of over the image (Manson & Schaefer,
EGSR 2012): texels weighted by the surface they carry, no background bleeding between
charts, least-squares levels fitted to what the GPU's bilinear and trilinear filtering
shows. The functions are thin over the Rust library the ``pamip`` command line uses, and
give the same results: ``mip_chain`` returns exactly the levels ``pamip generate`` writes
for the same mesh and texture.

>>> import numpy as np, pamip
>>> positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
>>> uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
>>> indices = np.array([[0, 1, 2], [0, 2, 3]])
>>> texture = np.full((8, 8, 3), 200, np.uint8)
>>> levels = pamip.mip_chain(positions, uvs, texture, indices=indices)
>>> [l.shape for l in levels]
[(8, 8, 3), (4, 4, 3), (2, 2, 3), (1, 1, 3)]
>>> int(levels[3][0, 0, 0])
200

Errors are ``pamip.Error`` subclasses with the command line's one-line messages: bad
arrays or files are ``InputError`` (also a ``ValueError``), bad options ``UsageError``
(also a ``ValueError``), limits and the memory budget ``LimitError``, failed writes
``OutputError`` (also an ``OSError``). The GIL is released while computing, and Ctrl-C
(``KeyboardInterrupt``) stops a long solve, writing nothing.
"""


class Error(Exception):
    """An error of pamip: one line that names the file, array or option at fault."""


class InputError(Error, ValueError):
    """An input (file or array) is missing, unreadable or malformed."""


class UsageError(Error, ValueError):
    """Options that cannot work together, or a value out of range."""


class LimitError(Error):
    """A valid input whose processing would exceed a limit (sizes, memory budget)."""


class OutputError(Error, OSError):
    """Writing an output failed."""


from ._pamip import (  # noqa: E402  (the classes above must exist when it raises)
    DEFAULT_METHOD,
    __version__,
    eval,
    generate,
    inspect,
    methods,
    mip_chain,
    process_gltf,
    write_dds,
    write_ktx2,
)

__all__ = [
    "DEFAULT_METHOD",
    "Error",
    "InputError",
    "LimitError",
    "OutputError",
    "UsageError",
    "eval",
    "generate",
    "inspect",
    "methods",
    "mip_chain",
    "process_gltf",
    "write_dds",
    "write_ktx2",
]
