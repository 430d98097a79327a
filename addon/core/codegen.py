"""Scene tree -> GLSL: `map()`, `mapMat()` and the pre-pass `mapPre()`, holding only the used kinds.

Values (inverse transforms, parameters, materials, lights) are not in the source: they
live in a float texture, each node at a fixed texel offset baked into the code. Moving
an empty or changing a radius re-packs the data and uploads it; only a change of
structure (kinds, tree shape, counts, enabled features) changes the source and so the
topology hash that keys the program cache.

Same-kind leaf siblings under a union-like parent are laid out contiguously, and runs of
LOOP_MIN or more are emitted as one loop, so a thousand spheres compile like one.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from . import shapes
from .catalog import COMBINE, DOMAIN, MEMBERS, MODIFIER, PRIMITIVE
from .constants import ListMode, MapVariant
from .culling import CullPlan, cull_source, pack_boxes, plan as cull_plan
from .flatten import (BOUND_TEXELS, DATA_WIDTH, LAYOUT, LIGHT_TEXELS, FlatNode, FlatScene, Group, UnionPlan, flatten,
                      pack_nodes)
from .lights import pack_lights
from .scene import Scene

MAP_VARIANTS = tuple(v.function for v in MapVariant)


class _Emitter:
    def __init__(self, variant: str, flat: FlatScene, bounds: bool = False, cull: CullPlan | None = None):
        self.variant = variant
        self.flat = flat
        self.bounds = bounds
        self.cull = cull
        self.lines: list[str] = []
        self.n = 0
        self.material = MapVariant.of(variant) is MapVariant.MAP_MAT
        self.inflated = MapVariant.of(variant) is MapVariant.MAP_PRE
        # node texels read at fixed offsets (preloaded, see node_source) -> the innermost slot whose
        # code reads them (-1: read outside every slot)
        self.texels: dict[int, int] = {}
        self.guards: list[int] = []

    def slot_of(self, fn: FlatNode) -> int | None:
        return None if self.cull is None else self.cull.by_node.get(fn.index)

    def open_guard(self, bit: int | None, indent: int) -> int:
        """`if (SLOT_ON(bit)) {` around a slot's code (nothing for a node that is no slot)."""
        if bit is None:
            return indent
        self.line(f"if (SLOT_ON({bit})) {{", indent)
        self.guards.append(bit)
        return indent + 1

    def close_guard(self, bit: int | None, indent: int) -> None:
        if bit is None:
            return
        self.guards.pop()
        self.line("}", indent - 1)

    def var(self, prefix: str) -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def line(self, s: str, indent: int = 1):
        self.lines.append("    " * indent + s)

    # -- expressions
    def N(self, texel: int) -> str:
        """A node texel at a fixed offset: a name that is either a preloaded global or a data read."""
        owner = self.guards[-1] if self.guards else -1
        self.texels[texel] = owner if self.texels.get(texel, owner) == owner else -1
        return f"N{texel}"

    def D(self, base_expr: str, offset: int) -> str:
        return f"D({base_expr} + {offset})" if not base_expr.isdigit() else self.N(int(base_expr) + offset)

    def xf(self, point: str, fn: FlatNode, base_expr: str) -> str:
        """The point in fn's frame (base_expr: fn's first texel, a number or a loop's variable)."""
        if not base_expr.isdigit():
            return f"xf({point}, {base_expr})"
        b = int(base_expr)
        if fn.translation_only:
            return f"({point} + {self.N(b)}.xyz)"
        return f"xfRows({point}, {self.N(b)}, {self.N(b + 1)}, {self.N(b + 2)})"

    def factor(self, fn: FlatNode, base_expr: str) -> str:
        """ * fn's distance factor, or nothing where it is 1 whatever the values."""
        if not base_expr.isdigit():
            return f" * D({base_expr} + {LAYOUT['NODE_FACTOR']}).x"
        if fn.unit_factor:
            return ""
        if fn.translation_only:
            return f" * {self.N(int(base_expr))}.w"
        return f" * {self.N(int(base_expr) + fn.frame_texels - 1)}.x"

    def factor_texel(self, fn: FlatNode, base_expr: str) -> str:
        """fn's factor texel (x: distance factor, y: pre-pass inflation s, z: 1/s), for mapPre."""
        if not base_expr.isdigit():
            return self.D(base_expr, LAYOUT["NODE_FACTOR"])
        return self.N(int(base_expr) + fn.frame_texels - 1)

    def bound_distance(self, point: str, texel) -> str:
        if isinstance(texel, int):
            return f"boundDistanceRows({point}, {self.N(texel)}, {self.N(texel + 1)})"
        return f"boundDistance({point}, {texel})"

    def material_of(self, fn: FlatNode, base_expr: str, q: str) -> str:
        if not base_expr.isdigit():
            return f"nodeMaterial({base_expr}, {q})"
        b = int(base_expr) + fn.frame_texels
        if not fn.checker:
            return self.N(b)
        f = int(base_expr)
        rows = ("vec4(1.0, 0.0, 0.0, 0.0), vec4(0.0, 1.0, 0.0, 0.0), vec4(0.0, 0.0, 1.0, 0.0)" if fn.translation_only
                else f"{self.N(f)}, {self.N(f + 1)}, {self.N(f + 2)}")
        return f"nodeMaterialRows({self.N(b)}, {self.N(b + 1)}, {q}, {rows})"

    def param_exprs(self, fn: FlatNode, base_expr: str) -> dict[str, str]:
        out = {}
        for name, (texel, swz) in fn.param_texels.items():
            out[name] = f"{self.D(base_expr, texel - fn.base)}.{swz}"
        return out

    def prim_call(self, fn: FlatNode, point: str, base_expr: str) -> str:
        return fn.spec.glsl.format(p=point, **self.param_exprs(fn, base_expr))

    # -- the value type and combination in this variant
    @property
    def vtype(self) -> str:
        return "SdfM" if self.material else "float"

    @property
    def empty(self) -> str:
        return "SdfM(SDF_FAR, vec4(0.0))" if self.material else "SDF_FAR"

    def union(self, a: str, b: str) -> str:
        return f"opUnionM({a}, {b})" if self.material else f"min({a}, {b})"

    def dist(self, v: str) -> str:
        return f"{v}.d" if self.material else v


def _primitive_value(em: _Emitter, fn: FlatNode, parent_point: str, base_expr: str, q: str) -> tuple[str, str]:
    """Statement computing q and the expression of the primitive's value."""
    xform = em.xf(parent_point, fn, base_expr)
    if em.inflated:
        fac = em.factor_texel(fn, base_expr)
        stmt = f"vec3 {q} = {xform} * {fac}.z;"
        d = f"{em.prim_call(fn, q, base_expr)} * ({fac}.x * {fac}.y)"
    else:
        stmt = f"vec3 {q} = {xform};"
        d = f"{em.prim_call(fn, q, base_expr)}{em.factor(fn, base_expr)}"
    if em.material:
        return stmt, f"SdfM({d}, {em.material_of(fn, base_expr, q)})"
    return stmt, d


def _emit_group(em: _Emitter, g: Group, point: str, indent: int, acc: str | None = None) -> str:
    """A run of same-kind primitives as one loop; with bounds, over clusters first, each tested
    against the running minimum, then over the members of the clusters that may be nearer."""
    own = acc is None
    if own:
        acc = em.var("g")
        em.line(f"{em.vtype} {acc} = {em.empty};", indent)
    n = len(g.members)
    kind = g.members[0].spec.name
    bound_off = g.members[0].texel_count - BOUND_TEXELS
    clustered = g.clusters > 1         # large groups always run over bounded clusters
    first_bit = _group_bits(em, g)
    # (do-while loops, tested at the end of the body: a loop tested at the top runs its body once
    # more, masked, on llvmpipe), in a block of their own: the loops of the several kinds under
    # one parent each declare their counters
    em.line("{", indent)
    indent += 1
    if clustered:
        em.line(f"int c = 0;  // {n} x {kind} in clusters of {g.cluster_size}", indent)
        em.line("do {", indent)
        em.line("ITERS(1);", indent + 1)
        if first_bit is not None:
            em.line(f"if (!SLOT_ON({first_bit} + c)) continue;", indent + 1)
        em.line(f"if (boundDistance({point}, {g.cluster_base} + {BOUND_TEXELS} * c) >= {em.dist(acc)}) continue;",
                indent + 1)
        em.line(f"int i = c * {g.cluster_size};", indent + 1)
        em.line("do {", indent + 1)
        inner = indent + 2
        em.line("ITERS(1);", inner)
    else:
        em.line(f"int i = 0;  // {n} x {kind}", indent)
        em.line("do {", indent)
        inner = indent + 1
        em.line("ITERS(1);", inner)
        if first_bit is not None:
            em.line(f"if (!SLOT_ON({first_bit} + i)) continue;", inner)
    em.line(f"int b = {g.base} + i * {g.stride};", inner)
    if clustered or em.bounds:
        em.line(f"if (boundDistance({point}, b + {bound_off}) >= {em.dist(acc)}) continue;", inner)
    stmt, value = _primitive_value(em, g.members[0], point, "b", "q")
    em.line(stmt, inner)
    em.line("PRIM_COUNT();", inner)
    em.line(f"{acc} = {em.union(acc, value)};", inner)
    if clustered:
        em.line(f"}} while (++i < min({n}, (c + 1) * {g.cluster_size}));", indent + 1)
        em.line(f"}} while (++c < {g.clusters});", indent)
    else:
        em.line(f"}} while (++i < {n});", indent)
    em.line("}", indent - 1)
    return acc


def _group_bits(em: _Emitter, g: Group) -> int | None:
    """The first of a group's consecutive slot bits (one per cluster, or per member of a plain
    loop), or None when the group has none."""
    if em.cull is None:
        return None
    if g.clusters > 1:
        bits = [em.cull.by_cluster.get((g.members[0].index, c)) for c in range(g.clusters)]
    else:
        bits = [em.cull.by_node.get(m.index) for m in g.members]
    if None in bits or bits != list(range(bits[0], bits[0] + len(bits))):
        return None
    return bits[0]


def _emit_union(em: _Emitter, plan: UnionPlan, point: str, indent: int) -> str:
    """Emit a union's plan (flatten's plan_bounds) into one running value (returned), so that bounds
    can skip what cannot be nearer and culling can leave out what a region cannot reach."""
    acc = em.var("u")
    em.line(f"{em.vtype} {acc} = {em.empty};", indent)
    for g in plan.groups:
        if em.bounds:      # a group's clusters need the running minimum of its union: with bounds, it is shared
            _emit_group(em, g, point, indent, acc)
        else:
            v = _emit_group(em, g, point, indent)
            em.line(f"{acc} = {em.union(acc, v)};", indent)
    for k in plan.rest:
        bit = em.slot_of(k)
        inner_indent = em.open_guard(bit, indent)
        if not (em.bounds and k.bound_tested):
            v = _emit_node(em, k, point, inner_indent)
            em.line(f"{acc} = {em.union(acc, v)};", inner_indent)
        else:
            bd = em.var("bd")
            v = em.var("s")
            em.line(f"float {bd} = {em.bound_distance(point, k.bound_texel)};", inner_indent)
            em.line(f"{em.vtype} {v} = {'SdfM(' + bd + ', vec4(0.0))' if em.material else bd};", inner_indent)
            em.line(f"if ({bd} < {em.dist(acc)}) {{", inner_indent)
            inner = _emit_node(em, k, point, inner_indent + 1)
            em.line(f"{v} = {inner};", inner_indent + 1)
            em.line("}", inner_indent)
            em.line(f"{acc} = {em.union(acc, v)};", inner_indent)
        em.close_guard(bit, inner_indent)
    return acc


def _emit_node(em: _Emitter, fn: FlatNode, point: str, indent: int) -> str:
    cat = fn.category
    if cat == PRIMITIVE:
        q = em.var("p")
        stmt, value = _primitive_value(em, fn, point, str(fn.base), q)
        em.line(stmt, indent)
        em.line("PRIM_COUNT();", indent)
        v = em.var("d")
        em.line(f"{em.vtype} {v} = {value};", indent)
        return v
    params = em.param_exprs(fn, str(fn.base))
    if cat == COMBINE:
        if fn.spec.plain_union:
            return _emit_union(em, fn.union_plan, point, indent)
        template = fn.spec.glsl_material if em.material else fn.spec.glsl
        acc = em.var("c")
        # the canonical order (core/shapes.py): the instanced program folds in it too
        first, ordered = shapes.fold_operands(fn)
        if fn.spec.operands == MEMBERS:
            em.line(f"{em.vtype} {acc} = {em.empty};", indent)    # every operand may be culled
            rest = ordered
        else:
            first = first if first is not None else ordered[0]
            em.line(f"{em.vtype} {acc} = {_emit_node(em, first, point, indent)};", indent)
            rest = [k for k in ordered if k is not first]
        # with bounds, a cutter whose bound lies farther than the cut is already deep changes nothing
        # (a smooth cut reaches its blend beyond the cutter: the block's bound texel holds it in w)
        tests = em.bounds and any(k.bound_tested for k in rest)
        widen = f" - {em.N(fn.bound_texel)}.w" if tests and fn.blends else ""
        for k in rest:
            bit = em.slot_of(k)
            inner = em.open_guard(bit, indent)
            tested = em.bounds and k.bound_tested
            if tested:
                em.line(f"if ({em.bound_distance(point, k.bound_texel)}{widen} < -{em.dist(acc)}) {{", inner)
            v = _emit_node(em, k, point, inner + tested)
            em.line(f"{acc} = {template.format(a=acc, b=v, **params)};", inner + tested)
            if tested:
                em.line("}", inner)
            em.close_guard(bit, inner)
        return acc
    if cat == DOMAIN:
        local = em.var("p")
        em.line(f"vec3 {local} = {em.xf(point, fn, str(fn.base))};", indent)
        fac = em.factor(fn, str(fn.base))
        if any(fn.reach):
            inner = _emit_repeat_reach(em, fn, local, params, indent)
        else:
            q = em.var("p")
            em.line(f"vec3 {q} = {fn.spec.glsl.format(p=local, **params)};", indent)
            inner = _emit_union(em, fn.union_plan, q, indent)
        d = f"{em.dist(inner)}{fac}"
        if fn.spec.warp:
            swizzle = "".join("xyz"[i] for i in fn.spec.warp_axes)
            d = f"opWarpBound({d}, {local}.{swizzle}, {em.N(fn.extra_texel)})"
        v = em.var("d")
        if em.material:
            em.line(f"SdfM {v} = SdfM({d}, {inner}.m);", indent)
        else:
            em.line(f"float {v} = {d};", indent)
        return v
    if cat == MODIFIER:
        if fn.spec.has_space:        # a modifier with a frame of its own (flutes): operands in that frame
            q = em.var("p")
            em.line(f"vec3 {q} = {em.xf(point, fn, str(fn.base))};", indent)
            inner = _emit_union(em, fn.union_plan, q, indent)
            fac = em.factor(fn, str(fn.base))
        else:
            q, fac = point, ""
            inner = _emit_union(em, fn.union_plan, point, indent)
        v = em.var("d")
        expr = fn.spec.glsl.format(d=em.dist(inner), p=q, **params) + fac
        if em.material:
            em.line(f"SdfM {v} = SdfM({expr}, {inner}.m);", indent)
        else:
            em.line(f"float {v} = {expr};", indent)
        return v
    raise AssertionError(cat)


def _emit_repeat_reach(em: _Emitter, fn: FlatNode, local: str, params: dict, indent: int) -> str:
    """A repetition whose operands cross their cell: the nearest cell and its neighbours out to
    the reach, and the bound on all cells beyond (kept in the node's extra texel)."""
    acc = em.var("r")
    kx, ky, kz = fn.reach
    em.line(f"{em.vtype} {acc} = {em.empty};", indent)
    cell = em.var("k")
    nx, ny, nz = 2 * kx + 1, 2 * ky + 1, 2 * kz + 1
    em.line(f"int {cell} = 0;", indent)
    em.line("do {   // the cells out to the reach (tested at the end of the body)", indent)
    off = f"vec3(float({cell} % {nx} - {kx}), float(({cell} / {nx}) % {ny} - {ky}), float({cell} / {nx * ny} - {kz}))"
    q = em.var("p")
    em.line(f"vec3 {q} = opRepeatCell({local}, {params['spacing']}, {params['count']}, {off});", indent + 1)
    em.line("ITERS(1);", indent + 1)
    inner = _emit_union(em, fn.union_plan, q, indent + 1)
    em.line(f"{acc} = {em.union(acc, inner)};", indent + 1)
    em.line(f"}} while (++{cell} < {nx * ny * nz});", indent)
    # the cells beyond the reach: at least the cell bound away, and inside the repetition's own bound
    beyond = f"max({em.N(fn.extra_texel)}.x, {em.bound_distance(local, fn.extra_texel + 1)})"
    if em.material:
        em.line(f"{acc}.d = min({acc}.d, {beyond});", indent)
    else:
        em.line(f"{acc} = min({acc}, {beyond});", indent)
    return acc


def generate_function(flat: FlatScene, variant: str, bounds: bool = False,
                      cull: CullPlan | None = None) -> tuple[str, dict[int, int]]:
    """The variant's GLSL and the node texels it reads at fixed offsets (with the slot reading them)."""
    em = _Emitter(variant, flat, bounds, cull)
    ret = "SdfM" if em.material else "float"
    live = flat.live_roots
    result = _emit_union(em, flat.root_plan, "p", 1) if live else em.empty
    body = "\n".join(em.lines)
    return f"{ret} {variant}(vec3 p) {{\n{body}\n    return {result};\n}}\n", dict(em.texels)


def _merge_owners(maps) -> dict[int, int]:
    out: dict[int, int] = {}
    for m in maps:
        for t, owner in m.items():
            out[t] = owner if out.get(t, owner) == owner else -1
    return out


def node_source(texels: dict[int, int]) -> str:
    """The node texels a program reads at fixed offsets, N<texel>. With PRELOAD_NODES (software
    rasterisers, where a uniform read costs far more than the arithmetic it feeds: see README)
    they are globals that loadNodes(mask) reads once per invocation, those of a slot only when the
    mask holds it (again for the slots a later mask adds); otherwise names for the reads."""
    by_owner: dict[int, list[int]] = {}
    for t in sorted(texels):
        by_owner.setdefault(texels[t], []).append(t)
    decl = "".join(f"vec4 N{t};\n" for t in sorted(texels))
    names = "".join(f"#define N{t} D({t})\n" for t in sorted(texels))
    body = ["    if (!gNodesLoaded) {"] + [f"        N{t} = D({t});" for t in by_owner.get(-1, ())] + ["    }"]
    body.append("    uvec4 need = m & ~gSlotsLoaded;")
    for owner in sorted(o for o in by_owner if o >= 0):
        body.append(f"    if (SLOT_IN(need, {owner})) {{")
        body += [f"        N{t} = D({t});" for t in by_owner[owner]]
        body.append("    }")
    body += ["    gNodesLoaded = true;", "    gSlotsLoaded |= m;"]
    load = "\n".join(body)
    return (f"#if PRELOAD_NODES\n{decl}bool gNodesLoaded = false;\nuvec4 gSlotsLoaded = uvec4(0u);\n"
            f"void loadNodes(uvec4 m) {{\n{load}\n}}\n#else\n{names}void loadNodes(uvec4 m) {{}}\n#endif\n")


@dataclass
class GeneratedScene:
    """The generated GLSL of one scene structure and everything needed to pack its data."""

    flat: FlatScene
    functions: dict[str, str]
    defines: dict[str, int]
    topology: str
    includes: str
    light_base: int
    texels: int
    kinds_used: tuple[str, ...] = field(default=())
    preload: dict[str, dict[int, int]] = field(default_factory=dict)   # variant -> node texels it reads
    cull: CullPlan | None = None
    cull_base: int = 0                   # first texel of the slots' boxes (after the lights)
    loop_iterations: int = 0             # at most this many loop iterations per map() evaluation
    virtual: dict = field(default_factory=dict)   # generated files the program includes (custom code)

    instanced = False

    def source(self, variants=("map", "mapMat"), ray_mode: ListMode = ListMode.ALL,
               sec_mode: ListMode = ListMode.ALL) -> str:
        """The map functions a pass reads; a written program's primary rays read map() too (an
        instanced one's mapRay() may read the tile's lists: core/instanced.py)."""
        nodes = node_source(_merge_owners(self.preload.get(v, {}) for v in variants))
        return (self.includes + nodes + "\n".join(self.functions[v] for v in variants) + self.functions["cull"]
                + "#define mapRay map\n")

    def pack(self, scene: Scene, inflation: dict[int, float] | None = None) -> np.ndarray:
        """(rows, DATA_WIDTH, 4) float32 texture data: nodes, then lights, then the slots' boxes."""
        nodes = pack_nodes(self.flat, inflation)
        lights = pack_lights(scene)
        total = self.texels
        rows = max(1, -(-total // DATA_WIDTH))
        data = np.zeros((rows * DATA_WIDTH, 4), dtype=np.float32)
        data[:len(nodes)] = nodes[:self.flat.data_texels] if self.flat.data_texels else 0.0
        data[self.light_base:self.light_base + len(lights)] = lights
        if self.cull is not None and self.cull.slots:
            boxes = pack_boxes(self.flat, self.cull)
            data[self.cull_base:self.cull_base + len(boxes)] = boxes
        return data.reshape(rows, DATA_WIDTH, 4)


def structure_defines(scene: Scene, checker: bool | None = None) -> dict[str, int]:
    """Compile-time switches derived from the scene's features (not from its values); `checker`:
    whether any node has a checker, when the caller knows (saves a walk over every node)."""
    lights = scene.lights
    types = {li.type for li in lights}
    r = scene.render
    shadows = r.shadows and any(li.cast_shadows for li in lights)
    flat_materials = (not checker) if checker is not None else all(not n.material.has_checker for n in scene.walk())
    return {
        "NUM_LIGHTS": len(lights),
        "HAS_SUN": int("SUN" in types),
        "HAS_POINT": int("POINT" in types),
        "HAS_SPOT": int("SPOT" in types),
        "HAS_AREA": int("AREA" in types),
        "SHADOWS": int(shadows),
        "AO": int(r.ambient_occlusion),
        "FOG": int(r.fog_density > 0.0),
        "CHECKER": int(not flat_materials),
    }


def generate(scene: Scene, bounds: bool = False, general_frames: frozenset[str] = frozenset(),
             reshaped: frozenset[str] = frozenset()) -> GeneratedScene:
    """The scene's GLSL; `bounds` also skips subtrees and cutters by their bounding volumes (large
    groups of same-kind primitives always run over bounded clusters); `general_frames` as for
    flatten()."""
    flat = flatten(scene, general_frames, reshaped=reshaped)
    libs = ["lib/cull.glsl", "lib/bounds.glsl"] + sorted({fn.spec.lib for fn in flat.nodes} - {"lib/sdf.glsl"})
    includes = "".join(f'#include "{lib}"\n' for lib in libs)
    cull = cull_plan(flat)
    generated = {v: generate_function(flat, v, bounds, cull) for v in MAP_VARIANTS}
    functions = {v: src for v, (src, _) in generated.items()}
    preload = {v: texels for v, (_, texels) in generated.items()}
    light_base = flat.data_texels
    cull_base = light_base + LIGHT_TEXELS * len(scene.lights)
    texels = cull_base + cull.box_texels
    functions["cull"] = cull_source(cull, cull_base)
    # a field that jumps (a kind that is not continuous, a repetition's bound beyond its reach, the
    # bounds' stand-ins) needs the guarded form of the soft shadows' estimate
    continuous = not bounds and all(fn.spec.continuous and not any(fn.reach) for fn in flat.nodes)
    defines = {**LAYOUT, "DATA_WIDTH": DATA_WIDTH, "LIGHT_BASE": light_base, "LIGHT_TEXELS": LIGHT_TEXELS,
               "CULL_SLOTS": len(cull.slots), "FIELD_CONTINUOUS": int(continuous), **structure_defines(scene)}
    virtual = custom_files(flat)
    h = hashlib.sha1(includes.encode())
    for name in sorted(virtual):
        h.update(virtual[name].encode())
    for v in (*MAP_VARIANTS, "cull"):
        h.update(functions[v].encode())
    h.update(repr(sorted(defines.items())).encode())
    kinds_used = tuple(sorted({fn.spec.name for fn in flat.nodes}))
    return GeneratedScene(flat=flat, functions=functions, defines=defines, topology=h.hexdigest()[:16],
                          includes=includes, light_base=light_base, texels=texels, kinds_used=kinds_used,
                          preload=preload, cull=cull, cull_base=cull_base,
                          loop_iterations=loop_iterations(flat), virtual=virtual)


def custom_files(flat: FlatScene) -> dict[str, str]:
    """The shader loader's files for the scene's custom functions (none without one)."""
    from .customglsl import virtual_files
    return virtual_files(flat.custom) if flat.custom else {}


def loop_iterations(flat: FlatScene) -> int:
    """At most how many loop iterations one evaluation of the written map() runs (its loops over
    same-kind members and their clusters, a repetition's cells, a terrain's octaves): with the steps
    of a pass it says whether an invocation can reach llvmpipe's loop cap (renderer: ITER_GUARD)."""
    grouped = {m.index: g for g in flat.groups.values() for m in g.members}
    seen: set[int] = set()

    def node(fn: FlatNode) -> int:
        g = grouped.get(fn.index)
        if g is not None:
            if g.members[0].index in seen:
                return 0
            seen.add(g.members[0].index)
            return len(g.members) + g.clusters + sum(node_own(m) for m in g.members)
        return node_own(fn) + sum(node(c) for c in fn.live_children) * _cells(fn)

    def node_own(fn: FlatNode) -> int:
        return int(max(fn.param_values.get("octaves", 0), 0)) if fn.category == PRIMITIVE else 0

    def _cells(fn: FlatNode) -> int:
        kx, ky, kz = fn.reach
        return (2 * kx + 1) * (2 * ky + 1) * (2 * kz + 1)
    return sum(node(r) for r in flat.live_roots)
