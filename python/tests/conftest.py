"""Shared fixtures: the CLI binary, the demo scene it writes, readers for OBJ, PNG and KTX2,
a float EXR writer, and a small procedural atlas made here (so that every test has inputs
wherever it runs)."""

import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import png  # pypng: reads and writes 16-bit PNG exactly
import pytest
from PIL import Image

import pamip

REPO = Path(__file__).resolve().parents[2]


# --------------------------------------------------------------------------------------------
# The command line

def cli_path():
    """The pamip binary: $PAMIP_CLI, else the repository's release build."""
    p = os.environ.get("PAMIP_CLI") or str(REPO / "target" / "release" / "pamip")
    return p if Path(p).is_file() else None


@pytest.fixture(scope="session")
def cli():
    p = cli_path()
    if p is None:
        if os.environ.get("PAMIP_CLI"):
            pytest.fail(f"PAMIP_CLI={os.environ['PAMIP_CLI']} is not a file")
        pytest.skip("no pamip binary (cargo build --release, or set PAMIP_CLI): the CLI comparisons need it")

    def run(*args):
        r = subprocess.run([p, *map(str, args)], capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"pamip {' '.join(map(str, args))}: {r.stderr}"
        return r

    return run


@pytest.fixture(scope="session")
def demo(cli, tmp_path_factory):
    """`pamip demo --size 64`: its mesh, texture and every method's PNG levels."""
    d = tmp_path_factory.mktemp("demo")
    cli("demo", "--size", 64, "--format", "png", "--out", d)
    return d


# --------------------------------------------------------------------------------------------
# Readers and writers

def read_obj(path):
    """Per-corner positions (3T, 3) and UVs (3T, 2) of a triangulated OBJ with v/vt faces, read
    the natural way (Python floats: float64, correctly rounded, as the library's OBJ loader
    reads them); v as stored (pass v_up=True)."""
    v, vt, corners = [], [], []
    for line in Path(path).read_text().splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "v":
            v.append([float(x) for x in f[1:4]])
        elif f[0] == "vt":
            vt.append([float(x) for x in f[1:3]])
        elif f[0] == "f":
            assert len(f) == 4, "triangles only"
            for c in f[1:]:
                i, t = c.split("/")[:2]
                corners.append((int(i) - 1, int(t) - 1))
    v = np.array(v, np.float64)
    vt = np.array(vt, np.float64)
    ci = np.array(corners)
    return v[ci[:, 0]], vt[ci[:, 1]]


def read_png(path):
    """A PNG as a (H, W, C) array of uint8 or uint16, as stored: Pillow for 8 bits (fast),
    pypng for 16 (Pillow reduces 16-bit colour to 8 bits)."""
    if Path(path).read_bytes()[24] == 8:  # IHDR bit depth
        with Image.open(path) as im:
            a = np.asarray(im)
            return a if a.ndim == 3 else a[:, :, None]
    w, h, pixels, info = png.Reader(filename=str(path)).read_flat()
    dtype = np.uint16 if info["bitdepth"] == 16 else np.uint8
    return np.array(pixels, dtype).reshape(h, w, info["planes"])


def write_png(path, a):
    """Writes a (H, W, C) uint8 or uint16 array as PNG."""
    a = a if a.ndim == 3 else a[:, :, None]
    h, w, c = a.shape
    writer = png.Writer(
        w, h, greyscale=c <= 2, alpha=c in (2, 4), bitdepth=16 if a.dtype == np.uint16 else 8
    )
    with open(path, "wb") as f:
        writer.write_array(f, a.reshape(-1))


def write_exr(path, a):
    """Writes a (H, W, 3 or 4) float32 array as an uncompressed scanline OpenEXR file (FLOAT
    channels), the input the CLI reads as a float texture."""
    h, w, c = a.shape
    names = "RGBA"[:c]

    def attr(name, kind, value):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value

    chlist = b"".join(
        n.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for n in sorted(names)
    ) + b"\0"
    box = struct.pack("<4i", 0, 0, w - 1, h - 1)
    header = (
        struct.pack("<ii", 20000630, 2)
        + attr("channels", "chlist", chlist)
        + attr("compression", "compression", b"\0")
        + attr("dataWindow", "box2i", box)
        + attr("displayWindow", "box2i", box)
        + attr("lineOrder", "lineOrder", b"\0")
        + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
        + attr("screenWindowCenter", "v2f", struct.pack("<2f", 0.0, 0.0))
        + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
        + b"\0"
    )
    line_bytes = w * c * 4
    start = len(header) + 8 * h
    offsets = b"".join(struct.pack("<Q", start + y * (8 + line_bytes)) for y in range(h))
    lines = b""
    for y in range(h):
        data = b"".join(a[y, :, names.index(n)].astype("<f4").tobytes() for n in sorted(names))
        lines += struct.pack("<ii", y, len(data)) + data
    Path(path).write_bytes(header + offsets + lines)


def read_ktx2(path):
    """An uncompressed KTX2 file: (vkFormat, levels as (H, W, 4) arrays of its type)."""
    b = Path(path).read_bytes()
    assert b[:12] == b"\xabKTX 20\xbb\r\n\x1a\n"
    vk, type_size, w, h, _, _, _, count, scheme = struct.unpack_from("<9I", b, 12)
    assert scheme == 0, "supercompressed"
    dtype = {1: np.uint8, 2: np.dtype("<u2"), 4: np.dtype("<f4")}[type_size]
    levels = []
    for l in range(max(count, 1)):
        off, length, _ = struct.unpack_from("<3Q", b, 80 + 24 * l)
        wl, hl = max(1, w >> l), max(1, h >> l)
        levels.append(np.frombuffer(b[off:off + length], dtype).reshape(hl, wl, 4))
    return vk, levels


# --------------------------------------------------------------------------------------------
# Inputs made here

def atlas():
    """A small atlas without the CLI: a cylinder band, a warped plane (texel density varying
    ~10x) and a tiny quad, as indexed arrays with glTF's v (top row 0)."""
    pos, uv, tri = [], [], []

    def grid(nu, nv, p, t):
        base = len(pos)
        for j in range(nv + 1):
            for i in range(nu + 1):
                s, r = i / nu, j / nv
                pos.append(p(s, r))
                uv.append(t(s, r))
        for j in range(nv):
            for i in range(nu):
                a = base + j * (nu + 1) + i
                tri.extend([[a, a + 1, a + nu + 2], [a, a + nu + 2, a + nu + 1]])

    grid(16, 2, lambda s, r: [np.cos(6.283 * s), np.sin(6.283 * s), 2 * r],
         lambda s, r: [0.05 + 0.9 * s, 0.05 + 0.3 * r])
    w = lambda s: (s + 2 * s * s) / 3
    grid(6, 6, lambda s, r: [2 * s, 2 * r, 0.0], lambda s, r: [0.05 + 0.5 * w(s), 0.45 + 0.5 * w(r)])
    grid(1, 1, lambda s, r: [3 + s, r, 1.0], lambda s, r: [0.7 + 0.1 * s, 0.6 + 0.1 * r])
    return np.array(pos, np.float64), np.array(uv, np.float64), np.array(tri, np.int64)


def noise(shape, dtype, seed=1):
    rng = np.random.default_rng(seed)
    if dtype == np.float32:
        return rng.random(shape, np.float32)
    return rng.integers(0, np.iinfo(dtype).max + 1, shape, dtype=dtype)


def write_obj(path, positions, uvs, indices, texture_name):
    """The atlas as an OBJ (v flipped to OBJ's convention) with an MTL naming the texture;
    float32-exact coordinates (v flipped in float32), so that every parser reads the same."""
    path = Path(path)
    mtl = path.with_suffix(".mtl")
    mtl.write_text(f"newmtl m\nmap_Kd {texture_name}\n")
    lines = [f"mtllib {mtl.name}", "usemtl m"]
    lines += [f"v {p[0]!r} {p[1]!r} {p[2]!r}" for p in positions.astype(np.float32).tolist()]
    flipped = uvs.astype(np.float32) * np.float32([1, -1]) + np.float32([0, 1])
    lines += [f"vt {t[0]!r} {t[1]!r}" for t in flipped.tolist()]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in t) for t in indices]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="session")
def spot():
    """The shared Spot asset, when it is beside the repository (never copied into it)."""
    root = Path(os.environ.get("PAMIP_SHARED_ASSETS", REPO.parent / "shared" / "assets"))
    mesh = root / "spot" / "spot_triangulated.obj"
    if not mesh.is_file():
        pytest.skip(f"Spot is not at {mesh} (set PAMIP_SHARED_ASSETS): the extra check on a real asset is skipped")
    return mesh
