"""Scenes of any size for the scaling benchmark (studies/scaling.py) and its tests.

- `grid`: spheres, boxes, rounded boxes and tori in a square grid a metre apart, under one union,
  on a ground plane: the many-primitives case of the issue that asked for scale.
- `random`: primitives of six kinds at random on the ground (one per square metre), with sizes
  that vary from 0.15 to 0.6 m, grouped as artists group them: neighbours in blobs of about six
  (smooth unions and unions, alternately), blobs in unions of eight.
- `smooth`: primitives of many kinds under one smooth union, as Shift+A makes them.

The camera frames the whole layout from above at an angle; a sun casts soft shadows. Everything
is seeded: the same call gives the same scene.
"""
from __future__ import annotations

import math

import numpy as np

from ..core.scene import Camera, Light, Material, RenderSettings, Scene, World, make_node

LAYOUTS = ("grid", "random")
SIZE = (480, 270)
_COLOURS = ((0.8, 0.3, 0.2), (0.2, 0.55, 0.8), (0.9, 0.8, 0.3), (0.4, 0.75, 0.4), (0.7, 0.45, 0.8), (0.9, 0.6, 0.4))


def _frame(side: float, name: str, objects, shadows: bool = True) -> Scene:
    """A camera that sees the whole square of `side` metres, a sun, the sky, a ground plane."""
    d = side * 0.9 + 3.0
    cam = Camera(location=(0.0, -d, d * 0.75), rotation_euler=(0.93, 0.0, 0.0), lens=35.0, clip_end=d * 4.0)
    sun = Light(type="SUN", name="Sun", rotation_euler=(0.6, 0.2, 0.5), energy=3.0, angle=0.05)
    ground = make_node("Ground", "plane", material=Material(color=(0.6, 0.6, 0.6)))
    return Scene(name=name, camera=cam, lights=(sun,), world=World(color=(0.5, 0.6, 0.8), strength=0.6),
                 render=RenderSettings(resolution=SIZE, shadows=shadows), objects=(ground, *objects))


_GRID_KINDS = (("sphere", {"radius": 0.3}), ("box", {"size": (0.5, 0.5, 0.5)}),
               ("round_box", {"size": (0.5, 0.5, 0.5), "radius": 0.08}),
               ("torus", {"major_radius": 0.25, "minor_radius": 0.08}))


def grid(n: int, seed: int = 0, shadows: bool = True) -> Scene:
    rng = np.random.default_rng(seed)
    side = int(math.ceil(math.sqrt(n)))
    kids = []
    for i in range(n):
        kind, params = _GRID_KINDS[i % 4]
        kids.append(make_node(f"P{i}", kind, params,
                              location=((i % side - (side - 1) / 2), (i // side - (side - 1) / 2), 0.35),
                              rotation_euler=tuple(float(v) for v in rng.uniform(-0.5, 0.5, 3)),
                              material=Material(color=_COLOURS[i % 4])))
    return _frame(float(side), f"Grid {n}", (make_node("Grid", "union", children=kids),), shadows)


_RANDOM_KINDS = ("sphere", "box", "round_box", "torus", "capsule", "cylinder")


def _primitive(name: str, kind: str, size: float, rng, colour) -> object:
    """A primitive of about `size` metres across, resting on the ground, turned at random."""
    params = {"sphere": {"radius": 0.5 * size},
              "box": {"size": (size, 0.8 * size, 0.7 * size)},
              "round_box": {"size": (size, size, 0.8 * size), "radius": 0.15 * size},
              "torus": {"major_radius": 0.35 * size, "minor_radius": 0.12 * size},
              "capsule": {"radius": 0.25 * size, "height": size},
              "cylinder": {"radius": 0.3 * size, "height": 0.8 * size}}[kind]
    return make_node(name, kind, params, location=(0.0, 0.0, 0.0),
                     rotation_euler=tuple(float(v) for v in rng.uniform(-0.6, 0.6, 3)),
                     material=Material(color=colour))


def random_layout(n: int, seed: int = 0, shadows: bool = True, blob: int = 6, union_of: int = 8) -> Scene:
    rng = np.random.default_rng(seed)
    side = math.sqrt(n)
    xy = rng.uniform(-side / 2, side / 2, (n, 2))
    sizes = np.exp(rng.uniform(math.log(0.15), math.log(0.6), n))
    kinds = rng.integers(0, len(_RANDOM_KINDS), n)
    # neighbours together: in Morton order of their cells, then in runs
    q = np.clip(((xy + side / 2) / max(side, 1e-9) * 1023).astype(np.int64), 0, 1023)
    code = np.zeros(n, dtype=np.int64)
    for bit in range(10):
        code |= ((q[:, 0] >> bit) & 1) << (2 * bit) | ((q[:, 1] >> bit) & 1) << (2 * bit + 1)
    order = np.argsort(code, kind="stable")
    blobs = []
    for b, start in enumerate(range(0, n, blob)):
        idx = order[start:start + blob]
        centre = xy[idx].mean(axis=0)
        kids = []
        for j in idx:
            p = _primitive(f"R{j}", _RANDOM_KINDS[kinds[j]], float(sizes[j]), rng, _COLOURS[kinds[j]])
            loc = (float(xy[j, 0] - centre[0]), float(xy[j, 1] - centre[1]), float(0.45 * sizes[j]))
            kids.append(make_node(p.name, p.kind, p.param_dict, location=loc, rotation_euler=p.transform.rotation_euler,
                                  material=p.material))
        kind, params = ("smooth_union", {"k": 0.12}) if b % 2 == 0 else ("union", {})
        blobs.append(make_node(f"Blob{b}", kind, params, location=(float(centre[0]), float(centre[1]), 0.0),
                               children=kids))
    groups = [make_node(f"Group{g}", "union", children=blobs[start:start + union_of])
              for g, start in enumerate(range(0, len(blobs), union_of))]
    return _frame(side, f"Random {n}", groups, shadows)


_SHIFT_A_KINDS = ("sphere", "box", "round_box", "torus", "capsule", "cylinder", "cone", "ellipsoid",
                  "hex_prism", "octahedron", "capped_cone", "round_cone")


def smooth_union(n: int, seed: int = 0, shadows: bool = True) -> Scene:
    """`n` primitives of twelve kinds, each at its own place, under one smooth union."""
    rng = np.random.default_rng(seed)
    side = math.sqrt(n)
    kids = []
    for i in range(n):
        kind = _SHIFT_A_KINDS[i % len(_SHIFT_A_KINDS)]
        x, y = rng.uniform(-side / 2, side / 2, 2)
        kids.append(make_node(f"S{i}", kind, location=(float(x), float(y), 0.45), scale=(0.4, 0.4, 0.4),
                              rotation_euler=tuple(float(v) for v in rng.uniform(-0.5, 0.5, 3)),
                              material=Material(color=_COLOURS[i % 6])))
    return _frame(side, f"Smooth union of {n}",
                  (make_node("Blend", "smooth_union", {"k": 0.1}, children=kids),), shadows)


SCENES = {"grid": grid, "random": random_layout, "smooth": smooth_union}


def scene(layout: str, n: int, seed: int = 0, shadows: bool = True) -> Scene:
    return SCENES[layout](n, seed=seed, shadows=shadows)


def with_one_more(sc: Scene, layout: str) -> Scene:
    """The scene with one more object of a shape it already has (a sphere where there is room)."""
    import dataclasses
    ground, *rest = sc.objects
    extra = make_node("Added", "sphere", {"radius": 0.25}, location=(0.0, 0.0, 1.4),
                      material=Material(color=(1.0, 1.0, 1.0)))
    if layout == "grid":
        grid_node = rest[0]
        return dataclasses.replace(sc, objects=(ground, dataclasses.replace(grid_node, children=grid_node.children
                                                                             + (extra,))))
    if layout == "smooth":
        blend = rest[0]
        return dataclasses.replace(sc, objects=(ground, dataclasses.replace(blend, children=blend.children + (extra,))))
    first = rest[0]
    return dataclasses.replace(sc, objects=(ground, dataclasses.replace(first, children=first.children + (extra,)),
                                            *rest[1:]))


def moved(sc: Scene, layout: str, dx: float = 0.3) -> Scene:
    """The scene with one object moved along x (what dragging an empty does)."""
    import dataclasses

    def move(node):
        t = node.transform
        return dataclasses.replace(node, transform=dataclasses.replace(t, location=(t.location[0] + dx,
                                                                                  *t.location[1:])))
    ground, first, *rest = sc.objects
    if layout in ("grid", "smooth"):
        kids = list(first.children)
        kids[len(kids) // 2] = move(kids[len(kids) // 2])
        return dataclasses.replace(sc, objects=(ground, dataclasses.replace(first, children=tuple(kids)), *rest))
    blobs = list(first.children)
    blob = blobs[0]
    blobs[0] = dataclasses.replace(blob, children=(move(blob.children[0]), *blob.children[1:]))
    return dataclasses.replace(sc, objects=(ground, dataclasses.replace(first, children=tuple(blobs)), *rest))
