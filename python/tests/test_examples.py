"""The examples run: examples/python/trimesh_mips.py on the demo OBJ, and
examples/python/blender_mips.py headless with the `bpy` wheel (PyPI), both compared with the
CLI's levels. Their mesh loaders parse the OBJ in float64 (the CLI's in float32), so a few
samples may differ by one step; a wrong UV or row convention would change most of them."""

import importlib.util
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, read_ktx2, read_png

EXAMPLES = REPO / "examples" / "python"


def close(got, want, what):
    assert got.shape == want.shape, what
    d = np.abs(got.astype(np.int64) - want)
    assert d.max() <= 2 and np.mean(d > 0) < 0.01, f"{what}: {np.mean(d > 0):.2%} differ, max {d.max()}"


def cli_pam_box(cli, demo, tmp_path):
    cli("generate", demo / "demo.obj", "--method", "pam-box", "--format", "png", "--out", tmp_path / "cli")
    return [read_png(tmp_path / "cli" / f"demo_texture.pam-box.mip{l}.png") for l in range(7)]


def test_trimesh_example(cli, demo, tmp_path):
    r = subprocess.run([sys.executable, EXAMPLES / "trimesh_mips.py", demo / "demo.obj", "--method", "pam-box",
                        "--out", tmp_path / "mips", "--ktx2"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    want = cli_pam_box(cli, demo, tmp_path)
    for l, w in enumerate(want):
        close(read_png(tmp_path / "mips" / f"demo.pam-box.mip{l}.png"), w, f"trimesh level {l}")
    vk, k = read_ktx2(tmp_path / "mips" / "demo.pam-box.ktx2")
    assert vk == 43 and len(k) == 7


def test_blender_example_headless(cli, demo, tmp_path):
    if importlib.util.find_spec("bpy") is None:
        if os.environ.get("PAMIP_REQUIRE_BPY"):
            pytest.fail("PAMIP_REQUIRE_BPY is set but bpy is not installed")
        pytest.skip("no bpy (pip install bpy, on Python 3.11): the Blender example is not run")
    import bpy

    spec = importlib.util.spec_from_file_location("blender_mips", EXAMPLES / "blender_mips.py")
    blender_mips = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(blender_mips)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.wm.obj_import(filepath=str(demo / "demo.obj"))
    obj = bpy.context.selected_objects[0]
    # A world matrix that is not the identity: the script must apply it (a uniform scale and
    # a rotation leave pam-box's levels as they were: only areas' ratios matter).
    obj.rotation_euler = (0.3, 0.2, 0.1)
    obj.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"))

    positions, uvs = blender_mips.mesh_arrays(obj, bpy.context.evaluated_depsgraph_get())
    assert positions.shape == (3 * 2224, 3) and uvs.shape == (3 * 2224, 2)
    node = blender_mips.texture_node(obj.active_material)
    tex = blender_mips.image_array(node.image)
    assert tex.dtype == np.uint8 and np.array_equal(tex, read_png(demo / "demo_texture.png"))

    out = blender_mips.main(["--method", "pam-box"])
    assert out == tmp_path / "demo_texture.pam-box.ktx2"
    vk, levels = read_ktx2(out)
    assert vk == 43
    for l, w in enumerate(cli_pam_box(cli, demo, tmp_path)):
        close(levels[l][:, :, :3], w, f"blender level {l}")
