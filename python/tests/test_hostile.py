"""Hostile arguments through the Python package, in the style of the CLI's hostile-input
suites: each must raise its pamip exception with one line that names the argument or file
(never TypeError, OverflowError, MemoryError, or an abort of the interpreter), within 5 s,
writing nothing and leaving every input and special file as it was. Special files are made
here: FIFOs and sockets in a temporary directory, and device nodes of the test's own with
mknod (root only; skipped with a message otherwise); the real /dev/null is never touched."""

import os
import socket
import stat
import subprocess
import time

import numpy as np
import pytest

import pamip
from conftest import atlas, noise, write_exr, write_obj, write_png

POS, UV, IX = atlas()
TEX = noise((16, 16, 3), np.uint8)
QUICK = 5.0


def levels_of(texture, **kw):
    return pamip.mip_chain(POS, UV, texture, indices=IX, method="box", **kw)


def tree(d):
    """Every entry under d: (relative path, what it is); regular files with their bytes."""
    out = {}
    for root, dirs, files in os.walk(d):
        for n in dirs + files:
            p = os.path.join(root, n)
            st = os.lstat(p)
            if stat.S_ISLNK(st.st_mode):
                what = ("link", os.readlink(p))
            elif stat.S_ISREG(st.st_mode):
                with open(p, "rb") as f:
                    what = ("file", f.read())
            elif stat.S_ISDIR(st.st_mode):
                what = ("dir",)
            else:
                what = ("special", stat.S_IFMT(st.st_mode), st.st_rdev)
            out[os.path.relpath(p, d)] = what
    return out


def make_special(path, kind):
    """A FIFO, a socket, or a device node of the test's own: "null" (1:3, writes vanish),
    "block" (240:0, no driver behind it). Skips the test with a message where mknod fails."""
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(path))
        s.close()
    else:
        mode, dev = {"null": (stat.S_IFCHR, os.makedev(1, 3)), "block": (stat.S_IFBLK, os.makedev(240, 0))}[kind]
        try:
            os.mknod(path, 0o644 | mode, dev)
        except (PermissionError, OSError) as e:
            pytest.skip(f"cannot make a device node here ({e}); device nodes need root")


def refused(error, start, call, *args, **kw):
    """`call` raises `error` (a pamip.Error) whose one-line message starts with `start`, in
    under 5 s."""
    t = time.monotonic()
    with pytest.raises(error) as e:
        call(*args, **kw)
    assert time.monotonic() - t < QUICK, f"took {time.monotonic() - t:.1f} s"
    msg = str(e.value)
    assert isinstance(e.value, pamip.Error), type(e.value)
    assert "\n" not in msg, msg
    assert msg.startswith(start), msg
    return msg


# --------------------------------------------------------------------------------------------
# Special files as outputs

NOT_REGULAR = "; pamip replaces only regular files (and writes through character devices such as /dev/null); choose another"


@pytest.mark.parametrize("kind,what", [("fifo", "a FIFO"), ("socket", "a socket"), ("block", "a block device")])
@pytest.mark.parametrize("link", [False, True])
@pytest.mark.parametrize("writer", ["write_ktx2", "write_dds"])
def test_writers_never_replace_a_special_file(tmp_path, kind, what, link, writer):
    levels = levels_of(TEX)
    target = tmp_path / ("special" if link else "out.tex")
    make_special(target, kind)
    out = tmp_path / "out.tex"
    if link:
        out.symlink_to("special")
        what = f"a symbolic link to {what} ("
    before = tree(tmp_path)
    msg = refused(pamip.UsageError, f"{out}: output is {what}", getattr(pamip, writer), levels, out)
    assert msg.endswith(NOT_REGULAR + " path"), msg
    assert tree(tmp_path) == before


@pytest.mark.parametrize("kind", ["fifo", "socket", "block"])
def test_process_gltf_never_replaces_a_special_file(tmp_path, kind):
    from test_commands import gltf
    src = gltf(tmp_path)
    (tmp_path / "o").mkdir()
    # The output itself, a new image beside a .gltf output, and a copy of the input's files.
    for name in ["o/x.glb", "o/y_base.ktx2", "o/a.bin"]:
        p = tmp_path / name
        make_special(p, kind)
        out = tmp_path / ("o/x.glb" if name.endswith(".glb") else "o/y.gltf")
        before = tree(tmp_path)
        refused(pamip.UsageError, f"{p}: output is a", pamip.process_gltf, src, out, codec="uastc")
        assert tree(tmp_path) == before, name
        p.unlink()


def test_a_character_device_is_written_through(tmp_path):
    """A device node of the test's own with the null device's numbers: written through by both
    writers and by process_gltf (one GLB, nothing beside it); the node stays the device."""
    from test_commands import gltf
    src = gltf(tmp_path)
    dev = tmp_path / "null"
    make_special(dev, "null")
    (tmp_path / "link.ktx2").symlink_to("null")
    before = tree(tmp_path)
    levels = levels_of(TEX)
    assert pamip.write_ktx2(levels, dev) == "R8G8B8A8_SRGB"
    assert pamip.write_ktx2(levels, tmp_path / "link.ktx2", codec="uastc") == "UASTC"
    assert pamip.write_dds(levels, dev) == "BC7_SRGB"
    r = pamip.process_gltf(src, dev, codec="bc7")
    assert r["files"] == [str(dev)]
    assert tree(tmp_path) == before
    st = os.stat(dev)
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 3)


def test_eval_out_that_is_a_fifo(tmp_path):
    make_special(tmp_path / "f", "fifo")
    before = tree(tmp_path)
    refused(pamip.UsageError, f"{tmp_path / 'f'}: output is a FIFO{NOT_REGULAR} out", pamip.eval,
            scene="plane", out=tmp_path / "f", size=16, distances=1, samples=1)
    assert tree(tmp_path) == before
    (tmp_path / "e").mkdir()
    make_special(tmp_path / "e" / "report.json", "fifo")
    before = tree(tmp_path)
    refused(pamip.UsageError, f"{tmp_path / 'e' / 'report.json'}: output is a FIFO", pamip.eval,
            scene="plane", out=tmp_path / "e", size=16, distances=1, samples=1)
    assert tree(tmp_path) == before


# --------------------------------------------------------------------------------------------
# Sizes: checked before anything is copied, never an abort

HUGE = 2 ** 40


def test_broadcast_arrays_claiming_huge_sizes_raise_limit_error():
    big_p = np.broadcast_to(np.zeros(3), (HUGE, 3))
    big_t = np.broadcast_to(np.zeros(2), (HUGE, 2))
    refused(pamip.LimitError, f"positions: has {HUGE} rows; pamip takes at most 805306368",
            pamip.mip_chain, big_p, big_t, TEX)
    refused(pamip.LimitError, f"indices: has {HUGE} rows", pamip.mip_chain, POS, UV, TEX,
            indices=np.broadcast_to(np.int32(0), (HUGE, 3)))
    refused(pamip.LimitError, "texture: 1048576 x 1048576 is out of range", pamip.mip_chain,
            POS, UV, np.broadcast_to(np.uint8(0), (2 ** 20, 2 ** 20, 3)), indices=IX)
    # Within the row limit, but the copies are past the budget (int8 indices widened).
    refused(pamip.LimitError, "positions, uvs, indices and texture: copying them would need about",
            pamip.mip_chain, POS, UV, TEX, indices=np.broadcast_to(np.int8(0), (2 ** 27, 3)),
            max_memory="64MiB")
    refused(pamip.LimitError, f"levels[0]: 1 x {HUGE} is out of range", pamip.write_ktx2,
            [np.broadcast_to(np.uint8(0), (HUGE, 1))], "x.ktx2")


def test_levels_beyond_any_chain_are_refused_without_reading_them_all(tmp_path):
    lv = levels_of(TEX)
    refused(pamip.InputError, "levels: has 16 levels, but a 16 x 16 chain has at most 5",
            pamip.write_ktx2, [lv[0]] * 10 ** 6, tmp_path / "x.ktx2")

    def endless():
        while True:
            yield lv[0]
    refused(pamip.InputError, "levels: has 16 levels", pamip.write_ktx2, endless(), tmp_path / "x.ktx2")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kw,error,start", [
    (dict(views=10 ** 9), pamip.LimitError, "--views 1000000000 is out of range; it goes from 1 to 256"),
    (dict(views=10 ** 30), pamip.LimitError, "views: 1000000000000000000000000000000 is out of range"),
    (dict(views=0), pamip.UsageError, "--views must be at least 1"),
    (dict(size=10 ** 6), pamip.LimitError, "--size: 1000000 x 1000000 is out of range; sizes go from 1 to 8192"),
    (dict(samples=10 ** 9), pamip.UsageError, "--samples must be between 1 and 64"),
    (dict(distances=10 ** 9), pamip.UsageError, "--distances must be between 1 and 24"),
    (dict(plane_texture_size=10 ** 9), pamip.LimitError, "--plane-texture-size: 1000000000 x 1000000000 is out of range"),
    (dict(size=8192, samples=64, plane_texture_size=16, max_memory="256MiB"), pamip.LimitError, "this run would need about"),
])
def test_eval_counts_and_memory(tmp_path, kw, error, start):
    args = dict(scene="plane", out=tmp_path / "e", size=16, distances=1, samples=1)
    args.update(kw)
    refused(error, start, pamip.eval, **args)
    assert not (tmp_path / "e").exists()


# --------------------------------------------------------------------------------------------
# Wrong argument types and out-of-range integers: UsageError naming the argument

def call_mip_chain(**kw):
    return pamip.mip_chain(POS, UV, TEX, indices=IX, **kw)


@pytest.mark.parametrize("kw,start", [
    (dict(method=5), "method: expected a string, got int 5"),
    (dict(tolerance="1e-6"), "tolerance: expected a number, got str '1e-6'"),
    (dict(tolerance=10 ** 400), "tolerance: int "),
    (dict(normal_map="yes"), "normal_map: expected True or False, got str 'yes'"),
    (dict(v_up=1), "v_up: expected True or False, got int 1"),
    (dict(alpha=1), "alpha: expected a string, got int 1"),
    (dict(alpha_coverage="0.5"), "alpha_coverage: expected a number, got str '0.5'"),
    (dict(color=b"srgb"), "color: expected a string, got bytes b'srgb'"),
    (dict(edge=3), "edge: expected 'repeat', 'clamp' or 'mirror', or a pair (u, v) of them, got int 3"),
    (dict(gutter=-1), "gutter: -1 is out of range; it goes from 0 to 4294967295"),
    (dict(gutter=2 ** 40), "gutter: 1099511627776 is out of range; it goes from 0 to 4294967295"),
    (dict(gutter=2 ** 70), "gutter: 1180591620717411303424 is out of range"),
    (dict(gutter=2.0), "gutter: expected an integer, got float 2.0"),
    (dict(max_memory=True), "max_memory: True is not a size"),
    (dict(max_memory=-5), "max_memory: -5 is not a size"),
])
def test_mip_chain_argument_types(kw, start):
    refused(pamip.UsageError, start, call_mip_chain, **kw)


@pytest.mark.parametrize("kw,start", [
    (dict(uastc_quality=-1), "uastc_quality: -1 is out of range; it goes from 0 to 4"),
    (dict(uastc_quality=2 ** 70), "uastc_quality: 1180591620717411303424 is out of range; it goes from 0 to 4"),
    (dict(uastc_quality=9), "uastc_quality: 9 is out of range; it goes from 0 to 4"),
    (dict(uastc_quality=2.5), "uastc_quality: expected an integer, got float 2.5"),
    (dict(uastc_quality=True), "uastc_quality: expected an integer, got bool True"),
    (dict(zstd_level=30), "zstd_level: 30 is out of range; it goes from 1 to 22"),
    (dict(codec=7), "codec: expected a string, got int 7"),
    (dict(normal_map=None, color=["srgb"]), "color: expected a string, got list ['srgb']"),
])
def test_write_ktx2_argument_types(tmp_path, kw, start):
    refused(pamip.UsageError, start, pamip.write_ktx2, levels_of(TEX), tmp_path / "x.ktx2", **kw)
    assert list(tmp_path.iterdir()) == []


def test_paths_and_lists_and_indices(tmp_path):
    lv = levels_of(TEX)
    refused(pamip.UsageError, "path: expected a path (str or os.PathLike), got int 5", pamip.write_ktx2, lv, 5)
    refused(pamip.UsageError, "mesh: expected a path (str or os.PathLike), got NoneType None", pamip.generate, None)
    write_png(tmp_path / "t.png", noise((8, 8, 3), np.uint8))
    write_obj(tmp_path / "m.obj", POS, UV, IX, "t.png")
    m = tmp_path / "m.obj"
    refused(pamip.UsageError, "methods: expected a list of strings, got str 'box'", pamip.generate, m, methods="box")
    refused(pamip.UsageError, "methods[1]: expected a string, got int 5", pamip.generate, m, methods=["box", 5])
    refused(pamip.UsageError, "formats: expected a list of strings, got int 3", pamip.generate, m, formats=3)
    refused(pamip.UsageError, "texture_index: -1 is out of range", pamip.generate, m, texture_index=-1)
    refused(pamip.UsageError, "objective: expected True or False, got str 'no'", pamip.generate, m, objective="no")
    refused(pamip.UsageError, "mask_coverage: expected True or False, got int 0", pamip.process_gltf, m, tmp_path / "x.glb", mask_coverage=0)
    refused(pamip.UsageError, "views: expected an integer, got str '8'", pamip.eval, scene="plane", views="8")
    refused(pamip.UsageError, "views: -1 is out of range", pamip.eval, scene="plane", views=-1)
    refused(pamip.UsageError, "fov: expected a number, got str '40'", pamip.eval, scene="plane", fov="40")
    refused(pamip.UsageError, "scene: expected a string, got int 1", pamip.eval, scene=1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.mtl", "m.obj", "t.png"]


def test_numpy_scalars_are_accepted():
    a = call_mip_chain(gutter=np.int64(4), tolerance=np.float32(1e-6), v_up=np.bool_(False))
    b = call_mip_chain(gutter=4, tolerance=1e-6)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


# --------------------------------------------------------------------------------------------
# Finite input, finite output; level 0 is the input

MAX = float(2 ** 60)


def srgb_max():
    """The largest float whose sRGB decoding stays within 2^60."""
    x = 1e7
    while (((x * 1.01) + 0.055) / 1.055) ** 2.4 <= MAX:
        x *= 1.01
    return x


@pytest.mark.parametrize("color", ["linear", "srgb"])
@pytest.mark.parametrize("alpha", ["straight", "premultiplied"])
@pytest.mark.parametrize("seed", [1, 2])
def test_extreme_floats_give_finite_levels_and_level_0_unchanged(color, alpha, seed):
    top = MAX if color == "linear" else 0.98 * srgb_max()
    values = np.array([top, -top, top * 0.999, 1e-38, 0.0, -1e-30, top / 3, 2.0, 1e-6], np.float32)
    rng = np.random.default_rng(seed)
    tex = rng.choice(values, (13, 19, 4)).astype(np.float32)
    for m in pamip.methods():
        levels = pamip.mip_chain(POS, UV, tex, indices=IX, method=m, color=color, alpha=alpha)
        assert levels[0].tobytes() == tex.tobytes(), f"{m}: level 0 is not the input"
        for l, lv in enumerate(levels):
            assert np.isfinite(lv).all(), f"{m} {color} {alpha}: level {l}"


def test_srgb_float_level_0_is_bit_exact():
    tex = np.full((8, 8, 3), 2.0, np.float32)
    tex[0, 0] = [0.5, 1e-7, -0.25]
    levels = pamip.mip_chain(POS, UV, tex, indices=IX, method="pam-box", color="srgb")
    assert levels[0].tobytes() == tex.tobytes()
    assert float(levels[0][1, 1, 0]) == 2.0


def test_float_samples_past_the_bound_are_refused(tmp_path):
    tex = noise((8, 8, 3), np.float32)
    tex[2, 5, 1] = 1e30
    refused(pamip.InputError, "texture: the sample at row 2, column 5, channel 1 is 1e30; float samples may be at most 2^60",
            pamip.mip_chain, POS, UV, tex, indices=IX)
    tex[2, 5, 1] = 1e10  # fine in linear light, past the bound once decoded from sRGB
    refused(pamip.InputError, "texture: the sample at row 2, column 5, channel 1 is 10000000000, ",
            pamip.mip_chain, POS, UV, tex, indices=IX, color="srgb")
    lv = levels_of(noise((8, 8, 3), np.float32))
    lv[1] = lv[1].copy()
    lv[1][0, 0, 0] = np.inf
    refused(pamip.InputError, "levels[1]: the sample at row 0, column 0, channel 0 is inf", pamip.write_ktx2, lv, tmp_path / "x.ktx2")
    assert list(tmp_path.iterdir()) == []


def test_exr_with_an_infinite_sample_is_refused_naming_the_file(tmp_path):
    a = noise((8, 8, 3), np.float32)
    a[0, 3, 2] = np.inf
    write_exr(tmp_path / "t.exr", a)
    write_obj(tmp_path / "m.obj", POS, UV, IX, "t.exr")
    with pytest.raises(pamip.InputError) as e:
        pamip.generate(tmp_path / "m.obj", out=tmp_path / "out")
    msg = str(e.value)
    assert msg.endswith("t.exr: the sample at row 0, column 3, channel 2 is inf; float textures must be finite"), msg
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------------------------
# The smaller ones

def test_write_ktx2_refuses_a_one_channel_normal_map_like_mip_chain(tmp_path):
    grey = noise((16, 16), np.uint8)
    want = "a normal map needs two (X, Y) or more channels; this texture has one"
    refused(pamip.UsageError, want, pamip.mip_chain, POS, UV, grey, indices=IX, normal_map=True)
    for writer in [pamip.write_ktx2, pamip.write_dds]:
        refused(pamip.UsageError, want, writer, levels_of(grey), tmp_path / "n.tex", normal_map=True)
    assert list(tmp_path.iterdir()) == []


def test_uint64_indices_past_2_63_are_reported_as_they_are():
    ix = IX.astype(np.uint64)
    ix[4, 1] = 2 ** 63 + 5
    refused(pamip.InputError, f"indices: row 4 refers to vertex {2 ** 63 + 5}, but there are {len(POS)} vertices",
            pamip.mip_chain, POS, UV, TEX, indices=ix)
    ix[4, 1] = 2 ** 64 - 1
    refused(pamip.InputError, f"indices: row 4 refers to vertex {2 ** 64 - 1},", pamip.mip_chain, POS, UV, TEX, indices=ix)


def test_big_endian_arrays_are_accepted():
    want = pamip.mip_chain(POS, UV, TEX, indices=IX, method="pam-tent")
    for pos, uv, ix in [(POS.astype(">f8"), UV.astype(">f4"), IX.astype(">i4")),
                        (POS.astype(">f4"), UV.astype(">f8"), IX.astype(">u8"))]:
        got = pamip.mip_chain(pos, uv, TEX, indices=ix, method="pam-tent")
        if pos.dtype.itemsize == 4 or uv.dtype.itemsize == 4:
            # float32 positions or UVs are another mesh: compare with the native float32 one.
            want2 = pamip.mip_chain(pos.astype(pos.dtype.newbyteorder("=")), uv.astype(uv.dtype.newbyteorder("=")), TEX,
                                    indices=IX, method="pam-tent")
            assert all(np.array_equal(a, b) for a, b in zip(got, want2))
        else:
            assert all(np.array_equal(a, b) for a, b in zip(got, want))
    for dtype in [">u2", ">f4"]:
        native = noise((16, 16, 3), np.dtype(dtype).newbyteorder("=").type)
        a = pamip.mip_chain(POS, UV, native, indices=IX, method="box")
        b = pamip.mip_chain(POS, UV, native.astype(dtype), indices=IX, method="box")
        assert all(np.array_equal(x, y) for x, y in zip(a, b)), dtype
    refused(pamip.InputError, "positions: has dtype >i4; expected float32 or float64", pamip.mip_chain,
            POS.astype(">i4"), UV, TEX, indices=IX)


def test_no_abort_in_a_child_interpreter():
    """The worst of the above in a fresh interpreter: it exits normally (an abort, SIGABRT,
    would be -6), having printed the LimitError."""
    code = (
        "import numpy as np, pamip\n"
        "p = np.broadcast_to(np.zeros(3), (2**40, 3)); t = np.broadcast_to(np.zeros(2), (2**40, 2))\n"
        "tex = np.zeros((4, 4), np.uint8)\n"
        "for call in [lambda: pamip.mip_chain(p, t, tex), lambda: pamip.eval(scene='plane', views=10**9),\n"
        "             lambda: pamip.write_ktx2([np.broadcast_to(np.uint8(0), (2**40, 1))], 'x.ktx2')]:\n"
        "    try:\n"
        "        call()\n"
        "    except pamip.LimitError as e:\n"
        "        print('LimitError:', e)\n"
    )
    r = subprocess.run([os.environ.get("PYTHON", __import__("sys").executable), "-c", code],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, (r.returncode, r.stderr)
    assert r.stdout.count("LimitError:") == 3, r.stdout
