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

from .catalog import COMBINE, DOMAIN, MODIFIER, PRIMITIVE
from .flatten import (BOUND_TEXELS, DATA_WIDTH, LAYOUT, LIGHT_TEXELS, LOOP_MIN, FlatNode, FlatScene, Group, flatten,
                      pack_nodes)
from .lights import pack_lights
from .scene import Scene

# a bound is tested before every subtree of at least this many primitives. Measured on
# llvmpipe (README): 1 gives 3x fewer primitive evaluations on Sponza and Columns, and
# still costs frame time there, as a masked SIMD branch saves nothing unless all lanes skip
BOUND_MIN_PRIMITIVES = 1
MAP_VARIANTS = ("map", "mapMat", "mapPre")


class _Emitter:
    def __init__(self, variant: str, flat: FlatScene, bounds: bool = False):
        self.variant = variant
        self.flat = flat
        self.bounds = bounds
        self.lines: list[str] = []
        self.n = 0
        self.material = variant == "mapMat"
        self.inflated = variant == "mapPre"
        self.texels: set[int] = set()      # node texels read at fixed offsets (preloaded, see node_source)

    def var(self, prefix: str) -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def line(self, s: str, indent: int = 1):
        self.lines.append("    " * indent + s)

    # -- expressions
    def N(self, texel: int) -> str:
        """A node texel at a fixed offset: a name that is either a preloaded global or a data read."""
        self.texels.add(texel)
        return f"N{texel}"

    def D(self, base_expr: str, offset: int) -> str:
        return f"D({base_expr} + {offset})" if not base_expr.isdigit() else self.N(int(base_expr) + offset)

    def xf(self, point: str, base_expr: str) -> str:
        if not base_expr.isdigit():
            return f"xf({point}, {base_expr})"
        b = int(base_expr) + LAYOUT["NODE_XFORM"]
        return f"xfRows({point}, {self.N(b)}, {self.N(b + 1)}, {self.N(b + 2)})"

    def bound_distance(self, point: str, texel) -> str:
        if isinstance(texel, int):
            return f"boundDistanceRows({point}, {self.N(texel)}, {self.N(texel + 1)})"
        return f"boundDistance({point}, {texel})"

    def material_of(self, base_expr: str, q: str) -> str:
        if not base_expr.isdigit():
            return f"nodeMaterial({base_expr}, {q})"
        b = int(base_expr) + LAYOUT["NODE_MAT"]
        return f"nodeMaterialRows({self.N(b)}, {self.N(b + 1)}, {q})"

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
        return "SdfM(1e30, vec4(0.0))" if self.material else "1e30"

    def union(self, a: str, b: str) -> str:
        return f"opUnionM({a}, {b})" if self.material else f"min({a}, {b})"

    def dist(self, v: str) -> str:
        return f"{v}.d" if self.material else v


def _primitive_value(em: _Emitter, fn: FlatNode, parent_point: str, base_expr: str, q: str) -> tuple[str, str]:
    """Statement computing q and the expression of the primitive's value."""
    fac = em.D(base_expr, LAYOUT["NODE_FACTOR"])
    xform = em.xf(parent_point, base_expr)
    if em.inflated:
        stmt = f"vec3 {q} = {xform} * {fac}.z;"
        d = f"{em.prim_call(fn, q, base_expr)} * ({fac}.x * {fac}.y)"
    else:
        stmt = f"vec3 {q} = {xform};"
        d = f"{em.prim_call(fn, q, base_expr)} * {fac}.x"
    if em.material:
        return stmt, f"SdfM({d}, {em.material_of(base_expr, q)})"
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
    if clustered:
        em.line(f"for (int c = 0; c < {g.clusters}; c++) {{  // {n} x {kind} in clusters of {g.cluster_size}",
                indent)
        em.line(f"if (boundDistance({point}, {g.cluster_base} + {BOUND_TEXELS} * c) >= {em.dist(acc)}) continue;",
                indent + 1)
        em.line(f"for (int i = c * {g.cluster_size}; i < min({n}, (c + 1) * {g.cluster_size}); i++) {{", indent + 1)
        inner = indent + 2
    else:
        em.line(f"for (int i = 0; i < {n}; i++) {{  // {n} x {kind}", indent)
        inner = indent + 1
    em.line(f"int b = {g.base} + i * {g.stride};", inner)
    if clustered or em.bounds:
        em.line(f"if (boundDistance({point}, b + {bound_off}) >= {em.dist(acc)}) continue;", inner)
    stmt, value = _primitive_value(em, g.members[0], point, "b", "q")
    em.line(stmt, inner)
    em.line("PRIM_COUNT();", inner)
    em.line(f"{acc} = {em.union(acc, value)};", inner)
    if clustered:
        em.line("}", indent + 1)
    em.line("}", indent)
    return acc


def _emit_union_of(em: _Emitter, kids: list[FlatNode], point: str, indent: int, union_like: bool) -> list[str]:
    """Emit kids; returns the value variables (grouped runs already folded). Union-like kids
    accumulate into one running value, so that bounds can skip what cannot be nearer."""
    if not union_like:
        return [_emit_node(em, k, point, indent) for k in kids]
    groups = [em.flat.groups[k.index] for k in kids if k.index in em.flat.groups]
    grouped = {m.index for g in groups for m in g.members}
    rest = [k for k in kids if k.index not in grouped]
    if not em.bounds:
        values = [_emit_group(em, g, point, indent) for g in groups]
        return values + [_emit_node(em, k, point, indent) for k in rest]
    # (a group's clusters need the running minimum of its union: with bounds, it is shared)
    acc = em.var("u")
    em.line(f"{em.vtype} {acc} = {em.empty};", indent)
    for g in groups:
        _emit_group(em, g, point, indent, acc)
    for i, k in enumerate(rest):
        if k.bound is None or (i == 0 and not groups) or primitive_count(k) < BOUND_MIN_PRIMITIVES:
            v = _emit_node(em, k, point, indent)
            em.line(f"{acc} = {em.union(acc, v)};", indent)
            continue
        bd = em.var("bd")
        v = em.var("s")
        em.line(f"float {bd} = {em.bound_distance(point, k.bound_texel)};", indent)
        em.line(f"{em.vtype} {v} = {'SdfM(' + bd + ', vec4(0.0))' if em.material else bd};", indent)
        em.line(f"if ({bd} < {em.dist(acc)}) {{", indent)
        inner = _emit_node(em, k, point, indent + 1)
        em.line(f"{v} = {inner};", indent + 1)
        em.line("}", indent)
        em.line(f"{acc} = {em.union(acc, v)};", indent)
    return [acc]


def _fold_union(em: _Emitter, values: list[str], indent: int) -> str:
    if len(values) == 1:
        return values[0]
    acc = em.var("u")
    em.line(f"{em.vtype} {acc} = {values[0]};", indent)
    for v in values[1:]:
        em.line(f"{acc} = {em.union(acc, v)};", indent)
    return acc


def _emit_node(em: _Emitter, fn: FlatNode, point: str, indent: int) -> str:
    live = fn.live_children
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
        template = fn.spec.glsl_material if em.material else fn.spec.glsl
        if em.bounds and fn.spec.name in ("subtraction", "smooth_subtraction") and len(live) > 1:
            # a cutter whose bound lies farther than the cut is already deep changes nothing
            acc = em.var("c")
            em.line(f"{em.vtype} {acc} = {_emit_node(em, live[0], point, indent)};", indent)
            widen = f" - {params['k']}" if fn.spec.name == "smooth_subtraction" else ""
            for k in live[1:]:
                if primitive_count(k) < BOUND_MIN_PRIMITIVES:
                    v = _emit_node(em, k, point, indent)
                    em.line(f"{acc} = {template.format(a=acc, b=v, **params)};", indent)
                    continue
                em.line(f"if ({em.bound_distance(point, k.bound_texel)}{widen} < -{em.dist(acc)}) {{", indent)
                v = _emit_node(em, k, point, indent + 1)
                em.line(f"{acc} = {template.format(a=acc, b=v, **params)};", indent + 1)
                em.line("}", indent)
            return acc
        values = (_emit_union_of(em, live, point, indent, fn.spec.name == "union"))
        acc = em.var("c")
        em.line(f"{em.vtype} {acc} = {values[0]};", indent)
        for v in values[1:]:
            em.line(f"{acc} = {template.format(a=acc, b=v, **params)};", indent)
        return acc
    if cat == DOMAIN:
        local = em.var("p")
        em.line(f"vec3 {local} = {em.xf(point, str(fn.base))};", indent)
        fac = f"{em.D(str(fn.base), LAYOUT['NODE_FACTOR'])}.x"
        if any(fn.reach):
            inner = _emit_repeat_reach(em, fn, local, params, indent)
        else:
            q = em.var("p")
            em.line(f"vec3 {q} = {fn.spec.glsl.format(p=local, **params)};", indent)
            inner = _fold_union(em, _emit_union_of(em, live, q, indent, True), indent)
        d = f"{em.dist(inner)} * {fac}"
        if fn.spec.warp:
            swizzle = "".join("xyz"[i] for i in fn.spec.warp_axes)
            d = f"opWarpBound({d}, {local}.{swizzle}, {em.N(fn.warp_texel)})"
        v = em.var("d")
        if em.material:
            em.line(f"SdfM {v} = SdfM({d}, {inner}.m);", indent)
        else:
            em.line(f"float {v} = {d};", indent)
        return v
    if cat == MODIFIER:
        if fn.spec.has_space:        # a modifier with a frame of its own (flutes): operands in that frame
            q = em.var("p")
            em.line(f"vec3 {q} = {em.xf(point, str(fn.base))};", indent)
            inner = _fold_union(em, _emit_union_of(em, live, q, indent, True), indent)
            fac = f" * {em.D(str(fn.base), LAYOUT['NODE_FACTOR'])}.x"
        else:
            q, fac = point, ""
            inner = _fold_union(em, _emit_union_of(em, live, point, indent, True), indent)
        v = em.var("d")
        expr = fn.spec.glsl.format(d=em.dist(inner), p=q, **params) + fac
        if em.material:
            em.line(f"SdfM {v} = SdfM({expr}, {inner}.m);", indent)
        else:
            em.line(f"float {v} = {expr};", indent)
        return v
    raise AssertionError(cat)


def primitive_count(fn: FlatNode) -> int:
    """Primitives evaluated for one evaluation of the subtree (a repetition's reach multiplies)."""
    if fn.category == PRIMITIVE:
        return 1
    n = sum(primitive_count(c) for c in fn.live_children)
    if any(fn.reach):
        n *= (2 * fn.reach[0] + 1) * (2 * fn.reach[1] + 1) * (2 * fn.reach[2] + 1)
    return n


def _emit_repeat_reach(em: _Emitter, fn: FlatNode, local: str, params: dict, indent: int) -> str:
    """A repetition whose operands cross their cell: the nearest cell and its neighbours out to
    the reach, and the bound on all cells beyond (kept in the node's extra texel)."""
    acc = em.var("r")
    kx, ky, kz = fn.reach
    em.line(f"{em.vtype} {acc} = {em.empty};", indent)
    em.line(f"for (int ox = -{kx}; ox <= {kx}; ox++) for (int oy = -{ky}; oy <= {ky}; oy++) "
            f"for (int oz = -{kz}; oz <= {kz}; oz++) {{", indent)
    q = em.var("p")
    em.line(f"vec3 {q} = opRepeatCell({local}, {params['spacing']}, {params['count']}, vec3(ox, oy, oz));", indent + 1)
    inner = _fold_union(em, _emit_union_of(em, fn.live_children, q, indent + 1, True), indent + 1)
    em.line(f"{acc} = {em.union(acc, inner)};", indent + 1)
    em.line("}", indent)
    # the cells beyond the reach: at least the cell bound away, and inside the repetition's own bound
    beyond = f"max({em.N(fn.extra_texel)}.x, {em.bound_distance(local, fn.extra_texel + 1)})"
    if em.material:
        em.line(f"{acc}.d = min({acc}.d, {beyond});", indent)
    else:
        em.line(f"{acc} = min({acc}, {beyond});", indent)
    return acc


def generate_function(flat: FlatScene, variant: str, bounds: bool = False) -> tuple[str, tuple[int, ...]]:
    """The variant's GLSL and the node texels it reads at fixed offsets."""
    em = _Emitter(variant, flat, bounds)
    ret = "SdfM" if em.material else "float"
    live = flat.live_roots
    if live:
        values = _emit_union_of(em, live, "p", 1, True)
        result = _fold_union(em, values, 1)
    else:
        result = em.empty
    body = "\n".join(em.lines)
    return f"{ret} {variant}(vec3 p) {{\n{body}\n    return {result};\n}}\n", tuple(sorted(em.texels))


def node_source(texels) -> str:
    """The node texels a program reads at fixed offsets, N<texel>. With PRELOAD_NODES (software
    rasterisers, where a uniform read costs far more than the arithmetic it feeds: see README)
    they are globals loaded once per invocation by loadNodes(); otherwise names for the reads."""
    texels = sorted(set(texels))
    decl = "".join(f"vec4 N{t};\n" for t in texels)
    load = "".join(f"    N{t} = D({t});\n" for t in texels)
    names = "".join(f"#define N{t} D({t})\n" for t in texels)
    return (f"#if PRELOAD_NODES\n{decl}void loadNodes() {{\n{load}}}\n#else\n{names}"
            f"void loadNodes() {{}}\n#endif\n")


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
    preload: dict[str, tuple[int, ...]] = field(default_factory=dict)   # variant -> node texels it reads

    def source(self, variants=("map", "mapMat")) -> str:
        nodes = node_source(t for v in variants for t in self.preload.get(v, ()))
        return self.includes + nodes + "\n".join(self.functions[v] for v in variants)

    def pack(self, scene: Scene, inflation: dict[int, float] | None = None) -> np.ndarray:
        """(rows, DATA_WIDTH, 4) float32 texture data: nodes, then lights."""
        nodes = pack_nodes(self.flat, inflation)
        lights = pack_lights(scene)
        total = self.texels
        rows = max(1, -(-total // DATA_WIDTH))
        data = np.zeros((rows * DATA_WIDTH, 4), dtype=np.float32)
        data[:len(nodes)] = nodes[:self.flat.data_texels] if self.flat.data_texels else 0.0
        data[self.light_base:self.light_base + len(lights)] = lights
        return data.reshape(rows, DATA_WIDTH, 4)


def structure_defines(scene: Scene) -> dict[str, int]:
    """Compile-time switches derived from the scene's features (not from its values)."""
    lights = scene.lights
    types = {li.type for li in lights}
    r = scene.render
    shadows = r.shadows and any(li.cast_shadows for li in lights)
    flat_materials = all(not n.material.has_checker for n in scene.walk())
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


def generate(scene: Scene, bounds: bool = False) -> GeneratedScene:
    """The scene's GLSL; `bounds` also skips subtrees and cutters by their bounding volumes (large
    groups of same-kind primitives always run over bounded clusters)."""
    flat = flatten(scene)
    libs = ["lib/bounds.glsl"] + sorted({fn.spec.lib for fn in flat.nodes} - {"lib/sdf.glsl"}
                                        | ({"lib/repeat.glsl"} if any(any(fn.reach) for fn in flat.nodes)
                                           else set()))
    includes = "".join(f'#include "{lib}"\n' for lib in libs)
    generated = {v: generate_function(flat, v, bounds) for v in MAP_VARIANTS}
    functions = {v: src for v, (src, _) in generated.items()}
    preload = {v: texels for v, (_, texels) in generated.items()}
    light_base = flat.data_texels
    texels = light_base + LIGHT_TEXELS * len(scene.lights)
    defines = {**LAYOUT, "DATA_WIDTH": DATA_WIDTH, "LIGHT_BASE": light_base, "LIGHT_TEXELS": LIGHT_TEXELS,
               **structure_defines(scene)}
    h = hashlib.sha1(includes.encode())
    for v in MAP_VARIANTS:
        h.update(functions[v].encode())
    h.update(repr(sorted(defines.items())).encode())
    kinds_used = tuple(sorted({fn.spec.name for fn in flat.nodes}))
    return GeneratedScene(flat=flat, functions=functions, defines=defines, topology=h.hexdigest()[:16],
                          includes=includes, light_base=light_base, texels=texels, kinds_used=kinds_used,
                          preload=preload)
