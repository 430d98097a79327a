"""Flatten a scene tree for evaluation: composite transforms, distance factors, bounds, layout.

Shared by the GLSL generator and the numpy reference evaluator, so both evaluate the
same field. A node with its own frame (primitives, domain operators) evaluates the
point in that frame: `q = inverse(composite) * p`, where the composite is the node's
transform relative to its nearest framed ancestor (combination operators and distance
modifiers pass the point through, so their transforms only place their children). The
node's distance is multiplied by its *distance factor*: the smallest singular value of
the composite (a correct bound under non-uniform scale) times the catalog's step factor
(1/L for a node whose field is steeper than 1).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from . import catalog
from .catalog import COMBINE, DOMAIN, MODIFIER, PRIMITIVE, NodeKind
from .bounds import Aabb, expand, transform_aabb, union_bounds
from .constants import FAR
from .errors import SceneError
from .mathutil import affine_inverse, singular_values
from .scene import Node, Scene

# Texel layout of a node's block in the data texture (one texel = 4 floats). The GLSL
# side receives these as defines, so the two never disagree.
LAYOUT = {
    "NODE_XFORM": 0,      # 3 texels: rows of the inverse composite (3x4 affine)
    "NODE_FACTOR": 3,     # x: distance factor, y: pre-pass inflation s, z: 1/s
    "NODE_MAT": 4,        # primitives: rgb colour + roughness; then checker rgb + size
}
FRAME_TEXELS = 4          # transform rows + factor texel
TRANSLATION_FRAME_TEXELS = 2   # a frame that only translates: translation + factor, then the factor texel
MATERIAL_TEXELS = 2
# last in every block: the bound's centre and half extents (in the parent's frame; unbounded: FAR), the
# centre's w the node's blend (FlatNode.blend: how far the cut test of a smooth cut widens its cutters' bounds)
BOUND_TEXELS = 2
# a bound is tested before every subtree of at least this many primitives. Measured on
# llvmpipe (README): 1 gives 3x fewer primitive evaluations on Sponza and Columns, and
# still costs frame time there, as a masked SIMD branch saves nothing unless all lanes skip
BOUND_MIN_PRIMITIVES = 1
_EYE3 = np.eye(3)
DEGENERATE_SCALE = 1e-12
# A frame scaled unevenly, of a kind that cannot take the scale into its parameters (catalog's
# absorb_scale), is traced with its field times the smallest factor: a bound, but one that falls R
# times below the distance beside the flattened solid, whose hit test then fires in the air around
# it (a halo). Up to this ratio of the largest to the smallest factor every method draws the same
# image; beyond it culling cuts the halo off at the bound's tiles and the methods disagree (at 1e8 a
# squashed ball became an infinite plane), and an ellipsoid's own estimate (what a sphere scaled
# unevenly becomes) draws a halo of its own: such a frame, and an ellipsoid that long, is refused
# (python -m addon scale-ratio measures it: docs/scale_ratio.md).
MAX_SCALE_RATIO = 100.0
# Warps steeper than their kind's max_slope are refused (studies/warp_rates.py turns it off to render past it).
WARP_SLOPE_CHECK = True
LIGHT_TEXELS = 4
DATA_WIDTH = 1024         # texels per row of the data texture


@dataclass
class FlatNode:
    index: int
    node: Node
    spec: NodeKind
    world: np.ndarray
    composite: np.ndarray | None          # framed nodes: transform relative to the framed ancestor
    inv_composite: np.ndarray | None
    dist_factor: float
    children: list["FlatNode"] = field(default_factory=list)
    bound: Aabb | None = None             # in the framed ancestor's coordinates; None: unbounded
    local_bound: Aabb | None = None       # framed nodes: in their own frame (before the composite)
    warp_values: tuple | None = None      # warps: the cylinder their step factor holds in
    reach: tuple[int, int, int] = (0, 0, 0)   # repeat: neighbouring cells evaluated per axis
    cell_bound: float = FAR               # repeat: a bound on every cell beyond the reach
    tightness: float = 1.0                # a lower bound on field / distance over the subtree (<= 1)
    scale_range: tuple[float, float] = (1.0, 1.0)   # framed nodes: the composite's (min, max) singular value
    cluster: tuple[int, int] | None = None   # a member of a loop: (its group's first member, its cluster)
    # structure that lets the generated code read and compute less (a change of it recompiles):
    translation_only: bool = False        # the frame only translates: q = p + t (one texel, no rotation)
    # primitives whose axis-aligned scale was taken out of the frame into their parameters
    # (catalog's absorb_scale): the factors, and the parameters it gives
    absorbed_scale: np.ndarray | None = None
    params: dict | None = None
    checker: bool = False                 # a primitive whose material has a checker (a second texel)
    base: int = -1                        # first texel of the node's block
    param_texels: dict[str, tuple[int, str]] = field(default_factory=dict)  # name -> (texel, swizzle)
    shape_signature: str = ""             # core/shapes.py signature(), once computed
    operands: "OperandTree | None" = None   # many operands: their bounds, tightness and liveness in a tree
    grid: object = None                   # sampled kinds: the core.grids.DistanceGrid they sample
    blend_reach: float = 0.0              # how far outside its surface the operators above read its field
    atlas_offset: tuple = (0, 0, 0)       # and its first texel in the scene's atlas
    custom: object = None                 # a custom kind's parsed function (core.customglsl)
    custom_index: int = 0                 # and its index among the scene's distinct functions
    # the bound policy (map() with bounds skips what cannot be nearer), decided once here for the
    # generated code and the numpy reference alike:
    blend: float = 0.0                    # a blending combination: its kind's bound_grow, how far its fold
                                          # reaches beyond its operands' fields (field units); 0: sharp
    bound_tested: bool = False            # with bounds, map() tests the node's bound before it evaluates it
    union_plan: "UnionPlan | None" = None   # operators that union their operands: how map() evaluates that

    @property
    def blends(self) -> bool:
        """A combination whose fold lowers the field near its operands (smooth union, smooth subtraction):
        a cutter's bound is tested widened by `blend`, and culling and the tile lists widen its
        members' boxes by it."""
        return self.category == COMBINE and self.spec.bound_grow is not None

    @property
    def param_values(self) -> dict:
        """The parameters the node is evaluated with: its own, or those with its scale absorbed."""
        return self.params if self.params is not None else self.node.param_dict

    @property
    def category(self) -> str:
        return self.spec.category

    @property
    def is_empty(self) -> bool:
        """Operators without operands, and nodes scaled to nothing, contribute nothing to the field."""
        if self.degenerate:
            return True
        if self.operands is not None:
            return self.operands.live == 0
        return self.category != PRIMITIVE and all(c.is_empty for c in self.children)

    @property
    def degenerate(self) -> bool:
        """A frame whose scale is zero along some axis flattens everything in it to nothing."""
        return self.composite is not None and self.scale_range[0] < DEGENERATE_SCALE

    @property
    def live_children(self) -> list["FlatNode"]:
        return [c for c in self.children if not c.is_empty]

    @property
    def frame_texels(self) -> int:
        if not self.spec.has_space:
            return 0
        return TRANSLATION_FRAME_TEXELS if self.translation_only else FRAME_TEXELS

    @property
    def factor_texel(self) -> int:
        """x: distance factor, y: pre-pass inflation s, z: 1/s (the layout's NODE_FACTOR)."""
        return self.base + self.frame_texels - 1

    @property
    def unit_factor(self) -> bool:
        """The distance factor is 1 whatever the values: a translated frame of a kind with no step factor."""
        return self.translation_only and self.spec.lipschitz is None

    @property
    def material_texels(self) -> int:
        if self.category != PRIMITIVE:
            return 0
        return MATERIAL_TEXELS if self.checker else 1

    @property
    def material_texel(self) -> int:
        return self.base + self.frame_texels

    @property
    def param_offset(self) -> int:
        return self.frame_texels + self.material_texels

    @property
    def texel_count(self) -> int:
        return self.param_offset + param_texel_count(self.spec) + self.spec.extra_texels + BOUND_TEXELS

    @property
    def bound_texel(self) -> int:
        return self.base + self.texel_count - BOUND_TEXELS

    @property
    def extra_texel(self) -> int:
        """Derived data of a node (a warp's cylinder, a repetition's bound beyond its reach)."""
        return self.base + self.param_offset + param_texel_count(self.spec)


OPERAND_TREE_MIN = 64      # operators with this many operands keep them in an OperandTree


class OperandTree:
    """The union of many operands' bounds, their smallest tightness and how many are live, in a
    segment tree: a moved operand updates O(log n) nodes, so moving one of 10,000 members of a union
    does not go through the other 9,999 (the union's bound, the scene's)."""

    def __init__(self, children: list):
        n = len(children)
        size = 1
        while size < n:
            size *= 2
        self.size = size
        self.lo = np.full((2 * size, 3), np.inf)
        self.hi = np.full((2 * size, 3), -np.inf)
        self.tight = np.ones(2 * size)
        self.unbounded = np.zeros(2 * size, dtype=np.int64)
        self.count = np.zeros(2 * size, dtype=np.int64)
        for i, c in enumerate(children):
            self._leaf(i, c)
        for k in range(size - 1, 0, -1):
            self._pull(k)

    def _leaf(self, i: int, c) -> None:
        k = self.size + i
        if c.is_empty:
            self.lo[k], self.hi[k], self.tight[k], self.unbounded[k], self.count[k] = np.inf, -np.inf, 1.0, 0, 0
            return
        self.count[k] = 1
        self.tight[k] = c.tightness
        if c.bound is None:
            self.lo[k], self.hi[k], self.unbounded[k] = np.inf, -np.inf, 1
        else:
            self.lo[k], self.hi[k], self.unbounded[k] = c.bound[0], c.bound[1], 0

    def _pull(self, k: int) -> None:
        a, b = 2 * k, 2 * k + 1
        self.lo[k] = np.minimum(self.lo[a], self.lo[b])
        self.hi[k] = np.maximum(self.hi[a], self.hi[b])
        self.tight[k] = min(self.tight[a], self.tight[b])
        self.unbounded[k] = self.unbounded[a] + self.unbounded[b]
        self.count[k] = self.count[a] + self.count[b]

    def update(self, i: int, c) -> None:
        self._leaf(i, c)
        k = (self.size + i) // 2
        while k >= 1:
            self._pull(k)
            k //= 2

    @property
    def live(self) -> int:
        return int(self.count[1])

    @property
    def tightness(self) -> float:
        return float(self.tight[1])

    def union(self):
        """The live operands' union bound (None: one of them is unbounded, or none is live)."""
        if self.unbounded[1] > 0 or self.count[1] == 0:
            return None
        return self.lo[1].copy(), self.hi[1].copy()


def _bounded_by_union(spec: NodeKind) -> bool:
    """Kinds whose bound and derived data depend on their operands' bounds only through their union:
    all but the subtractions (their first operand's) and the intersections (the common part)."""
    from .catalog import COMBINE, MEMBERS
    return spec.category != COMBINE or spec.operands == MEMBERS


def param_texel_count(spec: NodeKind) -> int:
    slots = param_slots(spec)
    return 1 + max(t for t, _ in slots.values()) if slots else 0


def param_slots(spec: NodeKind) -> dict[str, tuple[int, str]]:
    """Each parameter's texel (relative to the first parameter texel) and swizzle: vectors in the xyz
    of a texel each, scalars first in those texels' w, then four to a texel (a round box's size and
    radius are one read)."""
    slots: dict[str, tuple[int, str]] = {}
    vectors = [p for p in spec.packed_params if p.is_vector]
    scalars = [p for p in spec.packed_params if not p.is_vector]
    for t, p in enumerate(vectors):
        slots[p.name] = (t, "xyz")
    for t, p in zip(range(len(vectors)), scalars):
        slots[p.name] = (t, "w")
    for i, p in enumerate(scalars[len(vectors):]):
        slots[p.name] = (len(vectors) + i // 4, "xyzw"[i % 4])
    return slots


@dataclass
class Group:
    """A run of LOOP_MIN or more same-kind primitives under one union-like parent: laid out
    contiguously in a spatial (Morton) order and evaluated as one loop, in clusters of about
    sqrt(n) whose bounds (after the members' blocks) let the loop skip whole clusters."""
    members: list[FlatNode]
    cluster_size: int
    cluster_base: int = -1

    @property
    def base(self) -> int:
        return self.members[0].base

    @property
    def stride(self) -> int:
        return self.members[0].texel_count

    @property
    def clusters(self) -> int:
        return -(-len(self.members) // self.cluster_size)


@dataclass
class UnionPlan:
    """How map() evaluates the live operands of an operator that unions them (a plain union, a domain
    operator, a modifier; the scene's roots): the loops over its same-kind groups first, then the rest
    in order, each of those with its `bound_tested`. Decided once, by plan_bounds, for the generated
    code and the numpy reference to read."""
    groups: list[Group]
    rest: list[FlatNode]


@dataclass
class FlatScene:
    roots: list[FlatNode]
    nodes: list[FlatNode]                 # pre-order
    data_texels: int                      # texels used by nodes (lights follow)
    bound: Aabb | None                    # world bound of everything
    groups: dict[int, Group] = field(default_factory=dict)   # first member's index -> group
    instanced: bool = False               # laid out for an instanced program (flatten's `instanced`)
    atlas: object = None                  # the sampled kinds' grids in one texture (core.grids.Atlas)
    custom: tuple = ()                    # the distinct custom functions, in their index order
    root_plan: UnionPlan | None = None    # the roots' union, as FlatNode.union_plan

    @property
    def live_roots(self) -> list[FlatNode]:
        return [r for r in self.roots if not r.is_empty]


def flatten(scene: Scene, general_frames: frozenset[str] = frozenset(), instanced: bool = False,
            reshaped: frozenset[str] = frozenset()) -> FlatScene:
    """`general_frames`: names of nodes whose frame is read as a full transform even where it only
    translates (a renderer keeps the nodes it has seen rotated or scaled, so that an edit that
    rotates an empty compiles once, not on every return to no rotation). `instanced`: every node
    in the one layout per kind that an instanced program reads (a full frame, a checker texel;
    core/instanced.py lays the blocks out), instead of the written program's layout."""
    nodes: list[FlatNode] = []
    counter = itertools.count()

    def visit(node: Node, parent_world: np.ndarray, frame_inv: np.ndarray, reach: float = 0.0) -> FlatNode:
        spec = catalog.get(node.kind)
        world = parent_world @ node.transform.matrix()
        fn = FlatNode(index=next(counter), node=node, spec=spec, world=world,
                      composite=None, inv_composite=None, dist_factor=1.0, blend_reach=reach)
        nodes.append(fn)
        child_frame_inv = _frame(fn, frame_inv, reshaped)
        inner = reach + _grow(spec, node.param_dict)
        fn.children = [visit(c, world, child_frame_inv, inner) for c in node.children]
        if len(fn.children) >= OPERAND_TREE_MIN:
            fn.operands = OperandTree(fn.children)
        _bound_and_factor(fn, general_frames, instanced)
        return fn

    identity = np.eye(4)
    roots = [visit(n, identity, identity) for n in scene.objects]
    live = [r for r in roots if not r.is_empty]
    flat = FlatScene(roots=roots, nodes=nodes, data_texels=0, bound=union_bounds([r.bound for r in live]),
                     instanced=instanced)
    _plan_atlas(flat)
    _plan_custom(flat)
    if not instanced:
        layout(flat)
    else:
        plan_bounds(flat, tests=False)
    return flat


def _grow(spec: NodeKind, params: dict) -> float:
    """How far outside its operands' surfaces an operator reads their fields (a smooth blend's radius,
    a rounding's): a sampled operand's band must reach that far."""
    return float(spec.bound_grow(params)) if spec.bound_grow is not None else 0.0


def _plan_atlas(flat: FlatScene) -> None:
    """The sampled nodes' grids side by side in one texture, each distinct grid once; every such
    node's derived values then say where its grid is."""
    sampled = [fn for fn in flat.nodes if fn.grid is not None]
    if not sampled:
        return
    from .grids import Atlas, derived_values
    distinct: dict[int, object] = {}
    for fn in sampled:
        distinct.setdefault(id(fn.grid), fn.grid)
    atlas = Atlas.plan(distinct.values())
    where = {id(g): off for g, off in zip(atlas.grids, atlas.offsets)}
    for fn in sampled:
        fn.atlas_offset = where[id(fn.grid)]
        fn.params = {**fn.params, **derived_values(fn.grid, fn.atlas_offset)}
    flat.atlas = atlas


def _plan_custom(flat: FlatScene) -> None:
    """The scene's distinct custom functions (by their code), each compiled once; every custom node's
    derived index says which is its own."""
    distinct: dict[str, object] = {}
    for fn in flat.nodes:
        if fn.custom is not None:
            distinct.setdefault(fn.custom.digest, fn.custom)
    order = {d: i for i, d in enumerate(distinct)}
    for fn in flat.nodes:
        if fn.custom is not None:
            fn.custom_index = order[fn.custom.digest]
            fn.params = {**fn.params, "custom_id": float(fn.custom_index)}
    flat.custom = tuple(distinct.values())


def _frame(fn: FlatNode, frame_inv: np.ndarray, reshaped: frozenset[str] = frozenset()) -> np.ndarray:
    """A framed node's composite (its transform relative to the framed ancestor, whose inverse world
    is `frame_inv`) and its inverse; returns the inverse world frame its children are placed in."""
    if not fn.spec.has_space:
        return frame_inv
    fn.composite = frame_inv @ fn.world
    _absorb_scale(fn, reshaped)
    fn.inv_composite = affine_inverse(fn.composite)
    fn.scale_range = singular_values(fn.composite)
    lo, hi = fn.scale_range
    if lo >= DEGENERATE_SCALE and hi > MAX_SCALE_RATIO * lo * (1.0 + 1e-6):     # (Blender's float32 scales)
        what = ("its kind cannot take an uneven scale into its parameters (a Sphere, Box, Ellipsoid, Cylinder, "
                "Cone or Ground Plane scaled along its own axes can)" if fn.category == PRIMITIVE else
                "its operands' distances are scaled by the smallest factor")
        raise SceneError(f"object '{fn.node.name}': its scale (with its parents') stretches one axis {hi / lo:.3g} "
                          f"times another, more than {MAX_SCALE_RATIO:g}: {what}, and so stretched it would be "
                          f"drawn with a halo of false surface; scale it more evenly, or scale its size parameters")
    return affine_inverse(fn.world)


ABSORB_TOLERANCE = 1e-6     # relative: Blender's float32 matrices are orthogonal to about 1e-7


def _absorb_scale(fn: FlatNode, reshaped: frozenset[str] = frozenset()) -> None:
    """Where a primitive's frame is a rotation times an axis-aligned scale (its linear part has
    orthogonal columns of unequal lengths) and its kind can take that scale into its parameters,
    do so: the frame becomes rigid and the field the exact distance, instead of the distance times
    the smallest factor (whose hit test stops rays in the air beside a thin scaled plate). Not for a
    checker, whose squares are measured in the node's own, scaled frame.

    A kind that becomes another (a sphere, an ellipsoid: catalog's absorb_as) does so when scaled
    unevenly, and stays so, evenly scaled again, while its name is in `reshaped` (the renderer's
    memory of the nodes it has seen become another kind): an ellipsoid of equal radii is the
    sphere's exact distance, and a sphere going back and forth between the two kinds (an animated
    or undone scale) would compile at each crossing."""
    fn.absorbed_scale = None
    fn.spec = catalog.get(fn.node.kind)
    if fn.category != PRIMITIVE or fn.spec.absorb_scale is None or fn.node.material.has_checker:
        return
    a = fn.composite[:3, :3]
    n = np.linalg.norm(a, axis=0)
    if n.min() < DEGENERATE_SCALE:
        return
    if n.max() - n.min() <= ABSORB_TOLERANCE * n.max():
        if fn.spec.absorb_as is None or fn.node.name not in reshaped:
            return
    gram = a.T @ a
    if np.abs(gram - np.diag(np.diag(gram))).max() > ABSORB_TOLERANCE * n.max() ** 2:
        return                                   # sheared: no axis-aligned scale to take out
    if fn.spec.absorb_scale(fn.node.param_dict, n) is None:
        return
    fn.absorbed_scale = n
    if fn.spec.absorb_as is not None:
        fn.spec = catalog.get(fn.spec.absorb_as)
    fn.composite = fn.composite.copy()
    fn.composite[:3, :3] = a / n


# ---- data layout --------------------------------------------------------------------

UNION_LIKE = (DOMAIN, MODIFIER)   # operators whose operands are unioned before they act
# same-kind primitive siblings from which a loop is emitted: a loop reads its members' data with a
# computed index, which on llvmpipe is a gather per lane (README: where the time goes), so short
# runs are cheaper written out; 16 written out compile in about 0.5 s there
LOOP_MIN = 16
CLUSTER_MIN = 32                  # from this many, the loop runs over bounded clusters


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """10-bit integers with two zero bits between their bits (for a 30-bit Morton code)."""
    v = v.astype(np.int64) & 0x3FF
    v = (v | (v << 16)) & 0x030000FF
    v = (v | (v << 8)) & 0x0300F00F
    v = (v | (v << 4)) & 0x030C30C3
    return (v | (v << 2)) & 0x09249249


def spatial_order(members: list[FlatNode]) -> list[FlatNode]:
    """Members in Morton order of their bounds' centres (unbounded ones first), stable."""
    bounded = [m.bound for m in members if m.bound is not None]
    if not bounded:
        return members
    centres = np.array([0.5 * (b[0] + b[1]) for b in bounded])
    lo, hi = centres.min(axis=0), centres.max(axis=0)
    span = np.maximum(hi - lo, 1e-12)
    q = (np.clip((centres - lo) / span, 0.0, 1.0) * 1023).astype(np.int64)
    codes = iter((_spread_bits(q[:, 0]) | _spread_bits(q[:, 1]) << 1 | _spread_bits(q[:, 2]) << 2).tolist())
    keys = [-1 if m.bound is None else next(codes) for m in members]
    order = sorted(range(len(members)), key=keys.__getitem__)
    return [members[i] for i in order]


def _is_union_like(fn: FlatNode | None) -> bool:
    return fn is None or fn.category in UNION_LIKE or fn.spec.plain_union


def layout(flat: FlatScene) -> None:
    """Assign texel bases: each node's block, then its primitive children grouped by kind (runs
    of LOOP_MIN or more in spatial order, followed by their cluster bounds)."""
    nxt = 0
    flat.groups = {}

    def place(fn: FlatNode):
        nonlocal nxt
        fn.base = nxt
        nxt += fn.texel_count
        _fix_param_texels(fn)

    def visit_children(parent: FlatNode | None, kids: list[FlatNode]):
        nonlocal nxt
        if _is_union_like(parent):
            order: dict[str, list[FlatNode]] = {}
            for k in kids:
                if k.category == PRIMITIVE:
                    order.setdefault(k.spec.name, []).append(k)
            for members in order.values():
                if len(members) >= LOOP_MIN:
                    # a loop reads every member with the general layout (xf(), nodeMaterial())
                    members = spatial_order(members)
                    size = max(4, math.ceil(math.sqrt(len(members))))
                    group = Group(members, size if len(members) >= CLUSTER_MIN else len(members))
                    for i, m in enumerate(members):
                        m.cluster = (members[0].index, i // group.cluster_size)
                        _grouped_layout(m)
                for m in members:
                    place(m)
                if len(members) >= LOOP_MIN:
                    group.cluster_base = nxt
                    nxt += BOUND_TEXELS * group.clusters
                    flat.groups[members[0].index] = group
            for k in kids:
                if k.category != PRIMITIVE:
                    visit(k)
        else:
            for k in kids:
                visit(k)

    def visit(fn: FlatNode):
        place(fn)
        visit_children(fn, fn.children)

    visit_children(None, flat.roots)
    flat.data_texels = nxt
    plan_bounds(flat)


def primitive_counts(flat: FlatScene) -> dict[int, int]:
    """Primitives evaluated for one evaluation of each node's subtree (a repetition's reach
    multiplies): node index -> count, children before their parents."""
    counts: dict[int, int] = {}
    for fn in reversed(flat.nodes):          # (pre-order reversed: every node after its subtree)
        if fn.category == PRIMITIVE:
            counts[fn.index] = 1
            continue
        n = sum(counts[c.index] for c in fn.live_children)
        if any(fn.reach):
            n *= (2 * fn.reach[0] + 1) * (2 * fn.reach[1] + 1) * (2 * fn.reach[2] + 1)
        counts[fn.index] = n
    return counts


def plan_bounds(flat: FlatScene, tests: bool = True) -> None:
    """The bound policy, once for the generated map() and the numpy reference: each union's plan (its
    groups' loops, then the rest), and which subtrees map() with bounds tests before it evaluates them.
    A union's operand is tested where it has a bound, holds BOUND_MIN_PRIMITIVES or more and is not the
    first thing the union evaluates (nothing is nearer yet); a cut's cutter where it has a bound and
    holds as many (the minuend is always evaluated). Everything this reads is part of the structure
    (shape(): liveness, reach, an unbounded node), so a refresh keeps it. `tests` False: an instanced
    layout, whose program tests no bounds (its lists do that work)."""
    for fn in flat.nodes:
        fn.bound_tested = False
    counts = primitive_counts(flat) if tests else {}

    def worth(fn: FlatNode) -> bool:
        return tests and fn.bound is not None and counts[fn.index] >= BOUND_MIN_PRIMITIVES

    def union(kids: list[FlatNode]) -> UnionPlan:
        groups = [flat.groups[k.index] for k in kids if k.index in flat.groups]
        grouped = {m.index for g in groups for m in g.members}
        rest = [k for k in kids if k.index not in grouped]
        for i, k in enumerate(rest):
            k.bound_tested = worth(k) and (i > 0 or bool(groups))
        return UnionPlan(groups, rest)

    for fn in flat.nodes:
        live = fn.live_children
        fn.union_plan = union(live) if _is_union_like(fn) else None
        if fn.spec.cuts:
            for c in live[1:]:             # the cutters (shapes.fold_operands: the first live operand is cut)
                c.bound_tested = worth(c)
    flat.root_plan = union(flat.live_roots)


def _grouped_layout(fn: FlatNode) -> None:
    """A loop reads every member with the general layout (xf(), nodeMaterial())."""
    fn.translation_only, fn.checker = False, True


def _fix_param_texels(fn: FlatNode) -> None:
    off = fn.param_offset
    fn.param_texels = {k: (fn.base + off + t, sw) for k, (t, sw) in param_slots(fn.spec).items()}


def _bound_and_factor(fn: FlatNode, general_frames: frozenset[str] = frozenset(), instanced: bool = False) -> None:
    _own_bound_and_factor(fn, general_frames)
    if instanced:
        _grouped_layout(fn)       # the one layout per kind an instanced program reads


def _own_bound_and_factor(fn: FlatNode, general_frames: frozenset[str]) -> None:
    if fn.absorbed_scale is not None:
        fn.params = catalog.get(fn.node.kind).absorb_scale(fn.node.param_dict, fn.absorbed_scale)
    else:
        fn.params = None
    if fn.spec.grid is not None:
        from .grids import derived_values
        scale = fn.scale_range[0] if fn.scale_range[0] > 0 else 1.0
        reach = fn.blend_reach / scale
        fn.grid = fn.spec.grid(fn.node.param_dict, reach)
        # (grid_reach is not packed: the numpy reference and the bound build the same grid with it)
        fn.params = {**fn.node.param_dict, **derived_values(fn.grid, fn.atlas_offset), "grid_reach": reach}
    if fn.spec.custom is not None:
        fn.custom = fn.spec.custom(fn.node.param_dict)
        fn.params = {**fn.node.param_dict, "custom_id": float(fn.custom_index)}
    a = fn.param_values
    fn.blend = float(fn.spec.bound_grow(a)) if fn.blends else 0.0
    if fn.spec.has_space:
        # (a kind traced as another reads its full frame from the start: a stretched sphere is
        # usually turned or rescaled next, and it stays the other kind)
        fn.translation_only = (fn.node.name not in general_frames and fn.spec.name == fn.node.kind and
                               bool(np.abs(fn.inv_composite[:3, :3] - _EYE3).max() <= 1e-12))
    if fn.category == PRIMITIVE:
        fn.checker = fn.node.material.has_checker
        if fn.spec.aspect is not None and not fn.is_empty and fn.spec.aspect(a) > MAX_SCALE_RATIO * (1.0 + 1e-6):
            article = "an" if fn.spec.label[:1] in "AEIOU" else "a"
            raise SceneError(f"object '{fn.node.name}': {article} {fn.spec.label} {fn.spec.aspect(a):.3g} times longer on one "
                              f"axis than another (with its scale), more than {MAX_SCALE_RATIO:g}: its distance "
                              f"estimate would draw a halo of false surface around it; make it less elongated")
        fn.local_bound = _as_box(fn.spec.aabb(a)) if fn.spec.aabb else None
        fn.dist_factor = fn.scale_range[0] * fn.spec.step_factor(a, fn.local_bound)
        fn.bound = transform_aabb(fn.composite, fn.local_bound)
        fn.tightness = _own_tightness(fn) * fn.spec.own_tightness(a, None)
        return
    if fn.operands is not None and _bounded_by_union(fn.spec):
        # (the union of the operands' bounds is the union of the bounds: bound_op and the derived
        # data see one box, as union_bounds of them all gives it)
        child_bounds = [fn.operands.union()] if fn.operands.live else []
        inner_tight = fn.operands.tightness if fn.operands.live else 1.0
        live = child_bounds
    else:
        live = fn.live_children
        child_bounds = [c.bound for c in live]
        inner_tight = min((c.tightness for c in live), default=1.0)
    own = fn.spec.bound_op(a, child_bounds) if live else None
    if own is not None and fn.spec.bound_grow is not None and inner_tight < 1.0:
        # the field drops by `grow` below an operand's field, which may lie below the distance by
        # the factor `inner_tight`: in distance the solid grows by up to grow / inner_tight
        own = expand(own, fn.spec.bound_grow(a) * (1.0 / max(inner_tight, 1e-12) - 1.0))
    if fn.spec.has_space:
        inner = union_bounds(child_bounds) if live else None
        if fn.spec.warp:
            fn.warp_values = tuple(float(v) for v in fn.spec.warp(a, inner))
        if fn.spec.cell_reach:
            fn.reach, fn.cell_bound = fn.spec.cell_reach(a, inner)
        fn.local_bound = own
        if fn.spec.max_slope is not None and live and WARP_SLOPE_CHECK and fn.warp_values[0] < FAR:
            _check_slope(fn, a, inner)
        fn.dist_factor = fn.scale_range[0] * fn.spec.step_factor(a, inner)
        fn.bound = transform_aabb(fn.composite, own)
        fn.tightness = _own_tightness(fn) * fn.spec.own_tightness(a, inner) * inner_tight
    else:
        fn.bound = own
        fn.tightness = fn.spec.own_tightness(a, union_bounds(child_bounds) if live else None) * inner_tight


def _check_slope(fn: FlatNode, a: dict, inner) -> None:
    """A warp steeper over its operands than its kind's max_slope: refused, with the largest rate
    that its operands allow (the slope grows with the rate times their radius)."""
    slope = float(fn.spec.lipschitz(a, inner))
    if not slope > fn.spec.max_slope:
        return
    lo, hi = 0.0, abs(float(a["rate"]))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if fn.spec.lipschitz({**a, "rate": mid}, inner) > fn.spec.max_slope:
            hi = mid
        else:
            lo = mid
    raise SceneError(f"object '{fn.node.name}': a {fn.spec.label} of {abs(float(a['rate'])):.4g} rad/m over operands "
                     f"{fn.warp_values[0]:.3g} m from its axis is {slope:.3g} times steeper than they are, more than "
                     f"{fn.spec.max_slope:g}, where the tracers stop drawing the same surface; lower its rate to "
                     f"{lo:.4g} rad/m or less, or warp smaller operands")


def _own_tightness(fn: FlatNode) -> float:
    """What a framed node's distance factor does to field / distance: its step factor times the
    ratio of the smallest to the largest singular value of its composite (1 for rigid, uniformly
    scaled frames). The kind's own tightness (catalog) multiplies in."""
    top = fn.scale_range[1]
    return float(min(1.0, fn.dist_factor / top)) if top > 0 else 1.0


def _as_box(b) -> Aabb | None:
    if b is None:
        return None
    return np.asarray(b[0], dtype=np.float64), np.asarray(b[1], dtype=np.float64)


# ---- refreshing: new values, the same structure ------------------------------------

def shape(fn: FlatNode, instanced: bool = False) -> tuple:
    """What of a node's values the generated code depends on: a change of it compiles again. An
    instanced program reads frames, reaches and bounds as data; only a node that empties (or comes
    back) changes which contexts it is a member of."""
    grid = id(fn.grid) if fn.grid is not None else None      # a new grid: the atlas is laid out again
    code = fn.custom.digest if fn.custom is not None else None  # new code: compiled again
    if instanced:
        return (fn.is_empty, fn.spec.name, grid, code)
    return (fn.translation_only, fn.checker, fn.is_empty, fn.reach, fn.bound is None, fn.spec.name, grid, code)


def refresh(flat: FlatScene, objects: tuple[Node, ...], general_frames: frozenset[str] = frozenset(),
            reshaped: frozenset[str] = frozenset()) -> list[FlatNode] | None:
    """Bring a flattened scene up to date with new values of the same structure (transforms,
    parameters, materials), in place: only the nodes that changed and their ancestors are computed
    again, a node that is the same object as before is skipped with its subtree. Returns the nodes
    whose data changed (re-pack those), or None when the structure changed: kinds, operands, or a
    value the code depends on (a frame that starts to rotate, a checker, a degenerate scale); the
    flat scene is then half updated and must be flattened again. Members of a loop keep their
    place (and cluster) even where they move far: the bounds of the clusters follow them."""
    if len(objects) != len(flat.roots):
        return None
    changed: list[FlatNode] = []
    identity = np.eye(4)
    for fn, node in zip(flat.roots, objects):
        if not _refresh(fn, node, identity, identity, False, general_frames, changed, flat.instanced, reshaped):
            return None
    if changed:
        flat.bound = union_bounds([r.bound for r in flat.live_roots])
    return changed


def _refresh(fn: FlatNode, node: Node, parent_world: np.ndarray, frame_inv: np.ndarray, moved: bool,
             general_frames: frozenset[str], changed: list[FlatNode], instanced: bool = False,
             reshaped: frozenset[str] = frozenset()) -> bool:
    if node is fn.node and not moved:
        return True
    old = fn.node
    if node.name != old.name or node.kind != old.kind or len(node.children) != len(fn.children):
        return False
    before = shape(fn, instanced)
    if old.material.has_checker != node.material.has_checker:
        return False                        # the scene's CHECKER switch may change with it
    moved = moved or node.transform != old.transform
    fn.node = node
    if moved:
        fn.world = parent_world @ node.transform.matrix()
        child_frame_inv = _frame(fn, frame_inv, reshaped)
    else:
        child_frame_inv = affine_inverse(fn.world) if fn.spec.has_space else frame_inv
    for i, (c, cn) in enumerate(zip(fn.children, node.children)):
        before_child = len(changed)
        c.blend_reach = fn.blend_reach + _grow(fn.spec, node.param_dict)
        if not _refresh(c, cn, fn.world, child_frame_inv, moved, general_frames, changed, instanced, reshaped):
            return False
        if fn.operands is not None and len(changed) > before_child:
            fn.operands.update(i, c)
    _bound_and_factor(fn, general_frames, instanced)
    if fn.cluster is not None:
        _grouped_layout(fn)
    if shape(fn, instanced) != before:
        return False
    changed.append(fn)
    return True


# ---- packing ------------------------------------------------------------------------

def pack_nodes(flat: FlatScene, inflation: dict[int, float] | None = None) -> np.ndarray:
    """The node part of the data texture: (data_texels, 4) float32."""
    data = np.zeros((max(flat.data_texels, 1), 4), dtype=np.float64)
    inflation = inflation or {}
    for fn in flat.nodes:
        pack_node(data, fn, inflation)
    for group in flat.groups.values():
        for c in range(group.clusters):
            pack_cluster(data, group, c)
    return data.astype(np.float32)


def pack_node(data: np.ndarray, fn: FlatNode, inflation: dict[int, float]) -> None:
    """Write one node's block into `data` (texels, 4)."""
    b = fn.base
    block = np.zeros((fn.texel_count, 4), dtype=np.float64)
    if fn.spec.has_space:
        if fn.translation_only:
            block[0] = (*fn.inv_composite[:3, 3], fn.dist_factor)
        else:
            block[0:3, :] = fn.inv_composite[:3, :]
        s = inflation.get(fn.index, 1.0)
        block[fn.factor_texel - b] = (fn.dist_factor, s, 1.0 / s, 0.0)
    if fn.category == PRIMITIVE:
        m = fn.node.material
        block[fn.material_texel - b] = (*m.color, m.roughness)
        if fn.checker:
            block[fn.material_texel - b + 1] = (*m.checker_color, m.checker_size)
    if fn.warp_values is not None:
        block[fn.extra_texel - b] = fn.warp_values
    if fn.spec.cell_reach:
        block[fn.extra_texel - b] = (fn.cell_bound, *fn.reach)
        _pack_bound(block, fn.extra_texel - b + 1, fn.local_bound)     # the cells beyond lie inside it too
    _pack_bound(block, fn.bound_texel - b, fn.bound, fn.blend)
    a = fn.param_values
    for p in fn.spec.packed_params:
        texel, swz = fn.param_texels[p.name]
        vals = p.as_floats(a[p.name])
        for i, v in enumerate(vals):
            block[texel - b, "xyzw".index(swz[i])] = v
    data[b:b + fn.texel_count] = block


def pack_cluster(data: np.ndarray, group: Group, c: int) -> None:
    cluster = group.members[c * group.cluster_size:(c + 1) * group.cluster_size]
    _pack_bound(data, group.cluster_base + BOUND_TEXELS * c, union_bounds([m.bound for m in cluster]))


def _pack_bound(data: np.ndarray, texel: int, bound: Aabb | None, blend: float = 0.0) -> None:
    if bound is not None:
        lo, hi = bound
        data[texel] = (*(0.5 * (lo + hi)), blend)
        data[texel + 1] = (*(0.5 * (hi - lo)), 0.0)
    else:
        data[texel] = (0.0, 0.0, 0.0, blend)
        data[texel + 1] = (FAR,) * 3 + (0.0,)
