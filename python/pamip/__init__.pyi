"""Type stubs of pamip (the native module is pamip._pamip; these are its signatures)."""

from os import PathLike
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: The method used when none is named (the CLI's `gltf` and `batch` default too).
DEFAULT_METHOD: str

Path = Union[str, "PathLike[str]"]
EdgeMode = Literal["repeat", "clamp", "mirror"]
Color = Literal["srgb", "linear"]
Alpha = Literal["straight", "premultiplied"]
Codec = Literal["none", "bc7", "uastc"]
Texture = Union[
    npt.NDArray[np.uint8], npt.NDArray[np.uint16], npt.NDArray[np.float32]
]
Size = Union[int, str]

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

def mip_chain(
    positions: npt.ArrayLike,
    uvs: npt.ArrayLike,
    texture: Texture,
    *,
    indices: Optional[npt.ArrayLike] = None,
    method: Optional[str] = None,
    edge: Union[EdgeMode, Tuple[EdgeMode, EdgeMode], None] = None,
    color: Optional[Color] = None,
    normal_map: bool = False,
    alpha: Alpha = "straight",
    alpha_coverage: Optional[float] = None,
    tolerance: float = 1e-6,
    fit_for: str = "both",
    max_memory: Optional[Size] = None,
    v_up: bool = False,
    gutter: Union[int, Literal["full"], None] = None,
    gutter_fill: Optional[Literal["own", "push-pull"]] = None,
) -> List[np.ndarray]:
    """The mip chain of `texture` over the mesh, level 0 first.

    positions: (V, 3) and uvs: (V, 2), float32 or float64, with indices (T, 3) of any
        integer dtype; or, without indices, per-corner arrays (3T, 3) and (3T, 2).
    texture: (H, W) or (H, W, C) with C in 1..4, uint8, uint16 or float32, the top row
        first. Any strides (slices, flipped views) are accepted.
    method: a name of `methods()`; None is `DEFAULT_METHOD`.
    edge: "repeat" (the default, also for None), "clamp" or "mirror", or a pair (u, v).
    color: "srgb" (filter in linear light; the default for uint8) or "linear" (the default
        for uint16 and float32).
    normal_map: renormalise every level; a two-channel (X, Y) map gets Z rebuilt and
        comes back with three channels.
    alpha: "straight" or "premultiplied" (colour weighted by alpha while filtering).
    alpha_coverage: keep the fraction of texels with alpha >= this at every level.
    tolerance: the least-squares methods' relative residual, in (0, 1).
    fit_for: the sampler pam-render fits the chain for: "trilinear", "anisotropic" (16x) or
        "both" (the CLI's --fit-for; the other methods ignore it).
    max_memory: the run's memory budget, bytes or "4GiB"; None: physical memory.
    v_up: the UVs have v = 0 at the bottom row (OBJ, Blender), not the top (glTF).
    gutter: how far the surface methods' chart colours reach into the empty space at
        levels 1..L, in texels of each level (None: the CLI's default, 4), or "full"
        (push-pull over the whole empty space).
    gutter_fill: what fills that band (the CLI's --gutter-fill): "own" (None: the default)
        keeps level 0's own empty-space content, filtered as box filters it, where it
        continues the charts, and push-pull elsewhere; "push-pull" everywhere. Refused
        (UsageError) with gutter="full".

    Returns arrays of the texture's dtype: level l is max(1, H >> l) x max(1, W >> l),
    the last 1 x 1. They are exactly the levels `pamip generate` writes (PNG for 8- and
    16-bit; the float KTX2 for float32) for the same mesh and texture.

    Raises InputError (bad arrays: shapes, dtypes, NaN, infinite or huge float samples,
    empty, indices out of range), UsageError (bad options, an argument of the wrong type or
    an integer out of its range, naming the argument), LimitError (size, UV range, memory;
    checked from the shapes before anything is copied), KeyboardInterrupt (Ctrl-C: the
    solve stops at its next iteration). Any byte order is accepted.
    """

def write_ktx2(
    levels: Sequence[Texture],
    path: Path,
    *,
    codec: Optional[Codec] = None,
    color: Optional[Color] = None,
    normal_map: bool = False,
    uastc_quality: int = 2,
    zstd_level: int = 18,
) -> str:
    """Writes a chain (level 0 first, as `mip_chain` returns it) to one KTX2 file,
    atomically. codec: None or "none" (uncompressed RGBA of the levels' dtype), "bc7"
    (BC7; BC5 for normal maps, BC4 for one channel) or "uastc" (Basis UASTC,
    zstd-supercompressed). color: the transfer function written (default: srgb for uint8).
    Returns the texel format written, such as "R8G8B8A8_SRGB" or "UASTC"."""

def write_dds(
    levels: Sequence[Texture],
    path: Path,
    *,
    codec: Optional[Literal["none", "bc7"]] = None,
    color: Optional[Color] = None,
    normal_map: bool = False,
) -> str:
    """Writes a chain to one DDS file (DX10 header): BC7 by default (BC5 for normal maps,
    BC4 for one channel) or uncompressed RGBA8 with codec="none". Returns the texel
    format."""

def methods() -> Dict[str, str]:
    """Every method's name (as `mip_chain(method=...)` and the CLI take it) and its
    one-line description, in the table's order."""

def generate(
    mesh: Path,
    *,
    out: Path = "pamip-out",
    texture: Optional[Path] = None,
    texture_index: Optional[int] = None,
    methods: Optional[Sequence[str]] = None,
    edge: Optional[EdgeMode] = None,
    color: Optional[Color] = None,
    formats: Optional[Sequence[Literal["png", "ktx2", "dds"]]] = None,
    codec: Optional[Codec] = None,
    normal_map: bool = False,
    alpha: Alpha = "straight",
    alpha_coverage: Optional[float] = None,
    tolerance: float = 1e-6,
    fit_for: str = "both",
    max_memory: Optional[Size] = None,
    uastc_quality: int = 2,
    zstd_level: int = 18,
    objective: bool = False,
    gutter: Union[int, Literal["full"], None] = None,
    roughness_from: Optional[Path] = None,
    gutter_fill: Optional[Literal["own", "push-pull"]] = None,
) -> Dict[str, Any]:
    """`pamip generate MESH --out OUT ...`: every method's chain (default: all) of the
    mesh file's texture, written as PNG levels and KTX2 (default) into `out`. Returns the
    report `--json` prints (objective=True adds each chain's trilinear objective). A method
    that fails raises Error after the others' outputs were written. `roughness_from`, a
    normal map: the texture is a roughness texture (G, or a grey image's one value; linear
    unless `color` says otherwise) whose levels 1 and up absorb the normal map's variance
    over each texel's footprint on the surface (`--roughness-from`)."""

def process_gltf(
    input: Path,
    output: Path,
    *,
    method: Optional[str] = None,
    codec: Codec = "uastc",
    alpha: Alpha = "straight",
    alpha_coverage: Optional[float] = None,
    mask_coverage: bool = True,
    tolerance: float = 1e-6,
    fit_for: str = "both",
    max_memory: Optional[Size] = None,
    uastc_quality: int = 2,
    zstd_level: int = 18,
    gutter: Union[int, Literal["full"], None] = None,
    max_texel_density: Optional[float] = None,
    specular_aa: bool = True,
    gutter_fill: Optional[Literal["own", "push-pull"]] = None,
) -> Dict[str, Any]:
    """`pamip gltf INPUT --out OUTPUT`: every texture of a glTF asset gets its chain (by
    `method`, default `DEFAULT_METHOD`) as KTX2 (UASTC, KHR_texture_basisu) or DDS
    ("bc7" or "none", MSFT_texture_dds). With `max_texel_density` (texels per metre), a
    texture whose median density over its surface exceeds it is written without its top
    levels (`--max-texel-density`). Nothing is written unless every texture succeeds.
    `specular_aa=False` leaves metallic-roughness chains as filtered (`--no-specular-aa`).
    Returns the report."""

def inspect(
    asset: Path,
    *,
    texel_density: Optional[float] = None,
    texture: Optional[Path] = None,
    edge: Optional[EdgeMode] = None,
    max_memory: Optional[Size] = None,
) -> Dict[str, Any]:
    """`pamip inspect ASSET --json`: per texture of an OBJ, glTF or GLB asset its uses,
    size, the fraction of texels the surface touches, its UV charts and its texel density
    over the surface (texels per metre: median, p5, p95, weighted by area); with
    `texel_density`, the size at which the median would meet it. `texture` and `edge` are
    for OBJ files."""

def eval(
    mesh: Optional[Path] = None,
    *,
    out: Path = "pamip-eval",
    scene: Literal["orbit", "plane"] = "orbit",
    texture: Optional[Path] = None,
    texture_index: Optional[int] = None,
    methods: Optional[Sequence[str]] = None,
    views: int = 8,
    distances: int = 8,
    size: int = 512,
    samples: int = 8,
    aniso: int = 1,
    edge: Optional[EdgeMode] = None,
    color: Optional[Color] = None,
    fov: float = 40.0,
    plane_texture_size: int = 512,
    images: int = 4,
    tolerance: float = 1e-6,
    fit_for: str = "both",
    max_memory: Optional[Size] = None,
    gutter: Union[int, Literal["full"], None] = None,
    gutter_fill: Optional[Literal["own", "push-pull"]] = None,
) -> Dict[str, Any]:
    """`pamip eval` with the software renderer: every method's chain rendered from
    `views` directions at `distances` distances against the supersampled truth;
    report.json, plots/, images/ and index.html written to `out` (all or nothing).
    Returns report.json as a dict (results, summary, settings, timings)."""
