"""Mesh files, in and out (as imagefile.py is for images): the bakes' coloured PLY and OBJ
(Blender's axes and colour conventions), a plain triangle PLY (a mesh node's geometry held in
memory, saved beside its preset), and the PLY and OBJ readers mesh nodes load. No bpy.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import SDFError
from .fileio import atomic_write_bytes
from .meshing import BakeError, Mesh

MESH_FORMATS = (".ply", ".obj")


# ---- the bakes' meshes, out ------------------------------------------------------------------

def _srgb(colors: np.ndarray) -> np.ndarray:
    """Linear rgb -> sRGB-encoded 0..1."""
    c = np.clip(np.asarray(colors, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def _colour_bytes(colors: np.ndarray) -> np.ndarray:
    """Linear rgb -> sRGB-encoded 8-bit, as viewers show vertex colours."""
    return np.round(_srgb(colors) * 255).astype(np.uint8)


def ply_bytes(mesh: Mesh) -> bytes:
    """Binary PLY, Blender's axes (Z up, as its PLY importer reads by default), vertex colours as
    sRGB-encoded 8-bit (what the PLY importer's default, "sRGB", and viewers expect)."""
    v = np.asarray(mesh.vertices, np.float32)
    header = ("ply\nformat binary_little_endian 1.0\ncomment Fast SDF Preview bake: Z up, "
              "vertex colours sRGB-encoded 8-bit\n"
              f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              f"element face {len(mesh.faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    vt = np.dtype([("p", "<f4", 3), ("c", "u1", 3)])
    va = np.empty(len(v), vt)
    va["p"], va["c"] = v, _colour_bytes(mesh.colors)
    ft = np.dtype([("n", "u1"), ("i", "<i4", 3)])
    fa = np.empty(len(mesh.faces), ft)
    fa["n"], fa["i"] = 3, mesh.faces
    return header.encode("ascii") + va.tobytes() + fa.tobytes()


def obj_axes(vertices: np.ndarray) -> np.ndarray:
    """Blender's Z-up coordinates to OBJ's Y-up, -Z-forward convention (what Blender's OBJ importer
    and most tools read by default): (x, y, z) -> (x, z, -y)."""
    v = np.asarray(vertices, np.float64)
    return np.stack([v[:, 0], v[:, 2], -v[:, 1]], axis=1)


def obj_text(mesh: Mesh) -> str:
    """OBJ, Y up (see obj_axes), with the common `v x y z r g b` extension; the colours sRGB-encoded
    0..1, as Blender's OBJ importer and exporter read and write them."""
    lines = ["# Fast SDF Preview bake: Y up, -Z forward; v x y z r g b with sRGB-encoded colours (0..1)"]
    srgb = _srgb(mesh.colors)
    vc = np.concatenate([obj_axes(mesh.vertices), srgb], axis=1)
    lines += [f"v {a:.7g} {b:.7g} {c:.7g} {r:.5g} {g:.5g} {bl:.5g}" for a, b, c, r, g, bl in vc.tolist()]
    lines += [f"f {a} {b} {c}" for a, b, c in (mesh.faces + 1).tolist()]
    return "\n".join(lines) + "\n"


def write_mesh(path, mesh: Mesh) -> Path:
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".ply":
        return atomic_write_bytes(path, ply_bytes(mesh))
    if ext == ".obj":
        return atomic_write_bytes(path, obj_text(mesh).encode("ascii"))
    raise BakeError(f"{path}: unsupported mesh format '{path.suffix}'; use .ply or .obj")


def read_ply(path) -> Mesh:
    """Read back what ply_bytes writes, colours and all (the bake tests)."""
    raw = Path(path).read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    head = raw[:end].decode("ascii").split("\n")
    nv = int(next(l for l in head if l.startswith("element vertex")).split()[-1])
    nf = int(next(l for l in head if l.startswith("element face")).split()[-1])
    vt = np.dtype([("p", "<f4", 3), ("c", "u1", 3)])
    ft = np.dtype([("n", "u1"), ("i", "<i4", 3)])
    va = np.frombuffer(raw, vt, nv, end)
    fa = np.frombuffer(raw, ft, nf, end + nv * vt.itemsize)
    assert (fa["n"] == 3).all()
    return Mesh(va["p"].astype(np.float64), fa["i"].astype(np.int64), va["c"].astype(np.float64) / 255.0)


# ---- a plain triangle mesh, out ----------------------------------------------------------------

def write_mesh_ply(path, vertices: np.ndarray, triangles: np.ndarray) -> Path:
    """A triangle mesh as a binary PLY (what a mesh node held in memory is saved as beside a preset),
    written whole or not at all."""
    v = np.asarray(vertices, dtype="<f4").reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(v)}\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {len(t)}\nproperty list uchar int vertex_indices\nend_header\n")
    faces = np.zeros(len(t), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"], faces["i"] = 3, t
    return atomic_write_bytes(Path(path), head.encode() + v.tobytes() + faces.tobytes())


# ---- meshes in: a mesh node's file -------------------------------------------------------------

def read_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) and triangles (M, 3) of an OBJ or a PLY (ASCII or binary little-endian, as the
    add-on and most tools write them); polygons are fanned into triangles."""
    path = Path(path)
    ext = path.suffix.lower()
    try:
        if ext == ".obj":
            return _read_obj(path)
        if ext == ".ply":
            return _read_ply(path)
    except (ValueError, IndexError, UnicodeDecodeError) as e:
        raise SDFError(f"{path}: not a readable {ext[1:].upper()} mesh ({e})") from None
    raise SDFError(f"{path}: a mesh node reads .ply or .obj, not '{path.suffix}'")


def _fan(polys) -> np.ndarray:
    tris = [(p[0], p[i], p[i + 1]) for p in polys for i in range(1, len(p) - 1)]
    return np.array(tris, dtype=np.int64).reshape(-1, 3)


def _read_obj(path: Path):
    verts, polys = [], []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            idx = [int(t.split("/")[0]) for t in parts[1:]]
            polys.append([i - 1 if i > 0 else len(verts) + i for i in idx])
    return np.array(verts, dtype=np.float64).reshape(-1, 3), _fan(polys)


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _read_ply(path: Path):
    data = path.read_bytes()
    end = data.index(b"end_header") + len(b"end_header")
    end = data.index(b"\n", end) + 1
    header = data[:end].decode("ascii").splitlines()
    fmt = next(line.split()[1] for line in header if line.startswith("format"))
    elements, cur = [], None
    for line in header:
        w = line.split()
        if w and w[0] == "element":
            cur = (w[1], int(w[2]), [])
            elements.append(cur)
        elif w and w[0] == "property" and cur is not None:
            cur[2].append(w[1:])
    verts, polys = None, []
    if fmt == "ascii":
        lines = iter(data[end:].decode("ascii").split("\n"))
        for name, count, props in elements:
            rows = [next(lines).split() for _ in range(count)]
            if name == "vertex":
                names = [p[-1] for p in props]
                ix = [names.index(c) for c in ("x", "y", "z")]
                verts = np.array([[float(r[i]) for i in ix] for r in rows], dtype=np.float64)
            elif name == "face":
                polys = [[int(v) for v in r[1:1 + int(r[0])]] for r in rows]
        return verts.reshape(-1, 3), _fan(polys)
    if fmt != "binary_little_endian":
        raise ValueError(f"PLY format {fmt} (only ascii and binary_little_endian are read)")
    off = end
    for name, count, props in elements:
        if name == "face" or any(p[0] == "list" for p in props):
            (_l, ctype, itype, _n), = [p for p in props if p[0] == "list"]
            ct, it = np.dtype("<" + _PLY_TYPES[ctype]), np.dtype("<" + _PLY_TYPES[itype])
            for _ in range(count):
                n = int(np.frombuffer(data, ct, 1, off)[0])
                off += ct.itemsize
                polys.append(np.frombuffer(data, it, n, off).astype(np.int64).tolist())
                off += n * it.itemsize
            continue
        dt = np.dtype([(p[-1], "<" + _PLY_TYPES[p[0]]) for p in props])
        arr = np.frombuffer(data, dt, count, off)
        off += count * dt.itemsize
        if name == "vertex":
            verts = np.stack([arr["x"], arr["y"], arr["z"]], axis=1).astype(np.float64)
    return verts.reshape(-1, 3), _fan(polys)
