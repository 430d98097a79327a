"""A triangle mesh's signed distance at the nodes of a regular grid, in numpy (issue 26): the
builder for Blenders whose Python has no OpenVDB (4.2), and the sign for every builder.

Sign. OpenVDB's mesh to level set floods the outside from the grid's border, so one hole lets the
flood into the mesh and its inside is lost. Here a node is inside when most of the six axis rays
from it (+x, -x, +y, -y, +z, -z) leave the mesh a non-zero net number of times: the winding number
each ray counts (+1 where it leaves through a face, -1 where it enters). For a closed mesh every ray
agrees (the winding number, whatever the faces' orientation, and 2 where two shells overlap: a
self-intersection is inside). A small hole spoils only the rays that pass through it, a minority
for every node. An open mesh (a sheet, a terrain patch, a single face) encloses no node by this
test: it is traced as a shell (`OPEN_SHELL`, see inside_nodes).

Distance. Exact point-to-triangle distances at the nodes near each triangle (its box and one node
around it), then the closest triangle passed outward a node at a time (each new node takes the
nearest of its six neighbours' triangles, as Batty's SDFGen sweeps do) until the band's half width.
"""
from __future__ import annotations

import numpy as np

from .errors import SDFError

# a column's ray is moved off the nodes by these fractions of a voxel, so that no ray runs exactly
# along an edge or through a vertex of a mesh whose vertices lie on the grid (a box)
_JITTER = (1.23456e-4, 2.71828e-4)
CHUNK = 1 << 20                 # point-triangle pairs per numpy pass


def point_triangle_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distances from points p (N, 3) to triangles (a, b, c) (each (N, 3)), row by row: the closest
    point by the triangle's Voronoi regions (Ericson, Real-Time Collision Detection, 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v = np.where(denom != 0, vb / denom, 0.0)
        w = np.where(denom != 0, vc / denom, 0.0)
        q = a + ab * v[:, None] + ac * w[:, None]                       # inside the face
        # edges
        t_ab = np.where(d1 - d3 != 0, d1 / (d1 - d3), 0.0)
        t_ac = np.where(d2 - d6 != 0, d2 / (d2 - d6), 0.0)
        t_bc = np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0)
    on_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    on_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    on_bc = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
    q = np.where(on_bc[:, None], b + (c - b) * t_bc[:, None], q)
    q = np.where(on_ac[:, None], a + ac * t_ac[:, None], q)
    q = np.where(on_ab[:, None], a + ab * t_ab[:, None], q)
    # vertices last: they take precedence
    q = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, q)
    q = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, q)
    q = np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, q)
    return np.linalg.norm(p - q, axis=1)


def _grid_points(idx: np.ndarray, origin: np.ndarray, voxel: float) -> np.ndarray:
    return origin + idx.astype(np.float64) * voxel


def _nearest_pairs(nodes: np.ndarray, tris: np.ndarray, v: np.ndarray, t: np.ndarray, origin, voxel):
    """Distances of node (flat index into a grid of `shape`) and triangle index pairs, chunked."""
    out = np.empty(len(nodes))
    for s in range(0, len(nodes), CHUNK):
        n, k = nodes[s:s + CHUNK], tris[s:s + CHUNK]
        tv = t[k]
        out[s:s + CHUNK] = point_triangle_distance(_grid_points(n, origin, voxel), v[tv[:, 0]], v[tv[:, 1]],
                                                   v[tv[:, 2]])
    return out


def unsigned_distance(vertices: np.ndarray, triangles: np.ndarray, origin: np.ndarray, voxel: float,
                      shape: tuple, half_width: float) -> np.ndarray:
    """|distance| to the mesh at the grid's nodes up to `half_width` (in voxels) from the surface,
    `half_width * voxel` beyond. Exact at the nodes around each triangle; further out the distance to
    the nearest of the triangles the neighbours pass on, never below the true distance and above it
    by at most a few hundredths of a voxel at about 1 % of the nodes of a coarse grid (tests/core/
    test_meshsdf.py; none at 96 voxels across the rock)."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    shape = tuple(int(s) for s in shape)
    band = float(half_width) * voxel
    dist = np.full(shape, np.inf)
    closest = np.full(shape, -1, dtype=np.int64)
    # the nodes around each triangle: its box and one node more on every side
    tv = v[t]
    lo = np.clip(np.floor((tv.min(axis=1) - origin) / voxel).astype(np.int64) - 1, 0, np.array(shape) - 1)
    hi = np.clip(np.ceil((tv.max(axis=1) - origin) / voxel).astype(np.int64) + 1, 0, np.array(shape) - 1)
    span = hi - lo + 1
    counts = span.prod(axis=1)
    tri = np.repeat(np.arange(len(t)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    sy, sz = np.repeat(span[:, 1], counts), np.repeat(span[:, 2], counts)
    ijk = np.stack([local // (sy * sz), (local // sz) % sy, local % sz], axis=1) + np.repeat(lo, counts, axis=0)
    d = _nearest_pairs(ijk, tri, v, t, origin, voxel)
    _keep_nearest(np.ravel_multi_index(ijk.T, shape), d, tri, dist, closest)
    # outward: the neighbours of a node whose triangle changed are offered it (a node next to the
    # known ones takes the nearest of their triangles, a known one keeps its own when nearer), until
    # no node within the band (and a voxel) changes
    changed = closest >= 0
    for _ in range(64 * int(np.ceil(half_width)) + 64):
        src = changed & (dist <= band + voxel)
        if not src.any():
            break
        changed = _relax(np.argwhere(_dilate(src)), dist, closest, v, t, origin, voxel)
    return np.minimum(dist, band)


def _dilate(mask: np.ndarray) -> np.ndarray:
    """The mask and its six neighbours."""
    out = mask.copy()
    for axis in range(3):
        a, b = [slice(None)] * 3, [slice(None)] * 3
        a[axis], b[axis] = slice(1, None), slice(None, -1)
        out[tuple(a)] |= mask[tuple(b)]
        out[tuple(b)] |= mask[tuple(a)]
    return out


_FACES = np.array([(-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)])


def _relax(nodes: np.ndarray, dist: np.ndarray, closest: np.ndarray, v, t, origin, voxel) -> np.ndarray:
    """Offer each node the closest triangles of its six neighbours (and keep its own when nearer);
    the mask of the nodes whose distance fell."""
    shape = dist.shape
    cand_nodes, cand_tris = [], []
    for step in _FACES:
        nb = nodes + step
        ok = ((nb >= 0) & (nb < np.array(shape))).all(axis=1)
        tri = np.full(len(nodes), -1, dtype=np.int64)
        tri[ok] = closest[tuple(nb[ok].T)]
        keep = tri >= 0
        cand_nodes.append(nodes[keep])
        cand_tris.append(tri[keep])
    cn, ct = np.concatenate(cand_nodes), np.concatenate(cand_tris)
    changed = np.zeros(shape, dtype=bool)
    if not len(cn):
        return changed
    d = _nearest_pairs(cn, ct, v, t, origin, voxel)
    flat = np.ravel_multi_index(cn.T, shape)
    before = dist.flat[flat]
    _keep_nearest(flat, d, ct, dist, closest)
    changed.flat[flat[dist.flat[flat] < before - 1e-12 * voxel]] = True
    return changed


def _keep_nearest(flat: np.ndarray, d: np.ndarray, tri: np.ndarray, dist: np.ndarray, closest: np.ndarray) -> None:
    """Each node (flat index) keeps the nearest of its candidate triangles and its own."""
    order = np.lexsort((d, flat))
    first = order[np.r_[True, flat[order][1:] != flat[order][:-1]]]
    f = flat[first]
    nearer = d[first] < dist.flat[f]
    dist.flat[f[nearer]] = d[first][nearer]
    closest.flat[f[nearer]] = tri[first][nearer]


def _axis_windings(v: np.ndarray, t: np.ndarray, origin: np.ndarray, voxel: float, shape: tuple):
    """For each axis: (axis, the axes' order, winding numbers of the + ray, of the - ray), each an
    int32 array laid out (u, w, axis) (the axes across it first)."""
    for axis in range(3):
        u, w = [a for a in range(3) if a != axis]
        a2, b2, c2 = (v[t[:, i]][:, [u, w]] for i in range(3))
        ax = v[t][:, :, axis]
        area = (b2[:, 0] - a2[:, 0]) * (c2[:, 1] - a2[:, 1]) - (b2[:, 1] - a2[:, 1]) * (c2[:, 0] - a2[:, 0])
        keep = area != 0.0
        a2, b2, c2, ax, area = a2[keep], b2[keep], c2[keep], ax[keep], area[keep]
        # the columns (rays) inside each triangle's projected box
        ou, ow = origin[u] + _JITTER[0] * voxel, origin[w] + _JITTER[1] * voxel
        pmin, pmax = np.minimum(np.minimum(a2, b2), c2), np.maximum(np.maximum(a2, b2), c2)
        j0 = np.clip(np.ceil((pmin[:, 0] - ou) / voxel).astype(np.int64), 0, shape[u])
        j1 = np.clip(np.floor((pmax[:, 0] - ou) / voxel).astype(np.int64), -1, shape[u] - 1)
        k0 = np.clip(np.ceil((pmin[:, 1] - ow) / voxel).astype(np.int64), 0, shape[w])
        k1 = np.clip(np.floor((pmax[:, 1] - ow) / voxel).astype(np.int64), -1, shape[w] - 1)
        nj, nk = np.maximum(j1 - j0 + 1, 0), np.maximum(k1 - k0 + 1, 0)
        counts = nj * nk
        tri = np.repeat(np.arange(len(area)), counts)
        local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        j = j0[tri] + local // nk[tri]
        k = k0[tri] + local % nk[tri]
        q = np.stack([ou + j * voxel, ow + k * voxel], axis=1)
        A, B, C = a2[tri], b2[tri], c2[tri]

        def edge(p0, p1):
            return (p1[:, 0] - p0[:, 0]) * (q[:, 1] - p0[:, 1]) - (p1[:, 1] - p0[:, 1]) * (q[:, 0] - p0[:, 0])
        e0, e1, e2 = edge(B, C), edge(C, A), edge(A, B)
        s = np.sign(area[tri])
        hit = (e0 * s > 0) & (e1 * s > 0) & (e2 * s > 0)
        tri, j, k, e0, e1, e2, s = tri[hit], j[hit], k[hit], e0[hit], e1[hit], e2[hit], s[hit]
        bary = np.stack([e0, e1, e2], axis=1) / area[tri][:, None]
        depth = np.einsum("ij,ij->i", bary, ax[tri])               # where the ray meets the face
        # the face's normal along the axis has the sign of its projected area (with the axes u, w
        # in cyclic order after `axis`; the other order flips it): a ray along +axis leaves there
        cyclic = 1 if (u, w) in ((1, 2), (2, 0), (0, 1)) else -1
        leave = (s * cyclic).astype(np.int32)
        # node m sees the crossing on its + ray when m's coordinate is below the depth
        m = np.clip(np.floor((depth - origin[axis]) / voxel).astype(np.int64), -1, shape[axis] - 1)
        n = shape[axis] + 1
        slot = (j * shape[w] + k) * n + (m + 1)
        deposit = np.zeros(shape[u] * shape[w] * n, dtype=np.int32)
        np.add.at(deposit, slot, leave)
        below = np.cumsum(deposit.reshape(shape[u], shape[w], n), axis=2, dtype=np.int32)
        # the + ray from node i counts the crossings with m >= i (slots m + 1 >= i + 1); the - ray
        # meets those with m < i, along -axis (leaving there is entering)
        plus = below[:, :, -1:] - below[:, :, :-1]
        minus = -below[:, :, :-1]
        yield axis, np.argsort([u, w, axis]), plus, minus


def ray_windings(vertices: np.ndarray, triangles: np.ndarray, origin: np.ndarray, voxel: float,
                 shape: tuple) -> np.ndarray:
    """(6, *shape) int32: at each node the winding number each of the six axis rays counts (+x, -x,
    +y, -y, +z, -z): the faces it leaves the mesh through less the faces it enters through."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    shape = tuple(int(s) for s in shape)
    out = np.zeros((6, *shape), dtype=np.int32)
    for axis, order, plus, minus in _axis_windings(v, t, origin, voxel, shape):
        out[2 * axis], out[2 * axis + 1] = plus.transpose(order), minus.transpose(order)
    return out


def inside_nodes(vertices, triangles, origin, voxel, shape) -> np.ndarray:
    """Whether each node is inside the mesh: at least four of its six axis rays count a non-zero
    winding number (a tie, three, counts as inside only where the rays along some axis agree both
    ways)."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    shape = tuple(int(s) for s in shape)
    votes = np.zeros(shape, dtype=np.int8)
    both = np.zeros(shape, dtype=bool)
    for _axis, order, plus, minus in _axis_windings(v, t, origin, voxel, shape):
        p, m = (plus != 0), (minus != 0)
        votes += (p.view(np.int8) + m.view(np.int8)).transpose(order)
        both |= (p & m).transpose(order)
    return (votes >= 4) | ((votes == 3) & both)


def mesh_distance(vertices: np.ndarray, triangles: np.ndarray, resolution: int, half_width: float,
                  where: str = "mesh", magnitude=None):
    """(values, origin, voxel, band, enclosed): the mesh's signed distance at the nodes of a grid
    `resolution` voxels along its longest side with `half_width` voxels and one more of margin
    around it, clamped to the band. `magnitude(origin, voxel, shape, half_width)` may give the
    unsigned distances (OpenVDB's, faster); the numpy builder's otherwise. `enclosed` is False for
    a mesh that encloses no node (open): its values are then the unsigned distance."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if not len(v) or not len(t):
        raise SDFError(f"{where}: the mesh has no faces")
    if not np.isfinite(v).all():
        raise SDFError(f"{where}: the mesh has vertices that are not finite numbers")
    if t.min() < 0 or t.max() >= len(v):
        raise SDFError(f"{where}: a face names vertex {int(t.max())}, but the mesh has {len(v)} vertices")
    ext = float(np.max(v.max(axis=0) - v.min(axis=0)))
    if not ext > 0.0:
        raise SDFError(f"{where}: the mesh is a single point")
    voxel = ext / max(int(resolution), 2)
    pad = int(np.ceil(half_width)) + 1
    origin = v.min(axis=0) - pad * voxel
    shape = tuple(int(s) for s in np.ceil((v.max(axis=0) - v.min(axis=0)) / voxel).astype(np.int64) + 2 * pad + 1)
    band = float(half_width) * voxel
    if magnitude is None:
        mag = unsigned_distance(v, t, origin, voxel, shape, half_width)
    else:
        mag = np.minimum(np.abs(magnitude(origin, voxel, shape, half_width)), band)
    inside = inside_nodes(v, t, origin, voxel, shape)
    return np.where(inside, -mag, mag), origin, voxel, band, bool(inside.any())
