"""The commands mirrored from the CLI (generate, process_gltf, eval), methods(), the type
stubs and the package's doctest."""

import ast
import base64
import doctest
import inspect
import json
import struct
from pathlib import Path

import numpy as np
import pytest

import pamip
from conftest import atlas, noise, write_obj, write_png

POS, UV, IX = atlas()


def test_methods_and_default():
    m = pamip.methods()
    assert len(m) >= 10 and all(isinstance(d, str) and d for d in m.values())
    assert pamip.DEFAULT_METHOD in m


def test_generate_report_and_files(tmp_path):
    write_png(tmp_path / "t.png", noise((32, 32, 3), np.uint8))
    write_obj(tmp_path / "m.obj", POS, UV, IX, "t.png")
    r = pamip.generate(tmp_path / "m.obj", out=tmp_path / "out", methods=["box", "pam-bilinear"],
                       formats=["png", "ktx2", "dds"], codec="bc7", objective=True)
    assert r["inputs"]["width"] == 32 and r["inputs"]["measure"]["triangles"] == len(IX)
    assert [m["name"] for m in r["methods"]] == ["box", "pam-bilinear"]
    assert r["methods"][1]["solver"]["relative_residual"] <= 1e-6
    assert r["methods"][1]["objective"] <= r["methods"][0]["objective"]
    for m in r["methods"]:
        assert all(Path(f).is_file() for f in m["files"]) and len(m["files"]) == 6 + 2
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert "t.box.ktx2" in names and "t.pam-bilinear.dds" in names


def test_generate_errors(tmp_path):
    with pytest.raises(pamip.InputError, match=r"^.*missing\.obj: cannot read"):
        pamip.generate(tmp_path / "missing.obj", out=tmp_path / "out")
    write_png(tmp_path / "t.png", noise((8, 8, 3), np.uint8))
    write_obj(tmp_path / "m.obj", POS, UV, IX, "t.png")
    with pytest.raises(pamip.UsageError, match="format: unknown format 'gif'"):
        pamip.generate(tmp_path / "m.obj", formats=["gif"])
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "t.box.mip0.png").symlink_to(tmp_path / "t.png")
    with pytest.raises(pamip.UsageError, match="output would overwrite an input"):
        pamip.generate(tmp_path / "m.obj", out=tmp_path / "out", methods=["box"], formats=["png"])
    with pytest.raises(pamip.LimitError, match="would need about"):
        pamip.generate(tmp_path / "m.obj", out=tmp_path / "o", max_memory="1KiB")
    assert not (tmp_path / "o").exists()


def gltf(tmp_path):
    """A small glTF (external .bin and PNG) of the atlas."""
    pos = POS.astype("<f4")
    uv = UV.astype("<f4")
    ix = IX.astype("<u2")
    blob = pos.tobytes() + uv.tobytes() + ix.tobytes()
    (tmp_path / "a.bin").write_bytes(blob)
    write_png(tmp_path / "base.png", noise((32, 32, 4), np.uint8))
    n = len(pos)
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2,
                                    "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 33071, "wrapT": 10497}],
        "images": [{"uri": "base.png"}],
        "buffers": [{"uri": "a.bin", "byteLength": len(blob)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos.nbytes},
            {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": uv.nbytes},
            {"buffer": 0, "byteOffset": pos.nbytes + uv.nbytes, "byteLength": ix.nbytes},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
             "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": ix.size, "type": "SCALAR"},
        ],
    }
    (tmp_path / "a.gltf").write_text(json.dumps(doc))
    return tmp_path / "a.gltf"


def test_process_gltf(tmp_path):
    src = gltf(tmp_path)
    r = pamip.process_gltf(src, tmp_path / "out" / "a.gltf", codec="bc7")
    assert r["extension"] == "MSFT_texture_dds"
    (img,) = r["images"]
    assert img["method"] == pamip.DEFAULT_METHOD
    assert img["edges"] == {"u": "clamp", "v": "repeat"} and img["format"] == "BC7_SRGB"
    assert all(Path(f).is_file() for f in r["files"])
    out = json.loads((tmp_path / "out" / "a.gltf").read_text())
    assert "MSFT_texture_dds" in out["extensionsUsed"]
    with pytest.raises(pamip.UsageError, match="codec: unknown codec"):
        pamip.process_gltf(src, tmp_path / "x.glb", codec="etc")
    with pytest.raises(pamip.InputError):
        pamip.process_gltf(tmp_path / "base.png", tmp_path / "x.glb")


def test_inspect_and_max_texel_density(tmp_path):
    src = gltf(tmp_path)
    r = pamip.inspect(src, texel_density=1.0)
    (t,) = r["textures"]
    d = t["density"]
    assert t["width"] == 32 and t["uses"][0]["role"] == "baseColor"
    assert 0 < d["p5"] <= d["median"] <= d["p95"] and d["charts"] >= 1
    assert 0 < t["touched"] <= 1
    k = t["target"]["levels_to_drop"]
    assert k >= 1
    # The chain written under that target starts at level k.
    g = pamip.process_gltf(src, tmp_path / "d" / "a.gltf", codec="none", max_texel_density=1.0)
    (img,) = g["images"]
    assert img["levels_dropped"] == k and img["width"] == 32 >> k and img["gpu_bytes_saved"] > 0
    with pytest.raises(pamip.UsageError, match="texel density -1 is not a positive number"):
        pamip.process_gltf(src, tmp_path / "x.glb", max_texel_density=-1.0)
    with pytest.raises(pamip.UsageError, match="texel density 0 is not a positive number"):
        pamip.inspect(src, texel_density=0.0)


def test_eval_plane(tmp_path):
    r = pamip.eval(scene="plane", out=tmp_path / "ev", methods=["box", "pam-box"], size=32,
                   distances=2, samples=2, plane_texture_size=64, images=1)
    assert {s["method"] for s in r["summary"]} == {"box", "pam-box"}
    assert len(r["results"]) == 2 * 4 * 2  # methods x plane views x distances
    assert (tmp_path / "ev" / "report.json").is_file() and (tmp_path / "ev" / "index.html").is_file()
    with pytest.raises(pamip.UsageError, match="--distances must be between 1 and 24"):
        pamip.eval(scene="plane", out=tmp_path / "e2", distances=0)
    with pytest.raises(pamip.UsageError, match="give a mesh file, or --scene plane"):
        pamip.eval(out=tmp_path / "e3")
    assert not (tmp_path / "e2").exists() and not (tmp_path / "e3").exists()


def test_stubs_match_the_module():
    """Every public function of pamip/__init__.pyi has the runtime's parameters, kinds and
    defaults."""
    stub = ast.parse((Path(pamip.__file__).parent / "__init__.pyi").read_text())
    funcs = {f.name: f for f in stub.body if isinstance(f, ast.FunctionDef)}
    assert set(funcs) == {n for n in pamip.__all__ if callable(getattr(pamip, n)) and not isinstance(getattr(pamip, n), type)}
    for name, f in funcs.items():
        sig = inspect.signature(getattr(pamip, name))
        a = f.args
        pos = [x.arg for x in a.args]
        kw = [x.arg for x in a.kwonlyargs]
        params = list(sig.parameters.values())
        assert [p.name for p in params if p.kind == p.POSITIONAL_OR_KEYWORD] == pos, name
        assert [p.name for p in params if p.kind == p.KEYWORD_ONLY] == kw, name
        stub_defaults = [ast.literal_eval(d) if d is not None else inspect.Parameter.empty
                         for d in [None] * (len(a.args) - len(a.defaults)) + a.defaults + a.kw_defaults]
        runtime = [p.default for p in params]
        for p, s, r in zip(params, stub_defaults, runtime):
            if r is Ellipsis:  # a Rust default pyo3 cannot print (the output paths)
                assert s is not inspect.Parameter.empty, f"{name}({p.name})"
                continue
            assert s == r, f"{name}({p.name}): stub {s!r}, runtime {r!r}"
        assert getattr(pamip, name).__doc__, name


def test_package_doctest():
    failures, tried = doctest.testmod(pamip)
    assert tried > 0 and failures == 0


def test_generate_roughness_from_a_normal_map(tmp_path):
    # A grey roughness texture; a bumpy normal map at twice its size; levels 1 and up widen,
    # level 0 stays; without roughness_from nothing changes.
    write_png(tmp_path / "r.png", np.full((32, 32), 77, np.uint8))
    slopes = noise((64, 64, 2), np.float32) * 1.2 - 0.6
    n = np.concatenate([-slopes, np.ones((64, 64, 1), np.float32)], axis=2)
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    write_png(tmp_path / "n.png", np.round((n + 1) * 127.5).astype(np.uint8))
    write_obj(tmp_path / "m.obj", POS, UV, IX, "r.png")
    kw = dict(methods=["pam-box"], formats=["png"])
    pamip.generate(tmp_path / "m.obj", out=tmp_path / "a", **kw)
    pamip.generate(tmp_path / "m.obj", out=tmp_path / "b", roughness_from=tmp_path / "n.png", **kw)
    from PIL import Image
    lv = lambda d, l: np.asarray(Image.open(tmp_path / d / f"r.pam-box.mip{l}.png"), np.int32)
    assert (lv("a", 0) == lv("b", 0)).all()
    assert (lv("b", 1) >= lv("a", 1)).all() and lv("b", 2).mean() > lv("a", 2).mean() + 10
