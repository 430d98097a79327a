"""Instanced programs without a GPU: shapes and the canonical fold order, shape sets that cover a
scene (deleting, hiding, reordering, changing a kind to one its context has: no new program), the
layout of blocks, ranges and member list, the tiles' projection of bounds, the node counter."""
import dataclasses

import numpy as np
import pytest

from addon.core import catalog, instanced, lists, shapes
from addon.core.camera import pixel_rays
from addon.core.flatten import flatten
from addon.core.incremental import NodeCounter
from addon.core.scene import Camera, Scene, make_node


def _scene(*objects, **kw):
    return Scene(objects=tuple(objects), **kw)


def _row(n, kinds=("sphere", "box", "torus"), y=0.0, prefix="p"):
    return [make_node(f"{prefix}{i}", kinds[i % len(kinds)], location=(i * 1.2, y, 0.5)) for i in range(n)]


def test_every_kind_lays_its_block_out_as_its_shape_code_reads_it():
    for kind in catalog.kinds():
        kids = [make_node("a", "sphere")] if kind.category != "primitive" else []
        if kind.category != "primitive" and kind.operands == catalog.CUTTERS:
            kids.append(make_node("b", "box", location=(0.3, 0, 0)))
        flat = flatten(_scene(make_node("n", kind.name, children=kids)), instanced=True)
        fn = flat.nodes[0]
        off = instanced.offsets(kind)
        assert fn.texel_count == off.ranges, kind.name
        assert fn.frame_texels == off.frame and fn.param_offset == off.params, kind.name
        assert fn.bound_texel - fn.base == off.bound, kind.name


def test_plain_unions_inside_a_min_context_are_flattened_and_folds_keep_their_operands():
    inner = make_node("u", "union", children=_row(3))
    smooth = make_node("s", "smooth_union", {"k": 0.2}, children=[make_node("v", "union", children=_row(2, y=3.0))])
    flat = flatten(_scene(inner, smooth), instanced=True)
    root = shapes.root_context(flat)
    assert [m.node.name for m in root.members] == ["p0", "p1", "p2", "s"]
    ctx = shapes.context(next(fn for fn in flat.nodes if fn.node.name == "s"))
    assert ctx.fold == shapes.FOLD and [m.node.name for m in ctx.members] == ["v"]     # a member of its own


def test_signatures_are_the_kind_and_the_set_of_member_shapes():
    a = make_node("a", "smooth_union", {"k": 0.1}, children=_row(4, ("box", "sphere")))
    b = make_node("b", "smooth_union", {"k": 0.3}, children=_row(7, ("sphere", "sphere", "box"), y=2.0, prefix="q"))
    flat = flatten(_scene(a, b), instanced=True)
    sa, sb = (shapes.signature(fn) for fn in flat.nodes if fn.node.name in ("a", "b"))
    assert sa == sb == "smooth_union(box,sphere)"
    cut = flatten(_scene(make_node("c", "subtraction", children=_row(3, ("box", "sphere", "sphere")))),
                  instanced=True)
    assert shapes.signature(cut.nodes[0]) == "subtraction(box|sphere)"


def test_the_canonical_order_is_by_shape_then_as_listed():
    kids = [make_node("s1", "sphere"), make_node("b1", "box"), make_node("s2", "sphere"), make_node("b2", "box")]
    flat = flatten(_scene(make_node("m", "smooth_union", {"k": 0.2}, children=kids)), instanced=True)
    first, ordered = shapes.fold_operands(flat.nodes[0])
    assert first is None and [m.node.name for m in ordered] == ["b1", "b2", "s1", "s2"]
    cut = flatten(_scene(make_node("c", "subtraction", children=kids)), instanced=True)
    first, ordered = shapes.fold_operands(cut.nodes[0])
    assert first.node.name == "s1" and [m.node.name for m in ordered] == ["b1", "b2", "s2"]


def _assign(scene, compiled=None):
    return instanced.assign(flatten(scene, instanced=True), compiled)


def test_a_covered_scene_keeps_the_compiled_shape_set():
    base = _scene(make_node("floor", "plane"), make_node("g", "union", children=_row(30)),
                  make_node("blob", "smooth_union", {"k": 0.3}, children=_row(4, ("box", "sphere"), y=4.0, prefix="q")))
    first = _assign(base)
    assert first.grew
    compiled = first.shapes
    variants = {
        "deleting one": _scene(*base.objects[:1], make_node("g", "union", children=_row(29)), base.objects[2]),
        "deleting every torus": _scene(*base.objects[:1], make_node("g", "union", children=_row(30, ("sphere", "box"))),
                                       base.objects[2]),
        "hiding the blob's boxes": _scene(*base.objects[:2], make_node("blob", "smooth_union", {"k": 0.3},
                                                                        children=_row(4, ("sphere",), y=4.0, prefix="q"))),
        "reordering": _scene(base.objects[2], base.objects[1], base.objects[0]),
        "a sphere turned into a box": _scene(*base.objects[:1], make_node("g", "union", children=[
            make_node(n.name, "box" if i == 0 else n.kind, location=n.transform.location)
            for i, n in enumerate(_row(30))]), base.objects[2]),
        "adding ten": _scene(*base.objects[:1], make_node("g", "union", children=_row(40)), base.objects[2]),
    }
    for what, scene in variants.items():
        asg = _assign(scene, compiled)
        assert not asg.grew and asg.shapes is compiled, what
    grown = _assign(_scene(*base.objects, make_node("new", "capsule")), compiled)
    assert grown.grew and "capsule" in grown.shapes.root and set(compiled.root) <= set(grown.shapes.root)


def test_a_smooth_fold_is_evaluated_in_its_exact_shapes():
    """Covering inside a smooth fold would make the canonical order depend on what was compiled before."""
    member = lambda kinds, name: make_node(name, "smooth_union", {"k": 0.1}, children=_row(2, kinds, prefix=name))  # noqa: E731
    outer = lambda inner: _scene(make_node("o", "smooth_union", {"k": 0.2}, children=[inner]))  # noqa: E731
    compiled = _assign(outer(member(("box", "sphere"), "i"))).shapes
    asg = _assign(outer(member(("sphere",), "i")), compiled)
    assert asg.grew and "smooth_union(sphere)" in {d.sig for d in asg.shapes.defs}
    # at the root (a MIN context) the same subtree is covered
    root_compiled = _assign(_scene(member(("box", "sphere"), "i"))).shapes
    assert not _assign(_scene(member(("sphere",), "i")), root_compiled).grew


def test_the_layout_puts_each_contexts_members_of_one_shape_in_a_range():
    scene = _scene(make_node("floor", "plane"), make_node("g", "union", children=_row(9)),
                   make_node("c", "subtraction", children=_row(4, ("box", "sphere"), y=3.0, prefix="q")))
    flat = flatten(scene, instanced=True)
    asg = instanced.assign(flat, None)
    lay = instanced.layout(flat, asg, lights=2)
    assert lay.root_base == 2 * instanced.LIGHT_TEXELS
    root = lay.contexts[0]
    assert root.owner is None and [s.sig for s in root.slots] == list(asg.shapes.root)
    for ctx in lay.contexts:
        for s in ctx.slots:
            assert list(lay.member_list[s.start:s.start + len(s.members)]) == [m.base for m in s.members]
            assert all(asg.assigned[m.index] == s.sig for m in s.members)
    spheres = next(s for s in root.slots if s.sig == "sphere")
    assert [m.node.name for m in spheres.members] == ["p0", "p3", "p6"]       # as listed
    cut = next(c for c in lay.contexts if c.owner is not None and c.owner.node.name == "c")
    assert cut.first.node.name == "q0" and cut.listable_tiles and not cut.listable_cells
    blocks = sorted((fn.base, fn.base + fn.texel_count) for fn in lay.nodes)
    assert all(b0 >= a1 for (_, a1), (b0, _) in zip(blocks, blocks[1:]))            # no two blocks overlap
    data = instanced.pack(flat, lay, scene)
    assert data.shape[1] == instanced.DATA_WIDTH and data.reshape(-1, 4).shape[0] >= lay.texels


def test_the_program_does_not_grow_with_the_scene():
    def scene(n):
        return _scene(make_node("floor", "plane"), make_node("g", "union", children=_row(n)))
    small, large = (instanced.generate(scene(n)) for n in (6, 3000))
    assert small.topology == large.topology
    assert small.source(("map", "mapMat"), "T", "C") == large.source(("map", "mapMat"), "T", "C")


def _ray_hits_box(ro, rd, lo, hi, tmin, tmax):
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - ro) / rd, (hi - ro) / rd
    near = np.nanmax(np.minimum(t0, t1), axis=-1)
    far = np.nanmin(np.maximum(t0, t1), axis=-1)
    return (near <= far) & (far >= tmin) & (near <= tmax)


@pytest.mark.parametrize("ortho", [False, True])
def test_a_tiles_list_holds_every_box_its_pixels_rays_meet(ortho):
    rng = np.random.default_rng(3)
    cam = Camera(location=(0.5, -7.0, 2.5), rotation_euler=(1.2, 0.0, 0.1), lens=30.0,
                 type="ORTHO" if ortho else "PERSP", ortho_scale=9.0, clip_end=60.0)
    w, h, size = 96, 56, 8
    spec = lists.TileSpec(cam, w, h, size, margin=1.5)
    centres = rng.uniform((-5, -2, -1), (5, 12, 3), (300, 3))
    half = rng.uniform(0.02, 0.6, (300, 3))
    lo, hi = centres - half, centres + half
    lo[:3], hi[:3] = [0.4, -6.6, 2.3], [0.6, -6.4, 2.7]          # a box around the camera's own position
    rects = lists.tile_rects(spec, lo, hi)
    ys, xs = np.mgrid[0:h, 0:w]
    pix = np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], -1)
    ro, rd, tmin, zscale = pixel_rays(cam, w, h, pix)
    tmax = cam.clip_end / zscale
    tx, ty = (pix[:, 0] // size).astype(int), (pix[:, 1] // size).astype(int)
    for j in range(len(lo)):
        hit = _ray_hits_box(ro, rd, lo[j], hi[j], tmin, tmax)
        inside = (tx >= rects[j, 0]) & (tx <= rects[j, 2]) & (ty >= rects[j, 1]) & (ty <= rects[j, 3])
        assert not (hit & ~inside).any(), f"box {j}: rays of tiles outside its rectangle meet it"


def test_unbounded_members_are_in_every_tile():
    spec = lists.TileSpec(Camera(), 64, 32, 8, 1.5)
    r = lists.tile_rects(spec, np.full((1, 3), -np.inf), np.full((1, 3), np.inf))
    assert tuple(r[0]) == (0, 0, 7, 3)


def test_the_node_counter_counts_what_changed():
    kids = _row(50)
    scene = _scene(make_node("g", "union", children=kids))
    counter = NodeCounter()
    assert counter.count(scene.objects) == 51
    moved = dataclasses.replace(kids[7], transform=dataclasses.replace(kids[7].transform, location=(9, 9, 9)))
    edited = _scene(make_node("g", "union", children=kids[:7] + [moved] + kids[8:] + _row(2, prefix="x")))
    assert counter.count(edited.objects) == 53


def test_every_shape_of_a_large_scene_has_its_function_once():
    scene = _scene(make_node("floor", "plane"), *(make_node(f"s{i}", "smooth_union", {"k": 0.1},
                                                            children=_row(3, prefix=f"m{i}_")) for i in range(20)))
    src = instanced.generate(scene).source(("map", "mapMat", "mapPre"), "T", "C")
    names = [line.split("(")[0].split()[-1] for line in src.splitlines()
             if line.startswith(("float s", "SdfM s"))]
    assert len(names) == len(set(names))
    assert len(instanced.generate(scene).shape_set.defs) == 5     # plane, box, sphere, torus, the blend


def test_operators_of_one_kind_on_order_free_ways_share_one_shape():
    """Thirty blobs of different mixes of kinds: one shape with every kind, not thirty."""
    rng = np.random.default_rng(2)
    kinds = ("sphere", "box", "torus", "capsule", "cone")
    blobs = []
    for b in range(30):
        mix = [kinds[i] for i in rng.choice(5, size=rng.integers(1, 4), replace=False)]
        blobs.append(make_node(f"b{b}", "smooth_union", {"k": 0.1}, location=(b * 2.0, 0, 0),
                               children=[make_node(f"b{b}_{i}", k, location=(0.2 * i, 0, 0)) for i, k in enumerate(mix)]))
    flat = flatten(_scene(make_node("floor", "plane"), make_node("g", "union", children=blobs)), instanced=True)
    asg = instanced.assign(flat, None)
    sigs = {asg.assigned[fn.index] for fn in flat.nodes if fn.spec.name == "smooth_union"}
    used = {fn.spec.name for fn in flat.nodes if fn.category == "primitive"} - {"plane"}
    assert sigs == {f"smooth_union({','.join(sorted(used))})"}
    assert set(asg.shapes.root) == {"plane", next(iter(sigs))}
