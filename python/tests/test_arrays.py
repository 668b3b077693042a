"""Arrays in and out: every dtype and channel count, the mesh conventions, and every class of
bad array refused with one clear line (never a crash)."""

import numpy as np
import pytest

import pamip
from conftest import atlas, noise

POS, UV, IX = atlas()


def chain(texture, **kw):
    return pamip.mip_chain(POS, UV, texture, indices=IX, **kw)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
@pytest.mark.parametrize("channels", [None, 1, 2, 3, 4])
def test_every_dtype_and_channel_count(dtype, channels):
    shape = (20, 36) if channels is None else (20, 36, channels)
    tex = noise(shape, dtype)
    for m in ["box", "pam-box", "pam-bilinear"]:
        levels = chain(tex, method=m)
        assert [l.shape[:2] for l in levels] == [(20, 36), (10, 18), (5, 9), (2, 4), (1, 2), (1, 1)]
        for l in levels:
            assert l.dtype == dtype and l.shape[2:] == shape[2:]
        assert np.array_equal(levels[0], tex), "level 0 is the input"


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_constant_texture_stays_constant(dtype):
    value = {np.uint8: 173, np.uint16: 40000, np.float32: 0.375}[dtype]
    tex = np.full((32, 32, 3), value, dtype)
    for m in pamip.methods():
        for level in chain(tex, method=m, edge=("clamp", "mirror")):
            assert np.all(level == value), m


def test_default_method_is_the_library_constant():
    assert pamip.DEFAULT_METHOD in pamip.methods()
    tex = noise((32, 32, 3), np.uint8)
    default = chain(tex)
    named = chain(tex, method=pamip.DEFAULT_METHOD)
    assert all(np.array_equal(a, b) for a, b in zip(default, named))
    other = next(m for m in pamip.methods() if m != pamip.DEFAULT_METHOD and m.startswith("pam"))
    assert not all(np.array_equal(a, b) for a, b in zip(default, chain(tex, method=other)))


def test_conventions_per_corner_v_up_and_strides():
    tex = noise((32, 32, 3), np.uint8)
    want = chain(tex, method="pam-tent")
    corners = IX.reshape(-1)
    same = [
        pamip.mip_chain(POS[corners], UV[corners], tex, method="pam-tent"),
        pamip.mip_chain(POS, UV * [1, -1] + [0, 1], tex, indices=IX, method="pam-tent", v_up=True),
        pamip.mip_chain(POS.astype(np.float32).astype(np.float64), UV, tex, indices=IX.astype(np.uint16),
                        method="pam-tent") if np.array_equal(POS.astype(np.float32), POS) else want,
        # Non-contiguous views: a flipped, strided texture copy and Fortran-ordered arrays.
        pamip.mip_chain(np.asfortranarray(POS), UV[:, ::-1][:, ::-1], np.ascontiguousarray(tex[::-1])[::-1],
                        indices=np.asfortranarray(IX), method="pam-tent"),
    ]
    for s in same:
        assert all(np.array_equal(a, b) for a, b in zip(want, s))
    wide = np.zeros((32, 64, 3), np.uint8)
    wide[:, ::2] = tex
    assert all(np.array_equal(a, b) for a, b in zip(want, chain(wide[:, ::2], method="pam-tent")))


def test_normal_map_gets_z_and_unit_length():
    xy = np.stack(np.meshgrid(np.linspace(0.3, 0.7, 16), np.linspace(0.4, 0.6, 16)), axis=2)
    tex = (xy * 255).round().astype(np.uint8)
    levels = chain(tex, method="pam-box", normal_map=True)
    assert levels[0].shape == (16, 16, 3)
    n = levels[2].astype(np.float64) / 255 * 2 - 1
    assert np.allclose(np.linalg.norm(n, axis=2), 1, atol=0.02)


def test_premultiplied_alpha_and_coverage():
    tex = noise((32, 32, 4), np.uint8)
    a = chain(tex, method="box", alpha="premultiplied")
    b = chain(tex, method="box")
    assert not np.array_equal(a[1], b[1])
    c = chain(tex, method="pam-box", alpha_coverage=0.5)
    for l in c[1:4]:
        assert abs(np.mean(l[:, :, 3] >= 128) - np.mean(tex[:, :, 3] >= 128)) < 0.1


BAD = [
    # (arguments changed, error class, the line's start)
    (dict(positions=POS[:, :2]), pamip.InputError, "positions: has shape ("),
    (dict(positions=POS[:0]), pamip.InputError, "positions: is empty (shape (0, 3)); a mesh needs at least one triangle"),
    (dict(uvs=UV[:-1]), pamip.InputError, "uvs: has "),
    (dict(positions=np.where(np.arange(len(POS))[:, None] == 3, np.nan, POS)), pamip.InputError,
     "positions: row 3 holds NaN; coordinates must be finite"),
    (dict(uvs=np.where(np.arange(len(UV))[:, None] == 1, np.inf, UV)), pamip.InputError, "uvs: row 1 holds inf"),
    (dict(positions=POS.astype(np.int32)), pamip.InputError, "positions: has dtype int32; expected float32 or float64"),
    (dict(positions=[[0, 0, 0], [1, 0]]), pamip.InputError, "positions: cannot be read as an array"),
    (dict(indices=IX[:, :2]), pamip.InputError, "indices: has shape"),
    (dict(indices=IX[:0]), pamip.InputError, "indices: is empty"),
    (dict(indices=IX.astype(np.float64)), pamip.InputError, "indices: has dtype float64; expected integers"),
    (dict(indices=np.where(IX == 5, -1, IX)), pamip.InputError, "indices: row "),
    (dict(indices=np.where(IX == 5, 2**63 + 1, IX).astype(np.uint64)), pamip.InputError, "indices: row "),
    (dict(indices=None, positions=POS[:7], uvs=UV[:7]), pamip.InputError, "positions: has 7 rows, not a multiple of 3"),
    (dict(texture=np.zeros((0, 8, 3), np.uint8)), pamip.InputError, "texture: the image is empty (8 x 0 texels)"),
    (dict(texture=np.zeros((8, 8, 5), np.uint8)), pamip.InputError, "texture: has shape (8, 8, 5); expected"),
    (dict(texture=np.zeros((8,), np.uint8)), pamip.InputError, "texture: has shape (8,); expected"),
    (dict(texture=np.zeros((8, 8), np.float64)), pamip.InputError, "texture: has dtype float64; expected uint8, uint16 or float32"),
    (dict(texture=np.zeros((8, 8), bool)), pamip.InputError, "texture: has dtype bool"),
    (dict(texture=np.full((8, 8, 2), np.nan, np.float32)), pamip.InputError,
     "texture: the sample at row 0, column 0, channel 0 is NaN; float textures must be finite"),
    (dict(texture="texture.png"), pamip.InputError, "texture: has dtype <U11"),
    (dict(texture=np.zeros((20000, 1), np.uint8)), pamip.LimitError, "texture: 1 x 20000 is out of range"),
    (dict(uvs=UV + 2.0**25), pamip.LimitError, "the mesh (positions, uvs, indices): triangle 0 has the UV coordinate"),
    (dict(positions=np.zeros_like(POS)), pamip.InputError, "the mesh (positions, uvs, indices): none of its"),
    (dict(max_memory="1MiB"), pamip.LimitError, "this run would need about"),
    (dict(method="pam-bogus"), pamip.UsageError, "method: unknown method 'pam-bogus'"),
    (dict(edge="wrap"), pamip.UsageError, "edge: unknown edge mode 'wrap'"),
    (dict(edge=("clamp",)), pamip.UsageError, "edge: expected 'repeat', 'clamp' or 'mirror', or a pair"),
    (dict(color="rgb"), pamip.UsageError, "color: "),
    (dict(alpha="pre"), pamip.UsageError, "alpha: unknown alpha mode 'pre'"),
    (dict(alpha_coverage=0.5), pamip.UsageError, "--alpha-coverage needs a texture with alpha"),
    (dict(normal_map=True, texture=np.zeros((8, 8), np.uint8)), pamip.UsageError, "a normal map needs two"),
    (dict(tolerance=2.0), pamip.UsageError, "tolerance 2 is not between 0 and 1"),
    (dict(max_memory="lots"), pamip.UsageError, "max_memory: invalid size 'lots'"),
    (dict(max_memory=0), pamip.UsageError, "max_memory: 0 is not a size"),
]


@pytest.mark.parametrize("change,error,start", BAD, ids=[b[2][:40] for b in BAD])
def test_bad_arrays_and_options_raise_one_line(change, error, start):
    kw = dict(positions=POS, uvs=UV, texture=np.zeros((8, 8, 3), np.uint8), indices=IX)
    kw.update(change)
    with pytest.raises(error) as e:
        pamip.mip_chain(kw.pop("positions"), kw.pop("uvs"), kw.pop("texture"), **kw)
    msg = str(e.value)
    assert msg.startswith(start), msg
    assert "\n" not in msg
    assert isinstance(e.value, pamip.Error)


def test_error_classes_are_python_ones():
    assert issubclass(pamip.InputError, ValueError) and issubclass(pamip.UsageError, ValueError)
    assert issubclass(pamip.OutputError, OSError)
    for c in [pamip.InputError, pamip.UsageError, pamip.LimitError, pamip.OutputError]:
        assert issubclass(c, pamip.Error)


def test_write_errors(tmp_path):
    levels = chain(noise((16, 16, 3), np.uint8), method="box")
    cases = [
        ([], pamip.InputError, "levels: is empty"),
        (levels + [levels[-1]], pamip.InputError, "levels: has 6 levels, but a 16 x 16 chain has at most 5"),
        ([levels[0], levels[2]], pamip.InputError, "levels[1]: is 4 x 4 (width x height), but level 1 of a 16 x 16 chain is 8 x 8"),
        ([levels[0], levels[1].astype(np.uint16)], pamip.InputError, "levels[1]: is uint16 with 3 channel(s), but level 0 is uint8"),
        ([levels[0], levels[1][:, :, :2]], pamip.InputError, "levels[1]: is uint8 with 2 channel(s)"),
        ([levels[0].astype(np.int64)], pamip.InputError, "levels[0]: has dtype int64"),
    ]
    for lv, error, start in cases:
        with pytest.raises(error) as e:
            pamip.write_ktx2(lv, tmp_path / "x.ktx2")
        assert str(e.value).startswith(start), str(e.value)
    with pytest.raises(pamip.UsageError, match="output is a directory"):
        pamip.write_ktx2(levels, tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(pamip.OutputError, match="cannot write"):
        pamip.write_ktx2(levels, tmp_path / "file" / "x.ktx2")
    with pytest.raises(pamip.UsageError, match="--codec uastc needs --format ktx2"):
        pamip.write_dds(levels, tmp_path / "x.dds", codec="uastc")
    with pytest.raises(pamip.UsageError, match="codec: unknown"):
        pamip.write_ktx2(levels, tmp_path / "x.ktx2", codec="astc")
    with pytest.raises(pamip.UsageError, match="zstd_level: 30 is out of range; it goes from 1 to 22"):
        pamip.write_ktx2(levels, tmp_path / "x.ktx2", zstd_level=30)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"], "nothing was written"
    # A partial chain is a valid KTX2 file too.
    assert pamip.write_ktx2(levels[:2], tmp_path / "two.ktx2", color="linear") == "R8G8B8A8_UNORM"
    assert pamip.write_dds(levels, tmp_path / "n.dds", codec="none") == "R8G8B8A8_SRGB"
