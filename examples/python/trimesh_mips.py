"""Parameterization-aware mip levels of a textured mesh loaded with trimesh.

    python examples/python/trimesh_mips.py MESH [--texture IMAGE] [--method NAME] [--out DIR]
        [--ktx2]

MESH is an OBJ (its MTL's map_Kd is the texture) or a glTF/GLB (the base-colour texture of
the first textured primitive; node transforms applied). Writes `<stem>.<method>.mip<l>.png`
for every level into DIR (default `mips/`), and with --ktx2 the whole chain as one KTX2 file.

trimesh stores UVs with v = 0 at the bottom row whatever the file format, so the chain is made
with `v_up=True`; texture rows are top row first, as PIL and numpy read images.
"""

import argparse
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

import pamip


def textured_meshes(path):
    """The meshes of the file that have UVs and a texture image, transforms applied."""
    loaded = trimesh.load(path, process=False, maintain_order=True)
    meshes = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    return [m for m in meshes if getattr(m.visual, "uv", None) is not None and mesh_image(m) is not None]


def mesh_image(mesh):
    """The texture image (PIL) of an OBJ material or a glTF PBR material's base colour."""
    material = getattr(mesh.visual, "material", None)
    return getattr(material, "image", None) or getattr(material, "baseColorTexture", None)


def arrays(meshes):
    """Positions (V, 3), UVs (V, 2) and triangle indices (T, 3) of the meshes that share the
    first one's texture, as one mesh."""
    image = mesh_image(meshes[0])
    positions, uvs, faces, base = [], [], [], 0
    for m in meshes:
        if mesh_image(m) is not image:
            continue
        positions.append(np.asarray(m.vertices, np.float64))
        uvs.append(np.asarray(m.visual.uv, np.float64))
        faces.append(np.asarray(m.faces, np.int64) + base)
        base += len(m.vertices)
    return np.concatenate(positions), np.concatenate(uvs), np.concatenate(faces), image


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mesh", type=Path)
    ap.add_argument("--texture", type=Path, help="overrides the texture the mesh names")
    ap.add_argument("--method", default=None, help=f"one of pamip.methods() (default {pamip.DEFAULT_METHOD})")
    ap.add_argument("--edge", default="repeat", choices=["repeat", "clamp", "mirror"])
    ap.add_argument("--out", type=Path, default=Path("mips"))
    ap.add_argument("--ktx2", action="store_true", help="also write the chain as one KTX2 file")
    a = ap.parse_args(argv)

    meshes = textured_meshes(a.mesh)
    if not meshes:
        ap.error(f"{a.mesh}: no mesh with UVs and a texture image")
    positions, uvs, faces, image = arrays(meshes)
    if a.texture:
        image = Image.open(a.texture)
    texture = np.asarray(image)  # uint8 (H, W) or (H, W, C), top row first
    method = a.method or pamip.DEFAULT_METHOD
    levels = pamip.mip_chain(positions, uvs, texture, indices=faces, method=method, edge=a.edge,
                             v_up=True)

    a.out.mkdir(parents=True, exist_ok=True)
    stem = a.texture.stem if a.texture else a.mesh.stem
    for l, level in enumerate(levels):
        Image.fromarray(level[:, :, 0] if level.ndim == 3 and level.shape[2] == 1 else level).save(
            a.out / f"{stem}.{method}.mip{l}.png")
    print(f"{a.mesh}: {len(faces)} triangles, texture {texture.shape[1]}x{texture.shape[0]}, "
          f"{len(levels)} levels of {method} in {a.out}")
    if a.ktx2:
        fmt = pamip.write_ktx2(levels, a.out / f"{stem}.{method}.ktx2")
        print(f"  {a.out / f'{stem}.{method}.ktx2'} ({fmt})")


if __name__ == "__main__":
    main()
