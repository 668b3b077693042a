"""mip_chain gives exactly the levels the file pipeline writes: the CLI's PNG levels byte for
byte (8- and 16-bit) and its float KTX2 levels bit for bit, for every method."""

import numpy as np
import pytest
from PIL import Image

import pamip
from conftest import atlas, noise, read_ktx2, read_obj, read_png, write_exr, write_obj, write_png

METHODS = list(pamip.methods())


def assert_levels(levels, files, what):
    assert len(levels) == len(files), what
    for l, (got, f) in enumerate(zip(levels, files)):
        want = read_png(f)
        got = got if got.ndim == 3 else got[:, :, None]
        assert got.dtype == want.dtype, f"{what} level {l}"
        assert np.array_equal(got, want), f"{what} level {l}: {np.count_nonzero(got != want)} samples differ"


def cli_levels(cli, out, mesh, method, *args):
    """The CLI's levels of `method` run alone: `pamip generate MESH -m METHOD ...`. (Alone,
    because pam-box and box-ignore read per-texel areas, which a run that also has a moment
    method takes from the moments: equal to about 1e-7, not bit for bit.)"""
    d = out / method
    cli("generate", mesh, "--method", method, *args, "--out", d)
    return d


def png_levels(d, stem, method):
    files = sorted(d.glob(f"{stem}.{method}.mip*.png"), key=lambda p: int(p.stem.rsplit("mip", 1)[1]))
    assert files, f"no levels of {method} in {d}"
    return files


def test_demo_8bit_every_method(demo, cli, tmp_path):
    positions, uvs = read_obj(demo / "demo.obj")
    texture = read_png(demo / "demo_texture.png")
    for m in METHODS:
        levels = pamip.mip_chain(positions, uvs, texture, method=m, v_up=True)
        d = cli_levels(cli, tmp_path, demo / "demo.obj", m, "--format", "png")
        assert_levels(levels, png_levels(d, "demo_texture", m), f"demo {m}")
    # `pamip demo` itself (every method in one run) agrees for the methods that measure the
    # moments, which every run of them does.
    for m in METHODS[5:]:
        levels = pamip.mip_chain(positions, uvs, texture, method=m, v_up=True)
        assert_levels(levels, png_levels(demo, "demo_texture", m), f"pamip demo {m}")


def test_demo_16bit_every_method(demo, cli, tmp_path):
    positions, uvs = read_obj(demo / "demo.obj")
    # 16-bit content whose low bytes matter: the demo texture plus noise.
    t8 = read_png(demo / "demo_texture.png").astype(np.uint32)
    t16 = np.clip(t8 * 257 + noise(t8.shape, np.uint16) % 200, 0, 65535).astype(np.uint16)
    write_png(tmp_path / "t16.png", t16)
    for m in METHODS:
        levels = pamip.mip_chain(positions, uvs, t16, method=m, v_up=True)
        assert levels[0].dtype == np.uint16
        d = cli_levels(cli, tmp_path, demo / "demo.obj", m, "--texture", tmp_path / "t16.png",
                       "--format", "png")
        assert_levels(levels, png_levels(d, "t16", m), f"16-bit {m}")


@pytest.mark.parametrize("channels", [3, 4])
def test_demo_float32_every_method(demo, cli, tmp_path, channels):
    """Float textures against the library's float levels: the CLI reads an OpenEXR and writes
    its chain as R32G32B32A32_SFLOAT KTX2 (HDR values above 1 kept)."""
    positions, uvs = read_obj(demo / "demo.obj")
    t = read_png(demo / "demo_texture.png")[:, :, :1].astype(np.float32) / 64.0
    tex = np.concatenate([t, noise(t.shape[:2] + (channels - 1,), np.float32)], axis=2)
    write_exr(tmp_path / "f.exr", tex)
    for m in METHODS:
        levels = pamip.mip_chain(positions, uvs, tex, method=m, v_up=True)
        d = cli_levels(cli, tmp_path, demo / "demo.obj", m, "--texture", tmp_path / "f.exr",
                       "--format", "ktx2")
        vk, want = read_ktx2(d / f"f.{m}.ktx2")
        assert vk == 109  # R32G32B32A32_SFLOAT
        assert len(levels) == len(want) == 7
        assert levels[0].max() > 1.0
        for l, (g, w) in enumerate(zip(levels, want)):
            assert g.dtype == np.float32
            assert np.array_equal(g.view(np.uint32), w[:, :, :channels].view(np.uint32)), f"{m} level {l}"


def test_spot_every_method(spot, cli, tmp_path):
    """The extra check on a real asset (skipped where the shared assets are absent)."""
    positions, uvs = read_obj(spot)
    texture = read_png(spot.parent / "spot_texture.png")
    # 16-bit: the texture resampled to 256^2 (the full size would double the test's time).
    small = np.asarray(Image.fromarray(texture).resize((256, 256), Image.LANCZOS))
    t16 = small.astype(np.uint16) * 257 + noise(small.shape, np.uint16) % 257
    write_png(tmp_path / "spot16.png", t16)
    for m in METHODS:
        levels = pamip.mip_chain(positions, uvs, texture, method=m, v_up=True)
        d = cli_levels(cli, tmp_path / "8", spot, m, "--format", "png")
        assert_levels(levels, png_levels(d, "spot_texture", m), f"spot {m}")
        # 16-bit levels from the KTX2 file (R16G16B16A16_UNORM; pure-Python PNG decoding of
        # 16-bit levels is slow).
        levels = pamip.mip_chain(positions, uvs, t16, method=m, v_up=True)
        d = cli_levels(cli, tmp_path / "16", spot, m, "--texture", tmp_path / "spot16.png",
                       "--format", "ktx2")
        vk, want = read_ktx2(d / f"spot16.{m}.ktx2")
        assert vk == 91 and len(want) == len(levels) == 9
        for l, (g, w) in enumerate(zip(levels, want)):
            assert np.array_equal(g, w[:, :, :3]), f"spot 16-bit {m} level {l}"


def test_generate_and_mip_chain_agree_without_the_cli(tmp_path):
    """Runs anywhere: the binding's own generate (the file pipeline) on an atlas made here."""
    positions, uvs, indices = atlas()
    tex = noise((40, 48, 4), np.uint8)
    write_png(tmp_path / "atlas.png", tex)
    write_obj(tmp_path / "atlas.obj", positions, uvs, indices, "atlas.png")
    p, t = read_obj(tmp_path / "atlas.obj")
    for m in METHODS:
        report = pamip.generate(tmp_path / "atlas.obj", out=tmp_path / m, methods=[m],
                                formats=["png"], edge="clamp")
        assert [r["name"] for r in report["methods"]] == [m]
        levels = pamip.mip_chain(p, t, tex, method=m, edge="clamp", v_up=True)
        assert_levels(levels, png_levels(tmp_path / m, "atlas", m), f"atlas {m}")


def test_float64_obj_values_give_the_cli_bytes_on_a_large_mesh(cli, tmp_path):
    """A mesh of the size of real assets (40,328 triangles, a 1024^2 texture) written with
    decimals that float32 cannot hold: its values read as Python floats give `pamip
    generate`'s bytes on the same OBJ, for an area method and a moment one."""
    n = 142
    rng = np.random.default_rng(7)
    gu, gv = np.meshgrid(np.linspace(0.0, 1.0, n + 1), np.linspace(0.0, 1.0, n + 1))
    uv = np.stack([gu, gv], -1).reshape(-1, 2)
    # A bumpy sheet, UVs warped so that texel density varies across it; 15 significant digits.
    uv = 0.02 + 0.96 * (uv + 0.004 * np.sin(9.0 * uv[:, ::-1]))
    pos = np.column_stack([gu.ravel() * 2.0, gv.ravel() * 1.3, 0.05 * np.sin(7.0 * gu.ravel()) * np.cos(5.0 * gv.ravel())])
    q = lambda x: np.array([float(f"{v:.15g}") for v in x.ravel()]).reshape(x.shape)
    pos, uv = q(pos + 1e-9 * rng.standard_normal(pos.shape)), q(uv)
    faces = []
    for y in range(n):
        for x in range(n):
            a = y * (n + 1) + x
            faces += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    faces = np.array(faces)
    texture = noise((1024, 1024, 3), np.uint8, seed=3)
    write_png(tmp_path / "big.png", texture)
    obj = tmp_path / "big.obj"
    (tmp_path / "big.mtl").write_text("newmtl m\nmap_Kd big.png\n")
    lines = ["mtllib big.mtl", "usemtl m"]
    lines += [f"v {p[0]:.15g} {p[1]:.15g} {p[2]:.15g}" for p in pos]
    lines += [f"vt {t[0]:.15g} {t[1]:.15g}" for t in uv]
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in t) for t in faces]
    obj.write_text("\n".join(lines) + "\n")
    assert len(faces) == 40328
    positions, uvs = read_obj(obj)
    assert positions.dtype == np.float64
    # The values need float64: float32 would round them.
    assert np.any(positions.astype(np.float32).astype(np.float64) != positions)
    sensitive = False
    for m in ["pam-box", "pam-tent"]:
        levels = pamip.mip_chain(positions, uvs, texture, method=m, v_up=True)
        d = cli_levels(cli, tmp_path, obj, m, "--format", "png")
        assert_levels(levels, png_levels(d, "big", m), f"40k-triangle mesh {m}")
        # The same values rounded to float32 (what the loader used to read) give other bytes:
        # the comparison above can tell the two apart.
        f32 = pamip.mip_chain(positions.astype(np.float32), uvs.astype(np.float32), texture, method=m, v_up=True)
        sensitive |= any(not np.array_equal(a, b) for a, b in zip(levels, f32))
    assert sensitive, "float32-rounded coordinates gave the same chains: the mesh cannot tell"


def test_write_ktx2_and_dds_equal_the_cli_files(demo, cli, tmp_path):
    positions, uvs = read_obj(demo / "demo.obj")
    texture = read_png(demo / "demo_texture.png")
    cli("generate", demo / "demo.obj", "--method", "pam-box", "--format", "ktx2", "--format", "dds",
        "--out", tmp_path / "cli")
    cli("generate", demo / "demo.obj", "--method", "pam-box", "--format", "ktx2", "--codec", "uastc",
        "--out", tmp_path / "uastc")
    levels = pamip.mip_chain(positions, uvs, texture, method="pam-box", v_up=True)
    assert pamip.write_ktx2(levels, tmp_path / "a.ktx2") == "R8G8B8A8_SRGB"
    assert pamip.write_dds(levels, tmp_path / "a.dds") == "BC7_SRGB"
    assert pamip.write_ktx2(levels, tmp_path / "u.ktx2", codec="uastc") == "UASTC"
    for mine, theirs in [("a.ktx2", "cli/demo_texture.pam-box.ktx2"),
                         ("a.dds", "cli/demo_texture.pam-box.dds"),
                         ("u.ktx2", "uastc/demo_texture.pam-box.ktx2")]:
        assert (tmp_path / mine).read_bytes() == (tmp_path / theirs).read_bytes(), mine


@pytest.fixture(scope="module")
def demo256(cli, tmp_path_factory):
    """`pamip demo --size 256 -m pam-box`: at 64^2 the default band already covers every
    block of the coarser levels, at 256^2 it leaves empty space flat."""
    d = tmp_path_factory.mktemp("demo256")
    cli("demo", "--size", 256, "--method", "pam-box", "--format", "png", "--out", d)
    return d


@pytest.mark.parametrize("gutter", [0, "full", 16])
def test_gutter_matches_the_cli(demo256, cli, tmp_path, gutter):
    """`gutter=` is the CLI's `--gutter`: the same levels byte for byte, and a band other than
    the default changes the empty space of some coarser level."""
    demo = demo256
    positions, uvs = read_obj(demo / "demo.obj")
    texture = read_png(demo / "demo_texture.png")
    m = "pam-box"
    levels = pamip.mip_chain(positions, uvs, texture, method=m, v_up=True, gutter=gutter)
    d = cli_levels(cli, tmp_path, demo / "demo.obj", m, "--format", "png", "--gutter", str(gutter))
    assert_levels(levels, png_levels(d, "demo_texture", m), f"gutter {gutter}")
    default = pamip.mip_chain(positions, uvs, texture, method=m, v_up=True)
    assert np.array_equal(levels[0], default[0])
    assert any(not np.array_equal(a, b) for a, b in zip(levels[1:], default[1:]))


def test_gutter_rejects_what_the_cli_rejects(demo):
    positions, uvs = read_obj(demo / "demo.obj")
    texture = read_png(demo / "demo_texture.png")
    for bad in ["wide", -1, 1.5]:
        with pytest.raises(pamip.UsageError, match="gutter"):
            pamip.mip_chain(positions, uvs, texture, v_up=True, gutter=bad)


@pytest.mark.parametrize("fill", ["own", "push-pull"])
def test_gutter_fill_matches_the_cli(cli, tmp_path, fill):
    """`gutter_fill=` is the CLI's `--gutter-fill`: the same levels byte for byte, on an atlas
    painted into a flat background of its charts' colour (noise inside the warped plane's
    chart), which the own gutter keeps and push-pull does not."""
    positions, uvs, indices = atlas()
    h = w = 96
    tex = np.empty((h, w, 3), np.uint8)
    tex[:] = [242, 230, 217]
    tex[int(0.55 * h):int(0.85 * h), int(0.15 * w):int(0.45 * w)] = noise((int(0.85 * h) - int(0.55 * h), int(0.45 * w) - int(0.15 * w), 3), np.uint8)
    write_png(tmp_path / "flat.png", tex)
    write_obj(tmp_path / "flat.obj", positions, uvs, indices, "flat.png")
    p, t = read_obj(tmp_path / "flat.obj")
    m = "pam-box"
    levels = pamip.mip_chain(p, t, tex, method=m, v_up=True, gutter_fill=fill)
    d = cli_levels(cli, tmp_path, tmp_path / "flat.obj", m, "--format", "png", "--gutter-fill", fill)
    assert_levels(levels, png_levels(d, "flat", m), f"gutter_fill {fill}")
    default = pamip.mip_chain(p, t, tex, method=m, v_up=True)
    same = all(np.array_equal(a, b) for a, b in zip(levels, default))
    assert same == (fill == "own"), "own is the default, and push-pull differs from it here"


def test_gutter_fill_rejects_what_the_cli_rejects(demo):
    positions, uvs = read_obj(demo / "demo.obj")
    texture = read_png(demo / "demo_texture.png")
    for kw in [dict(gutter_fill="both"), dict(gutter="full", gutter_fill="own"),
               dict(gutter="full", gutter_fill="push-pull")]:
        with pytest.raises(pamip.UsageError, match="gutter_fill"):
            pamip.mip_chain(positions, uvs, texture, v_up=True, **kw)
