"""Blender script: the active object's mesh and image texture -> pamip chain -> KTX2 beside
the .blend file.

    blender scene.blend --background --python examples/python/blender_mips.py -- [--method NAME]
        [--codec none|bc7|uastc]

(or run it from Blender's text editor). pamip must be installed in Blender's Python:
`<blender python> -m pip install ./python` from the repository, where `<blender python>` is
what `blender --background --python-expr "import sys; print(sys.executable)"` prints; with the
`bpy` wheel from PyPI, any Python 3.11 that has it.

Blender's conventions, converted here: the mesh is evaluated (modifiers applied) and placed
by the object's world matrix; faces are split into loop triangles and every UV belongs to a
loop (a corner), so the arrays are per corner (3T, 3) and (3T, 2) without indices; UVs have
v = 0 at the bottom (`v_up=True`); `image.pixels` is float RGBA with the bottom row first,
so it is flipped, and byte images are turned back into the uint8 values they store. The
image is the one that feeds the Base Color of the active material's Principled BSDF (else
the first Image Texture node); its extension (Repeat, Extend, Mirror) is the edge mode.
"""

import sys
from pathlib import Path

import numpy as np

import pamip

EDGES = {"REPEAT": "repeat", "EXTEND": "clamp", "MIRROR": "mirror", "CLIP": "clamp"}
BYTE_CHANNELS = {8: 1, 24: 3, 32: 4}
FLOAT_CHANNELS = {16: 1, 32: 1, 48: 3, 64: 4, 96: 3, 128: 4}


def mesh_arrays(obj, depsgraph):
    """Per-corner world-space positions (3T, 3) and UVs (3T, 2) of `obj`, v = 0 at the bottom."""
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        if mesh.uv_layers.active is None:
            raise ValueError(f"{obj.name}: the mesh has no UV map")
        mesh.calc_loop_triangles()
        n = len(mesh.loop_triangles)
        loops = np.empty(3 * n, np.int64)
        mesh.loop_triangles.foreach_get("loops", loops)
        verts = np.empty(3 * n, np.int64)
        mesh.loop_triangles.foreach_get("vertices", verts)
        co = np.empty(3 * len(mesh.vertices), np.float64)
        mesh.vertices.foreach_get("co", co)
        uv = np.empty(2 * len(mesh.loops), np.float64)
        mesh.uv_layers.active.data.foreach_get("uv", uv)
        m = np.array(obj.matrix_world, np.float64)
        co = co.reshape(-1, 3) @ m[:3, :3].T + m[:3, 3]
        return co[verts], uv.reshape(-1, 2)[loops]
    finally:
        evaluated.to_mesh_clear()


def image_array(image):
    """`image` as pamip takes a texture: top row first; uint8 for byte images (the stored
    values), float32 for float ones; with the file's channels."""
    w, h = image.size
    px = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, 4)[::-1]  # Blender: bottom row first
    # Blender holds every image as RGBA; the file's channels are in its bit depth (16-bit
    # files are loaded as float).
    per_depth = FLOAT_CHANNELS if image.is_float else BYTE_CHANNELS
    channels = per_depth.get(image.depth, 4)
    if image.alpha_mode == "NONE" and channels == 4:
        channels = 3
    px = px[:, :, :channels] if channels > 1 else px[:, :, 0]
    if image.is_float:
        return np.ascontiguousarray(px)
    return np.round(px * 255).astype(np.uint8)


def texture_node(material):
    """The Image Texture node feeding the Principled BSDF's Base Color, else the first one."""
    if material is None or material.node_tree is None:
        return None
    nodes = material.node_tree.nodes
    for n in nodes:
        if n.type == "BSDF_PRINCIPLED":
            for link in n.inputs["Base Color"].links:
                if link.from_node.type == "TEX_IMAGE" and link.from_node.image:
                    return link.from_node
    return next((n for n in nodes if n.type == "TEX_IMAGE" and n.image), None)


def make_chain(obj, depsgraph, method=None):
    """The chain of the active object's texture: (levels, image, edge mode)."""
    node = texture_node(obj.active_material)
    if node is None:
        raise ValueError(f"{obj.name}: its active material has no image texture")
    positions, uvs = mesh_arrays(obj, depsgraph)
    edge = EDGES.get(node.extension, "repeat")
    color = "linear" if node.image.colorspace_settings.name == "Non-Color" else None
    levels = pamip.mip_chain(positions, uvs, image_array(node.image), method=method, edge=edge,
                             color=color, v_up=True)
    return levels, node.image, edge


def main(argv=()):
    import argparse

    import bpy

    ap = argparse.ArgumentParser(prog="blender_mips.py")
    ap.add_argument("--method", default=None)
    ap.add_argument("--codec", default=None, choices=["none", "bc7", "uastc"])
    a = ap.parse_args(list(argv))
    obj = bpy.context.active_object
    if obj is None or obj.type != "MESH":
        raise SystemExit("blender_mips.py: make a mesh object active")
    levels, image, edge = make_chain(obj, bpy.context.evaluated_depsgraph_get(), a.method)
    blend = bpy.data.filepath
    folder = Path(blend).parent if blend else Path.cwd()
    out = folder / f"{Path(image.name).stem}.{a.method or pamip.DEFAULT_METHOD}.ktx2"
    fmt = pamip.write_ktx2(levels, out, codec=a.codec)
    print(f"{obj.name}: {len(levels)} levels ({edge}) -> {out} ({fmt})")
    return out


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
