"""Per-region culling: which parts of a scene tree a region of space can skip, and their boxes.

A *slot* is a node that a ray, or a tile of rays, may leave out of map() when the node's
world boxes do not meet the region the rays can evaluate: a member of a union or smooth
union (its box widened by the blend it can add), a cutter of a subtraction, or an operand
of a repetition, mirror or polar repetition, seen through every copy of it. Dropping such a
node leaves a field whose solid is the same inside the region, so every ray there hits what
it hit before. Intersections, warps and distance modifiers are slots as a whole; their
operands are not.

Slots are structure (the generated map() tests a bit per slot: a change recompiles); their
boxes are data, packed each frame after the lights, so moving an empty or changing a radius
moves the boxes and compiles nothing. At most MAX_SLOTS bits (one uvec4), given breadth
first, so the top of the tree is culled first; deeper nodes ride with their slot ancestor.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .bounds import Aabb, expand, transform_aabb, union_bounds
from .catalog import CUTTERS, MEMBERS, PRIMITIVE
from .constants import FAR
from .flatten import FlatNode, FlatScene

MAX_SLOTS = 128
BOXES_UNDER_COPIES = 4        # boxes kept per slot seen through copies (more copies are merged)
MAX_COPIES = 4096             # beyond this many copies a slot keeps the copying node's own bound
BOX_TEXELS = 2                # centre (w: 1 = empty box), half extents (unbounded: FAR)


@dataclass(frozen=True)
class Slot:
    bit: int
    node: int                  # FlatNode.index (the first member, for a group)
    boxes: int                 # world boxes tested for it (structure)
    group_cluster: int = -1    # >= 0: one cluster of a loop group (node is the group's first member)
    widen: str = ""            # why its box is widened: "blend" (smooth union member, smooth cutter)


@dataclass
class CullPlan:
    slots: list[Slot]
    by_node: dict[int, int] = field(default_factory=dict)              # node index -> bit
    by_cluster: dict[tuple[int, int], int] = field(default_factory=dict)  # (group first member, cluster) -> bit
    parent: dict[int, int] = field(default_factory=dict)              # bit -> enclosing slot's bit

    @property
    def box_texels(self) -> int:
        return BOX_TEXELS * sum(s.boxes for s in self.slots)

    def box_offsets(self) -> list[int]:
        """Each slot's first box texel, relative to the start of the box block."""
        out, t = [], 0
        for s in self.slots:
            out.append(t)
            t += BOX_TEXELS * s.boxes
        return out

    def signature(self) -> tuple:
        return tuple((s.bit, s.node, s.boxes, s.group_cluster, s.widen) for s in self.slots)


def _operand_role(fn: FlatNode, i: int) -> str:
    """How operand i of fn can be culled: "member", "cutter" or "" (only with its parent)."""
    role = fn.spec.operands
    if role == MEMBERS:
        return "member"
    if role == CUTTERS:
        return "cutter" if i > 0 else ""
    return ""


def plan(flat: FlatScene, max_slots: int = MAX_SLOTS) -> CullPlan:
    """The slots of a scene, breadth first from the roots."""
    grouped = {m.index: g for g in flat.groups.values() for m in g.members}
    out = CullPlan(slots=[])
    queue: list[tuple[FlatNode, int, bool, str]] = [(r, -1, False, "") for r in flat.live_roots]
    seen_groups: set[int] = set()
    while queue and len(out.slots) < max_slots:
        fn, parent_bit, copied, widen = queue.pop(0)
        g = grouped.get(fn.index)
        if g is not None and g.clusters > 1:
            # a clustered loop: a slot per cluster, all or none (the loop tests consecutive bits)
            first = g.members[0].index
            if first in seen_groups:
                continue
            seen_groups.add(first)
            if len(out.slots) + g.clusters > max_slots:
                continue
            for c in range(g.clusters):
                bit = len(out.slots)
                out.slots.append(Slot(bit, first, BOXES_UNDER_COPIES if copied else 1, c, widen))
                out.by_cluster[(first, c)] = bit
                if parent_bit >= 0:
                    out.parent[bit] = parent_bit
            continue
        if g is not None:
            # a plain loop: a slot per member, all or none, in the loop's order
            first = g.members[0].index
            if first in seen_groups:
                continue
            seen_groups.add(first)
            if len(out.slots) + len(g.members) > max_slots:
                continue
            for m in g.members:
                bit = len(out.slots)
                out.slots.append(Slot(bit, m.index, BOXES_UNDER_COPIES if copied else 1, -1, widen))
                out.by_node[m.index] = bit
                if parent_bit >= 0:
                    out.parent[bit] = parent_bit
            continue
        bit = len(out.slots)
        out.slots.append(Slot(bit, fn.index, BOXES_UNDER_COPIES if copied else 1, -1, widen))
        out.by_node[fn.index] = bit
        if parent_bit >= 0:
            out.parent[bit] = parent_bit
        if fn.category == PRIMITIVE:
            continue
        under_copies = copied or fn.spec.copies is not None
        blend = "blend" if fn.blends else ""
        for i, c in enumerate(fn.live_children):
            if _operand_role(fn, i):
                queue.append((c, bit, under_copies, blend))
    return out


# ---- boxes (values) ------------------------------------------------------------------------

def _merge(boxes: list[Aabb], n: int) -> list[Aabb]:
    """At most n boxes holding the given ones: split along the widest spread of their centres."""
    if len(boxes) <= n:
        return boxes
    centres = np.array([0.5 * (b[0] + b[1]) for b in boxes])
    axis = int(np.argmax(centres.max(axis=0) - centres.min(axis=0)))
    order = np.argsort(centres[:, axis], kind="stable")
    chunks = np.array_split(order, n)
    return [union_bounds([boxes[i] for i in chunk]) for chunk in chunks if len(chunk)]


def _ancestry(flat: FlatScene) -> dict[int, FlatNode]:
    return {c.index: p for p in flat.nodes for c in p.children}


def world_boxes(flat: FlatScene, fn: FlatNode, box: Aabb | None, parents: dict[int, FlatNode],
                limit: int = MAX_COPIES) -> list[Aabb] | None:
    """`box` (in the frame fn's bound is expressed in) seen in the world through every copy its
    ancestors make; None when some copy is endless (the slot is never culled)."""
    if box is None:
        return None
    boxes = [box]
    node = parents.get(fn.index)
    while node is not None:
        if node.spec.has_space:
            if node.spec.copies is not None:
                transforms = node.spec.copies(node.node.param_dict, limit)
                if transforms is None:
                    return None                                  # endless copies
                if not transforms:
                    # too many copies to list: the copying node's own bound holds them all
                    return world_boxes(flat, node, node.bound, parents, limit)
                if len(boxes) * len(transforms) > limit:
                    boxes = [union_bounds(boxes)]
                boxes = [transform_aabb(t, b) for t in transforms for b in boxes]
            boxes = [transform_aabb(node.composite, b) for b in boxes]
        node = parents.get(node.index)
    return boxes


def _slot_box(fn: FlatNode, slot: Slot, flat: FlatScene, parents) -> Aabb | None:
    if slot.group_cluster >= 0:
        group = flat.groups[fn.index]
        members = group.members[slot.group_cluster * group.cluster_size:(slot.group_cluster + 1) * group.cluster_size]
        box = union_bounds([m.bound for m in members])
        tight = min(m.tightness for m in members)
    else:
        box, tight = fn.bound, fn.tightness
    if slot.widen == "blend" and box is not None:
        parent = parents[fn.index]
        box = expand(box, parent.blend / max(tight, 1e-12))
    return box


def pack_boxes(flat: FlatScene, cull: CullPlan) -> np.ndarray:
    """(box_texels, 4) float32: per slot its boxes (centre, half extents); unused ones empty."""
    parents = _ancestry(flat)
    nodes = {fn.index: fn for fn in flat.nodes}
    out = np.zeros((max(cull.box_texels, 1), 4), dtype=np.float64)
    for slot, off in zip(cull.slots, cull.box_offsets()):
        fn = nodes[slot.node]
        boxes = world_boxes(flat, fn, _slot_box(fn, slot, flat, parents), parents)
        if boxes is None:
            boxes = [None]
        boxes = _merge(boxes, slot.boxes) if None not in boxes else [None]
        for j in range(slot.boxes):
            t = off + BOX_TEXELS * j
            if j >= len(boxes):
                out[t] = (0.0, 0.0, 0.0, 1.0)          # empty: meets nothing
                continue
            b = boxes[j]
            if b is None:
                out[t] = (0.0, 0.0, 0.0, 0.0)
                out[t + 1] = (FAR,) * 3 + (0.0,)
            else:
                out[t] = (*(0.5 * (b[0] + b[1])), 0.0)
                out[t + 1] = (*(0.5 * (b[1] - b[0])), 0.0)
    return out.astype(np.float32)


def slot_world_boxes(flat: FlatScene, cull: CullPlan) -> list[list[Aabb] | None]:
    """The boxes pack_boxes writes, as (lo, hi) pairs (None: never culled): for tests and tools."""
    data = pack_boxes(flat, cull).astype(np.float64)
    out = []
    for slot, off in zip(cull.slots, cull.box_offsets()):
        boxes = []
        for j in range(slot.boxes):
            c, h = data[off + BOX_TEXELS * j], data[off + BOX_TEXELS * j + 1]
            if c[3] > 0.5:
                continue
            if h[0] >= FAR:
                boxes = None
                break
            boxes.append((c[:3] - h[:3], c[:3] + h[:3]))
        out.append(boxes)
    return out


# ---- GLSL -----------------------------------------------------------------------------------

REGIONS = ("Frustum", "Cone", "Ball")     # the region types of shaders/lib/cull.glsl


def cull_source(cull: CullPlan, base: int) -> str:
    """cullMask(region) for each region type: the slots whose boxes meet it, children tested only
    inside a parent that passed (shaders/lib/cull.glsl has the tests and the region types)."""
    children: dict[int, list[int]] = {}
    for s in cull.slots:
        children.setdefault(cull.parent.get(s.bit, -1), []).append(s.bit)
    offsets = cull.box_offsets()
    lines: list[str] = []

    def emit(bit: int, indent: int):
        slot = cull.slots[bit]
        t = base + offsets[bit]
        tests = " || ".join(f"meets(r, D({t + BOX_TEXELS * j}), D({t + BOX_TEXELS * j + 1}))"
                            for j in range(slot.boxes))
        pad = "    " * indent
        lines.append(f"{pad}if ({tests}) {{")
        lines.append(f"{pad}    m[{bit >> 5}] |= {1 << (bit & 31)}u;")
        for c in children.get(bit, ()):
            emit(c, indent + 1)
        lines.append(f"{pad}}}")

    for b in children.get(-1, ()):
        emit(b, 1)
    body = "\n".join(lines)
    funcs = "".join(f"uvec4 cullMask({region} r) {{\n    uvec4 m = uvec4(0u);\n{body}\n    return m;\n}}\n"
                    for region in REGIONS)
    return f"#if CULL\n{funcs}#endif\n"
