#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets to fuzz/seeds/<target>/ (run from anywhere).

Small valid inputs that reach the interesting paths: OBJ with quads, polygons, negative and
missing indices, w coordinates and MTL references; glTF with data URIs, strips and fans,
normalised UVs, sparse accessors, node hierarchies, samplers, embedded PNG images, and a GLB;
measurement cases in the byte format of fuzz/harness.rs (`decode_measure`).
"""
import base64
import json
import os
import struct
import zlib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seeds")


def put(target, name, data):
    d = os.path.join(ROOT, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def png(w, h, channels=3):
    color = {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    raw = b"".join(
        b"\0" + bytes((x * 37 + y * 11 + c * 5) % 256 for x in range(w) for c in range(channels))
        for y in range(h)
    )

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, color, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


# ---------------------------------------------------------------------------------------------
# OBJ

put("obj", "triangle.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
put(
    "obj",
    "polygons.obj",
    "mtllib m.mtl\no a\nv 0 0 0\nv 1 0 0 1\nv 1 1 0 0.5 0.5 0.5\nv 0 1 0\nv 0.5 1.5 0\n"
    "vt 0 0\nvt 1 0\nvt 1 1 0\nvt 0 1\nvt 0.5 1.5\nvn 0 0 1\ng b\nusemtl x\n"
    "f 1/1/1 2/2/1 3/3/1 4/4/1\nf 1/1 2/2 3/3 5/5 4/4\nf -1/-1 -2/-2 -3/-3\ns 1\nl 1 2\np 3\n",
)
put(
    "obj",
    "continuation_crlf.obj",
    "# comment\r\nv 0 0 0\r\nv 2 0 0\r\nv 0 2 \\\r\n 0\r\nvt -0.5 -0.5\r\nvt 1.5 -0.5\r\nvt -0.5 1.5\r\n"
    "f 1/1 2/2 \\\r\n3/3\r\n",
)
put("obj", "no_vt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1//1 2//1 3//1\n")
put("obj", "out_of_range.obj", "v 0 0 0\nvt 0 0\nf 1/1 2/1 9/1\nf 0/1 1/1 1/1\nf -5/1 1/1 1/1\n")
put("obj", "two_vertex_face.obj", "v 0 0 0\nv 1 0 0\nvt 0 0\nvt 1 1\nf 1/1 2/2\n")
put("obj", "nan.obj", "v nan 0 0\nv inf 0 0\nv 0 1e400 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
put(
    "obj",
    "overlap_mirror.obj",
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0.1 0.1\nvt 0.9 0.1\nvt 0.9 0.9\nvt 0.1 0.9\n"
    "f 1/1 2/2 3/3\nf 1/2 2/1 3/4\nf 1/1 3/3 4/4\nf 4/1 3/2 2/3\n",
)

# ---------------------------------------------------------------------------------------------
# glTF


class Bin:
    def __init__(self):
        self.data = b""
        self.views = []
        self.accessors = []

    def view(self, b):
        while len(self.data) % 4:
            self.data += b"\0"
        self.views.append({"buffer": 0, "byteOffset": len(self.data), "byteLength": len(b)})
        self.data += b
        return len(self.views) - 1

    def accessor(self, b, ctype, count, kind, **extra):
        a = {"bufferView": self.view(b), "componentType": ctype, "count": count, "type": kind}
        a.update(extra)
        self.accessors.append(a)
        return len(self.accessors) - 1

    def vec3(self, v):
        return self.accessor(b"".join(struct.pack("<3f", *p) for p in v), 5126, len(v), "VEC3")

    def vec2(self, v):
        return self.accessor(b"".join(struct.pack("<2f", *p) for p in v), 5126, len(v), "VEC2")


def doc_with(bin_, meshes, nodes, extra=None, glb=False):
    d = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(bin_.data)}],
        "bufferViews": bin_.views,
        "accessors": bin_.accessors,
        "meshes": meshes,
        "nodes": nodes,
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }
    if not glb:
        d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bin_.data).decode()
    d.update(extra or {})
    return d


def glb_bytes(d, data):
    j = json.dumps(d).encode()
    j += b" " * (-len(j) % 4)
    data += b"\0" * (-len(data) % 4)
    body = struct.pack("<I4s", len(j), b"JSON") + j + struct.pack("<I4s", len(data), b"BIN\0") + data
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


quad_pos = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
quad_uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
tex_png = "data:image/png;base64," + base64.b64encode(png(4, 3)).decode()
material = {
    "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
    "textures": [{"source": 0, "sampler": 0}],
    "samplers": [{"wrapS": 33071, "wrapT": 33648}],
    "images": [{"uri": tex_png}],
}

b = Bin()
pos, uv = b.vec3(quad_pos), b.vec2(quad_uv)
idx = b.accessor(struct.pack("<6H", 0, 1, 2, 0, 2, 3), 5123, 6, "SCALAR")
prim = {"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx, "material": 0}
put("gltf", "quad.gltf", json.dumps(doc_with(b, [{"primitives": [prim]}], [{"mesh": 0}], material)))

b = Bin()
pos, uv = b.vec3(quad_pos), b.vec2([(-0.5, -0.5), (1.5, -0.5), (1.5, 1.5), (-0.5, 1.5)])
uv16 = b.accessor(struct.pack("<8H", 0, 0, 65535, 0, 65535, 65535, 0, 65535), 5123, 4, "VEC2", normalized=True)
uv8 = b.accessor(struct.pack("<8B", 0, 0, 255, 0, 255, 255, 0, 255), 5121, 4, "VEC2", normalized=True)
strip = {"attributes": {"POSITION": pos, "TEXCOORD_0": uv16, "TEXCOORD_1": uv}, "mode": 5, "material": 0}
fan = {"attributes": {"POSITION": pos, "TEXCOORD_0": uv8}, "mode": 6}
mat = dict(material)
mat["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}}]
mat["samplers"] = [{"wrapS": 10497, "wrapT": 33071}]
nodes = [
    {"children": [1, 2], "translation": [10, 0, 0], "scale": [2, 3, 1]},
    {"mesh": 0, "rotation": [0, 0, 0.7071068, 0.7071068]},
    {"mesh": 1, "matrix": [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 5, 5, 5, 1]},
]
put(
    "gltf",
    "strip_fan_nodes.gltf",
    json.dumps(doc_with(b, [{"primitives": [strip]}, {"primitives": [fan]}], nodes, mat)),
)

b = Bin()
pos, uv = b.vec3(quad_pos[:3]), b.vec2(quad_uv[:3])
sp_idx = b.view(struct.pack("<H", 2))
sp_val = b.view(struct.pack("<2f", 0.25, 0.75))
b.accessors[uv]["sparse"] = {
    "count": 1,
    "indices": {"bufferView": sp_idx, "componentType": 5123},
    "values": {"bufferView": sp_val},
}
prim = {"attributes": {"POSITION": pos, "TEXCOORD_0": uv}}
put("gltf", "sparse.gltf", json.dumps(doc_with(b, [{"primitives": [prim]}], [{"mesh": 0}])))

b = Bin()
pos, uv = b.vec3(quad_pos), b.vec2(quad_uv)
idx = b.accessor(struct.pack("<6I", 0, 1, 2, 2, 3, 0), 5125, 6, "SCALAR")
img_view = b.view(png(2, 2, 4))
prim = {"attributes": {"POSITION": pos, "TEXCOORD_0": uv}, "indices": idx, "material": 0}
mat = {
    "materials": [{"emissiveTexture": {"index": 0}}],
    "textures": [{"source": 0}],
    "images": [{"bufferView": img_view, "mimeType": "image/png"}],
}
d = doc_with(b, [{"primitives": [prim]}], [{"mesh": 0}], mat, glb=True)
put("gltf", "binary.glb", glb_bytes(d, b.data))

b = Bin()
pos, uv = b.vec3(quad_pos[:3]), b.vec2(quad_uv[:3])
prim = {"attributes": {"POSITION": pos, "TEXCOORD_0": uv}}
cyclic = [{"children": [1]}, {"children": [0], "mesh": 0}]
put("gltf", "cyclic.gltf", json.dumps(doc_with(b, [{"primitives": [prim]}], cyclic)))

# ---------------------------------------------------------------------------------------------
# measure: header (w, h, edges/channels, method mask) then 15 coordinates per triangle


def grid(x):
    """A coordinate on the small-value grid: tag = 64 + 16 x (x a multiple of 1/16 in [-4, 4))."""
    t = int(round(64 + 16 * x))
    assert 0 <= t < 128
    return bytes([t])


def raw(x):
    return b"\xff" + struct.pack("<f", x)


def tri(pos, uv, enc=grid):
    out = b""
    for p, t in zip(pos, uv):
        out += b"".join(enc(c) for c in p) + b"".join(enc(c) for c in t)
    return out


def header(w, h, eu, ev, ch, mask):
    return bytes([w - 1, h - 1, eu + 3 * ev + 9 * (ch - 1)]) + struct.pack("<H", mask)


square = tri([(0, 0, 0), (1, 0, 0), (1, 1, 0)], [(0, 0), (1, 0), (1, 1)]) + tri(
    [(0, 0, 0), (1, 1, 0), (0, 1, 0)], [(0, 0), (1, 1), (0, 1)]
)
ALL = 0x3FF
put("measure", "square_repeat", header(8, 8, 0, 0, 3, ALL) + square)
put("measure", "square_clamp_mirror_odd", header(7, 5, 1, 2, 4, ALL) + square)
# name: the header's size, edge modes and channels (every method), then the triangles
# (positions, UVs, and raw floats where the grid cannot hold them).
ONE = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
MEASURE = {
    "border_crossing": (
        (6, 4, 0, 1, 1),
        [([(0, 0, 0), (2, 0, 0), (0, 2, 0)], [(-0.5, -0.25), (1.5, -0.25), (-0.5, 1.75)])],
    ),
    "overlap_mirrored": (
        (8, 8, 2, 2, 3),
        [
            (ONE, [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75)]),
            (ONE, [(0.75, 0.25), (0.25, 0.25), (0.25, 0.75)]),
            ([(0, 0, 1), (3, 0, 1), (0, 3, 1)], [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75)]),
        ],
    ),
    "degenerate": (
        (4, 4, 0, 0, 2),
        [
            ([(0, 0, 0), (1, 0, 0), (2, 0, 0)], [(0, 0), (1, 0), (0, 1)]),
            (ONE, [(0, 0), (0.5, 0.5), (1, 1)]),
        ],
    ),
    "one_texel_sliver": (
        (16, 16, 1, 1, 1),
        [
            (ONE, [(0.5, 0.5), (0.5 + 1e-6, 0.5), (0.5, 0.5 + 1e-6)], raw),
            ([(0, 0, 0), (1e3, 0, 0), (0, 1e-3, 0)], [(0.1, 0.1), (0.9, 0.9), (0.1, 0.1 + 1e-5)], raw),
        ],
    ),
    "far_and_huge": (
        (3, 2, 0, 2, 4),
        [
            ([(0, 0, 0), (1e20, 0, 0), (0, 1e20, 0)], [(1000.25, -1000.5), (1000.75, -1000.5), (1000.25, -1000.0)], raw),
            (ONE, [(-3, -3), (3, -3), (-3, 3)]),
        ],
    ),
}
for name, (size, tris) in MEASURE.items():
    put("measure", name, header(*size, ALL) + b"".join(tri(*t) for t in tris))
