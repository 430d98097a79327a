"""Instanced programs: code per shape, objects as data.

The written program (core/codegen.py) holds every node at a fixed texel offset, so its size,
and its compile time on a software rasteriser (minutes for a few hundred primitives), grow
with the scene, and adding, deleting or reordering a node compiles again. An instanced
program holds one GLSL function per *shape* (core/shapes.py: a kind, or an operator's kind
with the shapes of its operands) and evaluates each object by looping over data:

- every node has one block of texels in the layout of its kind (a full frame, two material
  texels, parameters, derived data, bound), wherever it is, and an operator's block is
  followed by one *range* texel per shape its context holds: (first, count) into the member
  list, and the range's slot in the per-tile and per-cell lists (core/lists.py; -1: none);
- the member list (an integer texture) holds, per context and shape, the blocks of the
  members of that shape, in the order they are listed;
- the shape's function loops over each range: `do { acc = fold(acc, shape(p, LIST(k))); }
  while (++k < end)`, which on llvmpipe costs one masked pass when a range is empty and
  `count` passes otherwise (docs/performance.md: a loop's trip count is what can be skipped).

The program's shapes are a *shape set*. A scene is evaluated with the set's shapes: an operator
whose exact shape is not in the set but is *covered* by one that is (the same kind, the same
first operand, a superset of member shapes) uses that one, with empty ranges for what it lacks.
So deleting the last sphere of a union, toggling an object's visibility, or changing a kind to
one its context already has compiles nothing; only a shape the set cannot cover makes it grow
(one compile). Covering is only used where the fold is order-free (MIN contexts on the way from
the root): in a smooth fold the canonical order follows the exact shapes, so there it always
uses them and the field never depends on what was compiled before.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from . import catalog, shapes
from .catalog import COMBINE, CUTTERS, DOMAIN, MEMBERS, MODIFIER, PRIMITIVE
from .constants import ListMode
from .flatten import (BOUND_TEXELS, DATA_WIDTH, FRAME_TEXELS, LAYOUT, LIGHT_TEXELS, MATERIAL_TEXELS, FlatNode,
                      FlatScene, pack_node, param_slots, param_texel_count)
from .lights import pack_lights
from .scene import Scene

# range texels: first member in the member list, member count, tile slot, cell slot (-1: not listed)
NO_SLOT = -1.0


# ---- shape sets ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class ShapeDef:
    sig: str
    kind: str
    first: str | None              # the shape of a cut's minuend
    members: tuple[str, ...]       # the shapes of the context's members, sorted (the canonical order)


def make_sig(kind: str, first: str | None, members) -> str:
    if catalog.get(kind).category == PRIMITIVE:
        return kind
    return f"{kind}({first + '|' if first is not None else ''}{','.join(members)})"


@dataclass(frozen=True)
class ShapeSet:
    """What an instanced program holds code for: shapes (closed under their operands) and the
    shapes of the root's members."""
    defs: tuple[ShapeDef, ...]
    root: tuple[str, ...]

    def by_sig(self) -> dict[str, ShapeDef]:
        return {d.sig: d for d in self.defs}

    def covering(self, base: ShapeDef) -> str | None:
        """The smallest shape of the set that evaluates an operator of shape `base`: the same kind
        and minuend, and every member shape of base among its own."""
        want = set(base.members)
        best = None
        for d in self.defs:
            if d.kind != base.kind or d.first != base.first or not want <= set(d.members):
                continue
            if best is None or (len(d.members), d.sig) < (len(best.members), best.sig):
                best = d
        return None if best is None else best.sig


@dataclass
class Assignment:
    shapes: ShapeSet
    assigned: dict[int, str]       # FlatNode.index -> the shape whose code evaluates it
    grew: bool                     # the set had to grow: a new program


def instance_tree(flat: FlatScene):
    """The nodes an instanced program evaluates, post-order, each with whether it may be covered
    (every context on its way from the root is a MIN one): plain unions inside MIN contexts are no
    nodes of their own (their operands are their context's members)."""
    order: list[tuple[FlatNode, bool]] = []
    stack = [(m, True, False) for m in reversed(shapes.root_context(flat).members)]
    while stack:
        fn, coverable, done = stack.pop()
        if done:
            order.append((fn, coverable))
            continue
        stack.append((fn, coverable, True))
        ctx = shapes.context(fn)
        if ctx is None:
            continue
        inner = coverable and ctx.fold == shapes.MIN
        for m in reversed(ctx.members):
            stack.append((m, inner, False))
        if ctx.first is not None:
            stack.append((ctx.first, False, False))
    return order


def assign(flat: FlatScene, compiled: ShapeSet | None) -> Assignment:
    """The shape of every node the program evaluates. Operators on an order-free way from the root
    (every context above them a MIN one) share one shape per kind and minuend, holding the member
    shapes of all of them (a hundred blobs of different mixes of kinds are one shape, not a hundred:
    on llvmpipe every shape of a context costs a pass of its loop at every evaluation); each of them
    loops over empty ranges for what it lacks. Then `compiled`'s shapes stand in where they cover
    those, so that an edit compiles nothing unless it brings a shape they cannot evaluate."""
    have = compiled.by_sig() if compiled is not None else {}
    tree = instance_tree(flat)
    assigned: dict[int, str] = {}
    defs: dict[str, ShapeDef] = {}
    ctxs = {fn.index: shapes.context(fn) for fn, _ in tree}
    # order-sensitive subtrees in their exact shapes, and every primitive its kind (once)
    for fn, coverable in tree:
        ctx = ctxs[fn.index]
        if ctx is None:
            d = ShapeDef(fn.spec.name, fn.spec.name, None, ())
        elif coverable:
            continue
        else:
            first = assigned[ctx.first.index] if ctx.first is not None else None
            members = tuple(sorted({assigned[m.index] for m in ctx.members}))
            d = ShapeDef(make_sig(fn.spec.name, first, members), fn.spec.name, first, members)
        defs.setdefault(d.sig, d)
        assigned[fn.index] = d.sig
    # operators on order-free ways: merged per (kind, minuend, height), until their member shapes
    # settle; the height (the longest way down to a primitive) keeps a shape from holding itself (a
    # repetition inside a mirror inside a repetition stays two shapes)
    height: dict[int, int] = {}
    for fn, _ in tree:
        ctx = ctxs[fn.index]
        kids = [] if ctx is None else ctx.members + ([ctx.first] if ctx.first is not None else [])
        height[fn.index] = 1 + max((height[k.index] for k in kids), default=-1)
    open_ = [(fn, ctxs[fn.index]) for fn, coverable in tree if coverable and ctxs[fn.index] is not None]
    open_.sort(key=lambda item: height[item[0].index])
    merged: dict[tuple, ShapeDef] = {}
    for _ in range(len(open_) + 1):
        groups: dict[tuple, set] = {}
        for fn, ctx in open_:
            first = assigned[ctx.first.index] if ctx.first is not None else None
            key = (fn.spec.name, first, height[fn.index])
            groups.setdefault(key, set()).update(assigned.get(m.index, "?") for m in ctx.members)
        merged = {key: ShapeDef(make_sig(key[0], key[1], tuple(sorted(ms))), key[0], key[1], tuple(sorted(ms)))
                  for key, ms in groups.items()}
        if compiled is not None:            # a compiled shape that covers the merged one stands in for it
            for key, d in merged.items():
                c = compiled.covering(d)
                if c is not None:
                    merged[key] = have[c]
        changed = False
        for fn, ctx in open_:
            first = assigned[ctx.first.index] if ctx.first is not None else None
            sig = merged[(fn.spec.name, first, height[fn.index])].sig
            if assigned.get(fn.index) != sig:
                assigned[fn.index] = sig
                changed = True
        if not changed:
            break
    for d in merged.values():
        defs.setdefault(d.sig, d)
    root = tuple(sorted({assigned[m.index] for m in shapes.root_context(flat).members}))
    used = set(assigned.values()) | set(root)
    new = {sig: defs[sig] for sig in _closure({**have, **defs}, used) if sig not in have}
    if compiled is not None and not new and set(root) <= set(compiled.root):
        used_all = _closure(have, used)
        if len(have) - len(used_all) > max(len(used_all), 4):
            # mostly shapes this scene has none of (another scene was loaded): every evaluation would
            # pass through their empty loops, so compile this scene's own shapes instead
            return assign(flat, None)
        return Assignment(compiled, assigned, False)
    everything = dict(have)
    everything.update(new)
    root_all = set(root) | (set(compiled.root) if compiled is not None else set())
    live = _closure(everything, used)
    if len(everything) - len(live) > max(len(live), 4):    # mostly shapes nothing uses any more: start afresh
        everything = {s: everything[s] for s in live}
        root_all = set(root)
    ordered = tuple(everything[s] for s in sorted(everything))
    return Assignment(ShapeSet(ordered, tuple(sorted(root_all))), assigned, True)


def _closure(defs: dict[str, ShapeDef], sigs: set[str]) -> set[str]:
    out: set[str] = set()
    stack = list(sigs)
    while stack:
        s = stack.pop()
        if s in out:
            continue
        out.add(s)
        d = defs[s]
        stack.extend(d.members)
        if d.first is not None:
            stack.append(d.first)
    return out


# ---- the layout ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class KindOffsets:
    """Where a kind's texels lie in its block (the instanced layout: full frames, two material texels)."""
    frame: int                     # texels of the frame (0 for frameless kinds)
    params: int                    # first parameter texel
    extra: int                     # first derived texel
    bound: int                     # the bound's two texels
    ranges: int                    # the first range texel of an operator (after the block)


def offsets(spec: catalog.NodeKind) -> KindOffsets:
    frame = FRAME_TEXELS if spec.has_space else 0
    params = frame + (MATERIAL_TEXELS if spec.category == PRIMITIVE else 0)
    extra = params + param_texel_count(spec)
    bound = extra + spec.extra_texels
    return KindOffsets(frame, params, extra, bound, bound + BOUND_TEXELS)


@dataclass
class Slot:
    """One range: the members of one shape in one context."""
    sig: str
    members: list[FlatNode]
    texel: int                     # its range texel
    start: int = 0                 # in the member list
    tile_slot: int = -1
    cell_slot: int = -1


@dataclass
class ContextLayout:
    owner: FlatNode | None         # None: the root
    fold: str                      # shapes.MIN or shapes.FOLD
    first: FlatNode | None
    slots: list[Slot]
    frameless_path: bool           # evaluated at the world point (every node above it frameless)
    listable_tiles: bool           # members may come from per-tile lists
    listable_cells: bool           # members may come from per-cell lists (exact for MIN folds)
    blend: float = 0.0             # how far a smooth fold's members reach beyond their bounds (field units)

    @property
    def member_count(self) -> int:
        return sum(len(s.members) for s in self.slots)


@dataclass
class Layout:
    nodes: list[FlatNode]          # with blocks, in layout order
    contexts: list[ContextLayout]
    root_base: int
    texels: int
    member_list: np.ndarray        # int32, the blocks of every range's members


def layout(flat: FlatScene, asg: Assignment, lights: int) -> Layout:
    """Lights first (LIGHT_BASE 0), then the root's range texels, then every node's block and its
    range texels, and the member list."""
    defs = asg.shapes.by_sig()
    root_base = LIGHT_TEXELS * lights
    nxt = root_base + len(asg.shapes.root)
    nodes: list[FlatNode] = []
    for fn in _pre_order(flat):                   # parents before their members
        fn.base = nxt
        fn.param_texels = {k: (fn.base + offsets(fn.spec).params + t, sw) for k, (t, sw) in param_slots(fn.spec).items()}
        nodes.append(fn)
        nxt += fn.texel_count
        if fn.category != PRIMITIVE:
            d = defs[asg.assigned[fn.index]]
            nxt += (1 if d.first is not None else 0) + len(d.members)
    contexts: list[ContextLayout] = []
    lists: list[int] = []

    def add_context(owner: FlatNode | None, ctx: shapes.Context, sigs: tuple[str, ...], texel: int, path: bool):
        slots = []
        for j, s in enumerate(sigs):
            members = [m for m in ctx.members if asg.assigned[m.index] == s]
            slot = Slot(s, members, texel + j, len(lists))
            lists.extend(m.base for m in members)
            slots.append(slot)
        blend = owner.blend if owner is not None else 0.0     # (flatten's, as the written program reads it)
        cuts = owner is not None and owner.spec.operands == CUTTERS
        listable_tiles = path and (ctx.fold == shapes.MIN or owner.spec.operands in (MEMBERS, CUTTERS))
        contexts.append(ContextLayout(owner, ctx.fold, ctx.first, slots, path, listable_tiles,
                                      path and ctx.fold == shapes.MIN and not cuts, blend))

    add_context(None, shapes.root_context(flat), asg.shapes.root, root_base, True)
    path_of = {m.index: True for m in shapes.root_context(flat).members}
    for fn in nodes:
        if fn.category == PRIMITIVE:
            continue
        ctx = shapes.context(fn)
        d = defs[asg.assigned[fn.index]]
        path = path_of.get(fn.index, False) and not fn.spec.has_space
        for m in ctx.members:
            path_of[m.index] = path
        if ctx.first is not None:
            path_of[ctx.first.index] = path
        first_texel = fn.base + fn.texel_count
        add_context(fn, ctx, d.members, first_texel + (1 if d.first is not None else 0), path)
    member_list = np.asarray(lists, dtype=np.int32)
    return Layout(nodes, contexts, root_base, nxt, member_list)


def _pre_order(flat: FlatScene) -> list[FlatNode]:
    out: list[FlatNode] = []
    stack = list(reversed(shapes.root_context(flat).members))
    while stack:
        fn = stack.pop()
        out.append(fn)
        ctx = shapes.context(fn)
        if ctx is None:
            continue
        stack.extend(reversed(ctx.members))
        if ctx.first is not None:
            stack.append(ctx.first)
    return out


def pack(flat: FlatScene, lay: Layout, scene: Scene, inflation: dict[int, float] | None = None) -> np.ndarray:
    """(rows, DATA_WIDTH, 4) float32: lights, the root's ranges, every node's block and its ranges."""
    rows = max(1, -(-lay.texels // DATA_WIDTH))
    data = np.zeros((rows * DATA_WIDTH, 4), dtype=np.float64)
    lights = pack_lights(scene)
    data[:len(lights)] = lights
    inflation = inflation or {}
    for fn in lay.nodes:
        pack_node(data, fn, inflation)
    for ctx in lay.contexts:
        pack_context(data, ctx)
    return data.astype(np.float32).reshape(rows, DATA_WIDTH, 4)


def pack_context(data: np.ndarray, ctx: ContextLayout) -> None:
    if ctx.first is not None:
        data[ctx.owner.base + ctx.owner.texel_count] = (ctx.first.base, 0.0, 0.0, 0.0)
    for s in ctx.slots:
        data[s.texel] = (s.start, len(s.members), s.tile_slot, s.cell_slot)


def pack_lists(member_list: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
    """(rows, DATA_WIDTH) int32: the member list, then the per-region lists (core/lists.py)."""
    parts = [member_list] + ([extra] if extra is not None and len(extra) else [])
    flat = np.concatenate(parts) if len(parts) > 1 else member_list
    rows = max(1, -(-len(flat) // DATA_WIDTH))
    out = np.zeros(rows * DATA_WIDTH, dtype=np.int32)
    out[:len(flat)] = flat
    return out.reshape(rows, DATA_WIDTH)


# ---- GLSL ---------------------------------------------------------------------------------------

_VALUE = {"F": ("float", "SDF_FAR", "-SDF_FAR"), "M": ("SdfM", "SdfM(SDF_FAR, vec4(0.0))", "SdfM(-SDF_FAR, vec4(0.0))"),
          "P": ("float", "SDF_FAR", "-SDF_FAR")}


def _frameless(spec) -> bool:
    return not spec.has_space


class _Generator:
    """GLSL for one shape set: per (shape, value, mode) one function, emitted members first."""

    def __init__(self, shape_set: ShapeSet):
        self.set = shape_set
        self.defs = shape_set.by_sig()
        self.index = {d.sig: i for i, d in enumerate(shape_set.defs)}
        self.mode_dep: dict[str, bool] = {}
        for d in shape_set.defs:
            self._mode_dependent(d.sig)
        self.done: set[tuple[str, str, str]] = set()
        self.out: list[str] = []

    def _mode_dependent(self, sig: str) -> bool:
        """Whether a shape's code differs by where its ranges come from: a frameless operator (its
        contexts see the world point) whose context or operands can be listed."""
        if sig in self.mode_dep:
            return self.mode_dep[sig]
        d = self.defs[sig]
        spec = catalog.get(d.kind)
        dep = False
        if spec.category != PRIMITIVE and _frameless(spec):
            dep = True
        self.mode_dep[sig] = dep
        return dep

    def name(self, sig: str, value: str, mode: ListMode) -> str:
        mode = mode if self.mode_dep[sig] else ""
        return f"s{self.index[sig]}{value}{mode}"

    def need(self, sig: str, value: str, mode: ListMode) -> str:
        mode = mode if self.mode_dep[sig] else ListMode.ALL
        key = (sig, value, mode)
        if key not in self.done:
            self.done.add(key)
            self.out.append(self._function(self.defs[sig], value, mode))
        return self.name(sig, value, mode)

    # -- pieces
    @staticmethod
    def _params(spec, lines: list[str]) -> dict[str, str]:
        """Each parameter as an expression of locals read once at the top of the function."""
        off = offsets(spec)
        slots = param_slots(spec)
        texels = sorted({t for t, _ in slots.values()})
        for t in texels:
            lines.append(f"    vec4 P{t} = D(base + {off.params + t});")
        return {name: f"P{t}.{sw}" for name, (t, sw) in slots.items()}

    def _loops(self, lines, acc: str, fold, sigs, first_texel: str, value: str, mode: ListMode,
               listable: ListMode, point: str, indent: int = 1, root: bool = False):
        """One loop per member shape: fold(acc, value) over the range's members."""
        pad = "    " * indent
        dist = f"{acc}.d" if value == "M" else acc
        for j, s in enumerate(sigs):
            call = self.need(s, value, mode)
            texel = f"{first_texel} + {j}"
            lines.append(f"{pad}{{   // the members of shape {s}")
            if listable is ListMode.TILE_THEN_CELL:
                # a primary ray's function reads the tile's lists until its invocation has run
                # RAY_CELLS_AFTER iterations (the renderer's define), the cells' lists after that
                # (gRayCells): two loops, one of them empty
                rng = f"gRootT[{j}]" if root else f"rangeT(D({texel}))"
                self._range_loop(lines, pad, rng, acc, fold, call, point, "    r.y = gRayCells ? 0 : r.y;")
                lines.append(f"{pad}}}")
                lines.append(f"{pad}{{")
            if listable.reads_cells:
                # a cell's entries come sorted by the lower bound of their field: none after the first
                # whose bound is not below its minimum so far can lower it (an exact min context)
                lines.append(f"{pad}    int stride;")
                cells = "rangeCB" if listable is ListMode.TILE_THEN_CELL else "rangeC"
                lines.append(f"{pad}    ivec2 r = {cells}(D({texel}), lex, stride);")
                lines.append(f"{pad}    ITERS(r.y + 1);")
                lines.append(f"{pad}    int k = r.x;")
                lines.append(f"{pad}    int e = r.x + r.y * stride;")
                lines.append(f"{pad}    if (k < e) do {{")
                lines.append(f"{pad}        if (stride == 2 && intBitsToFloat(LIST(k + 1)) >= {dist}) break;")
                lines.append(f"{pad}        {acc} = {fold(acc, f'{call}({point}, LIST(k))')};")
                lines.append(f"{pad}    }} while ((k += stride) < e);")
            else:
                if root:
                    rng = f"gRoot{'T' if listable is ListMode.TILE else 'G'}[{j}]"
                else:
                    rng = f"rangeT(D({texel}))" if listable is ListMode.TILE else f"ivec2(D({texel}).xy)"
                self._range_loop(lines, pad, rng, acc, fold, call, point)
            lines.append(f"{pad}}}")

    @staticmethod
    def _range_loop(lines, pad, rng, acc, fold, call, point, adjust: str = ""):
        """A loop over a range's members (a tile's, or all of them); `adjust` may empty it first."""
        lines.append(f"{pad}    ivec2 r = {rng};")
        if adjust:
            lines.append(f"{pad}{adjust}")
        lines.append(f"{pad}    ITERS(r.y + 1);")
        lines.append(f"{pad}    int k = r.x;")
        lines.append(f"{pad}    int e = r.x + r.y;")
        lines.append(f"{pad}    if (k < e) do {{")
        lines.append(f"{pad}        {acc} = {fold(acc, f'{call}({point}, LIST(k))')};")
        lines.append(f"{pad}    }} while (++k < e);")

    @staticmethod
    def _min(value: str):
        return (lambda a, v: f"opUnionM({a}, {v})") if value == "M" else (lambda a, v: f"min({a}, {v})")

    def _min_context(self, lines, value, mode, sigs, first_texel, point, frameless: bool, acc="acc", indent=1,
                     root: bool = False):
        """A MIN context into `acc` (declared here), with the cell list's bound on what it left out."""
        vtype, empty, _ = _VALUE[value]
        pad = "    " * indent
        lines.append(f"{pad}{vtype} {acc} = {empty};")
        listable = mode if frameless else ListMode.ALL
        if listable.reads_cells:
            lines.append(f"{pad}float lex = SDF_FAR;")
        self._loops(lines, acc, self._min(value), sigs, first_texel, value, listable,
                    listable, point, indent, root)
        if listable.reads_cells:
            lines.append(f"{pad}{acc}{'.d' if value == 'M' else ''} = min({acc}{'.d' if value == 'M' else ''}, lex);")

    def _function(self, d: ShapeDef, value: str, mode: ListMode) -> str:
        spec = catalog.get(d.kind)
        vtype, empty, neg_empty = _VALUE[value]
        off = offsets(spec)
        name = self.name(d.sig, value, mode)
        lines = [f"{vtype} {name}(vec3 p, int base) {{   // {d.sig}"]
        dist = (lambda v: f"{v}.d") if value == "M" else (lambda v: v)
        cat = spec.category
        if cat == PRIMITIVE:
            params = self._params(spec, lines)
            if value == "P":
                lines.append("    vec4 f = D(base + 3);")
                lines.append("    vec3 q = xf(p, base) * f.z;")
                lines.append("    PRIM_COUNT();")
                lines.append(f"    return {spec.glsl.format(p='q', **params)} * (f.x * f.y);")
            else:
                lines.append("    vec3 q = xf(p, base);")
                lines.append("    PRIM_COUNT();")
                dexpr = f"{spec.glsl.format(p='q', **params)} * D(base + {LAYOUT['NODE_FACTOR']}).x"
                if value == "M":
                    lines.append(f"    return SdfM({dexpr}, nodeMaterial(base, q));")
                else:
                    lines.append(f"    return {dexpr};")
        elif cat == COMBINE:
            params = self._params(spec, lines)
            if spec.plain_union:
                self._min_context(lines, value, mode, d.members, f"base + {off.ranges}", "p", True)
            else:
                template = spec.glsl_material if value == "M" else spec.glsl
                listable = (ListMode.TILE if spec.operands in (MEMBERS, CUTTERS) and mode.reads_tiles
                            else ListMode.ALL)
                first_range = off.ranges
                if spec.operands == CUTTERS:
                    call = self.need(d.first, value, mode)
                    lines.append(f"    {vtype} acc = {call}(p, int(D(base + {off.ranges}).x));")
                    first_range += 1
                elif spec.operands == MEMBERS:
                    lines.append(f"    {vtype} acc = {empty};")
                else:
                    lines.append(f"    {vtype} acc = {neg_empty};")
                self._loops(lines, "acc", lambda a, v: template.format(a=a, b=v, **params), d.members,
                            f"base + {first_range}", value, mode, listable, "p")
            lines.append("    return acc;")
        elif cat == DOMAIN:
            lines.append("    vec3 local = xf(p, base);")
            params = self._params(spec, lines)
            if spec.cell_reach is not None:
                lines.append(f"    vec4 ex = D(base + {off.extra});    // the bound beyond the reach, reach per axis")
                lines.append("    int kx = int(ex.y), ky = int(ex.z), kz = int(ex.w);")
                lines.append("    int nx = 2 * kx + 1, ny = 2 * ky + 1, ncells = nx * ny * (2 * kz + 1);")
                lines.append(f"    {vtype} acc = {empty};")
                lines.append("    int cell = 0;")
                lines.append("    ITERS(ncells);")
                lines.append("    do {   // the cells out to the reach (tested at the end of the body)")
                lines.append("        vec3 off = vec3(float(cell % nx - kx), float((cell / nx) % ny - ky), "
                             "float(cell / (nx * ny) - kz));")
                lines.append(f"        vec3 q = opRepeatCell(local, {params['spacing']}, {params['count']}, off);")
                inner: list[str] = []
                self._min_context(inner, value, ListMode.ALL, d.members, f"base + {off.ranges}", "q", False, "c", 2)
                lines += inner
                lines.append(f"        acc = {self._min(value)('acc', 'c')};")
                lines.append("    } while (++cell < ncells);")
                beyond = f"max(ex.x, boundDistance(local, base + {off.extra + 1}))"
                lines.append(f"    {dist('acc')} = min({dist('acc')}, {beyond});")
            else:
                lines.append(f"    vec3 q = {spec.glsl.format(p='local', **params)};")
                self._min_context(lines, value, ListMode.ALL, d.members, f"base + {off.ranges}", "q", False)
            dexpr = f"{dist('acc')} * D(base + {LAYOUT['NODE_FACTOR']}).x"
            if spec.warp:
                swizzle = "".join("xyz"[i] for i in spec.warp_axes)
                dexpr = f"opWarpBound({dexpr}, local.{swizzle}, D(base + {off.extra}))"
            lines.append(f"    return {'SdfM(' + dexpr + ', acc.m)' if value == 'M' else dexpr};")
        elif cat == MODIFIER:
            if spec.has_space:
                lines.append("    vec3 q = xf(p, base);")
                params = self._params(spec, lines)
                self._min_context(lines, value, ListMode.ALL, d.members, f"base + {off.ranges}", "q", False)
                expr = spec.glsl.format(d=dist("acc"), p="q", **params) + f" * D(base + {LAYOUT['NODE_FACTOR']}).x"
            else:
                params = self._params(spec, lines)
                self._min_context(lines, value, mode, d.members, f"base + {off.ranges}", "p", True)
                expr = spec.glsl.format(d=dist("acc"), p="p", **params)
            lines.append(f"    return {'SdfM(' + expr + ', acc.m)' if value == 'M' else expr};")
        else:
            raise AssertionError(cat)
        lines.append("}")
        return "\n".join(lines) + "\n"

    def root(self, fname: str, value: str, mode: ListMode) -> str:
        vtype, empty, _ = _VALUE[value]
        lines = [f"{vtype} {fname}(vec3 p) {{"]
        if mode.reads_cells:
            lines.append("    cellsAt(p);")
        if mode is ListMode.TILE_THEN_CELL:
            lines.append("    gRayCells = ITERS_SPENT() > RAY_CELLS_AFTER;")
        # the ranges' loops inside a loop of one pass: Mesa's compile time grows exponentially with the
        # number of loops in sequence outside any loop (15 loops: 13 s), linearly inside one
        # (`python -m addon micro` measures it)
        lines.append(f"    {vtype} result = {empty};")
        lines.append("    int once = uZero;")
        lines.append("    do {")
        inner: list[str] = []
        self._min_context(inner, value, mode, self.set.root, "ROOT_BASE", "p", True, indent=2, root=True)
        lines += inner
        lines.append("        result = acc;")
        lines.append("    } while (++once < 1);")
        lines.append("    return result;")
        lines.append("}")
        return "\n".join(lines) + "\n"


# the root functions and what they evaluate: (value, which mode: the ray's or the secondary rays')
ROOT_FUNCTIONS = {"mapRay": ("F", "ray"), "map": ("F", "sec"), "mapMat": ("M", "ray"), "mapPre": ("P", "ray")}


def _root_ranges(n: int, tiles: bool) -> str:
    """The root's ranges are the same for every evaluation of an invocation (and of its tile): read
    once, by loadNodes() at the start of every pass, not at each evaluation."""
    if n == 0:
        return "void loadNodes(uvec4 m) {}\n"
    lines = [f"ivec2 gRootG[{n}];"] + ([f"ivec2 gRootT[{n}];"] if tiles else []) + ["void loadNodes(uvec4 m) {"]
    for j in range(n):
        lines.append(f"    gRootG[{j}] = ivec2(D(ROOT_BASE + {j}).xy);")
        if tiles:
            lines.append(f"    gRootT[{j}] = rangeT(D(ROOT_BASE + {j}));")
    lines.append("}")
    return "\n".join(lines) + "\n"


def generate_source(shape_set: ShapeSet, variants, ray_mode: ListMode = ListMode.ALL,
                    sec_mode: ListMode = ListMode.ALL) -> str:
    """The map functions a pass reads (`variants`, of ROOT_FUNCTIONS; mapRay and map always) and the
    shape functions they need. mapRay traces primary rays and their normals (the tile's lists may
    serve it), map everything else (shadows, occlusion: the cells' lists, exact)."""
    gen = _Generator(shape_set)
    roots = []
    wanted = ["mapRay", "map"] + [v for v in variants if v not in ("mapRay", "map")]
    for fname in wanted:
        value, which = ROOT_FUNCTIONS[fname]
        mode = ListMode(ray_mode if which == "ray" else sec_mode)
        # the cells' lists bound the plain field: the pre-pass's inflated one and the materials (read
        # once per sample) keep the tile's
        mode = ListMode.TILE if mode is ListMode.TILE_THEN_CELL and fname != "mapRay" else mode
        roots.append(gen.root(fname, value, mode))
    tiles = ListMode(ray_mode).reads_tiles or ListMode(sec_mode).reads_tiles
    return _root_ranges(len(shape_set.root), tiles) + "".join(gen.out) + "".join(roots)


def libs_of(shape_set: ShapeSet) -> list[str]:
    return sorted({catalog.get(d.kind).lib for d in shape_set.defs} - {"lib/sdf.glsl"})


def topology(shape_set: ShapeSet, defines: dict) -> str:
    h = hashlib.sha1(repr((shape_set.root, tuple(d.sig for d in shape_set.defs))).encode())
    h.update(repr(sorted(defines.items())).encode())
    return h.hexdigest()[:16]


# ---- one scene's instanced program and data -----------------------------------------------------

@dataclass
class InstancedScene:
    """An instanced program's shape set and a scene's layout in it (GeneratedScene's counterpart)."""
    flat: FlatScene
    assignment: Assignment
    layout: Layout
    defines: dict[str, int]
    topology: str
    includes: str
    light_base: int = 0
    cull: None = None
    instanced: bool = True
    kinds_used: tuple[str, ...] = field(default=())
    virtual: dict = field(default_factory=dict)   # generated files the program includes (custom code)

    @property
    def shape_set(self) -> ShapeSet:
        return self.assignment.shapes

    @property
    def texels(self) -> int:
        return self.layout.texels

    def source(self, variants=("map", "mapMat"), ray_mode: ListMode = ListMode.ALL,
               sec_mode: ListMode = ListMode.ALL) -> str:
        return self.includes + generate_source(self.shape_set, variants, ray_mode, sec_mode)

    def pack(self, scene: Scene, inflation: dict[int, float] | None = None) -> np.ndarray:
        return pack(self.flat, self.layout, scene, inflation)

    def member_lists(self) -> np.ndarray:
        return pack_lists(self.layout.member_list)


def generate(scene: Scene, compiled: ShapeSet | None = None, flat: FlatScene | None = None,
             reshaped: frozenset[str] = frozenset()) -> InstancedScene:
    """The scene laid out for an instanced program: `compiled`'s shapes where they cover it (no
    compile), grown by what they do not."""
    from .codegen import structure_defines
    from .flatten import flatten
    flat = flat if flat is not None else flatten(scene, instanced=True, reshaped=reshaped)
    asg = assign(flat, compiled)
    lay = layout(flat, asg, len(scene.lights))
    libs = ["lib/cull.glsl", "lib/bounds.glsl", "lib/instanced.glsl"] + libs_of(asg.shapes)
    includes = "".join(f'#include "{lib}"\n' for lib in libs)
    # (the cells' field jumps where their lists' bound caps it: the guarded soft-shadow estimate)
    defines = {**LAYOUT, "DATA_WIDTH": DATA_WIDTH, "LIGHT_BASE": 0, "LIGHT_TEXELS": LIGHT_TEXELS, "CULL_SLOTS": 0,
               "INSTANCED": 1, "ROOT_BASE": lay.root_base, "FIELD_CONTINUOUS": 0, **structure_defines(scene)}
    kinds = tuple(sorted({d.kind for d in asg.shapes.defs}))
    topo = topology(asg.shapes, defines)
    virtual = {}
    from .customglsl import LIB, virtual_files
    if LIB in libs:                     # the shapes have a custom kind: its code is part of the program
        virtual = virtual_files(flat.custom)
        h = hashlib.sha1(topo.encode())
        for name in sorted(virtual):
            h.update(virtual[name].encode())
        topo = h.hexdigest()[:16]
    return InstancedScene(flat=flat, assignment=asg, layout=lay, defines=defines, topology=topo,
                          includes=includes, kinds_used=kinds, virtual=virtual)
