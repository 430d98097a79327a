"""Blender data -> scene model: SDF empties, lights, the camera (or the viewport's view), the world.
The one room that reads the scene: `read_scene` for every reader (the interface's exports and
bakes, headless mode, a frame range, Save Preset), `SceneReader` for the live previews, which
read again only what an edit changed.

Transforms are read as Blender stores them: an object parented without a parent-inverse
(as presets build them) gives its location, rotation and scale directly, so a preset
round-trips bit for bit; any other parenting, and any object with a constraint, is resolved from
the evaluated world matrices (what Blender draws).

What is read follows Blender's visibility for the purpose: the live preview shows what the
viewport shows (H, the eye and monitor icons, excluded collections: `Object.visible_get`); exports,
bakes and farm renders what a render shows (the object's and its collections' render toggles, and
excluded collections). An empty instancing a collection (Add > Collection Instance) adds the SDF
trees of that collection, placed by the instancer.
"""
from __future__ import annotations

import bpy
import numpy as np

from ..core import catalog
from ..core.preset import MAX_DEPTH, too_deep, check_light, check_material, check_transform, check_world
from ..core.errors import PresetError
from ..core.mathutil import affine_inverse, decompose_trs, trs_matrix
from ..core.scene import (Camera, Light, Material, Node, RenderSettings, Scene, Transform, World, f32, f32v)
from .names import BPY_LIGHT_PROPS, ORDER_KEY, PRESET_NAME_KEY, light_data_fields, world_background
from .properties import SCENE_RENDER_VALUES, param_values


def operand_key(obj) -> tuple:
    """Where an empty comes among its operator's operands: its Operand Order, then its name."""
    return (obj.sdf.order, obj.name)

def _matrix(m) -> np.ndarray:
    return np.array([list(row) for row in m], dtype=np.float64)


def _is_identity(m) -> bool:
    return bool(np.allclose(_matrix(m), np.eye(4), atol=0.0, rtol=0.0))


def is_sdf(obj) -> bool:
    return obj.type == "EMPTY" and getattr(obj, "sdf", None) is not None and obj.sdf.kind != "NONE"


def sdf_parent(obj):
    p = obj.parent
    while p is not None and not is_sdf(p):
        p = p.parent
    return p


def constrained(obj) -> bool:
    """Whether an enabled constraint moves the object (its world matrix is then not its channels')."""
    return any(not getattr(c, "mute", False) for c in obj.constraints)


def reads_directly(obj, parent) -> bool:
    """Whether an object's node transform is its own location, rotation and scale (else it is
    resolved from the world matrices)."""
    return (obj.parent is parent and _is_identity(obj.matrix_parent_inverse) and obj.rotation_mode == "XYZ"
            and not constrained(obj))


VIEWPORT, RENDER = "viewport", "render"


def _view_layer(scene):
    vl = getattr(bpy.context, "view_layer", None)
    if bpy.context.scene is scene and vl is not None:
        return vl
    return scene.view_layers[0]


def render_collections(scene) -> set:
    """The collections whose objects a render of the scene's view layer shows: not excluded, and
    none of them or their parents with its render toggle off."""
    out = set()

    def walk(lc):
        if lc.exclude or lc.collection.hide_render:
            return
        out.add(lc.collection.name)
        for c in lc.children:
            walk(c)
    walk(_view_layer(scene).layer_collection)
    return out


class Visibility:
    """Whether an object is shown, for the viewport (as Blender's viewport shows it) or a render."""

    def __init__(self, scene, purpose: str = RENDER):
        self.purpose = purpose
        self.view_layer = _view_layer(scene)
        self.collections = render_collections(scene) if purpose == RENDER else None

    def __call__(self, obj) -> bool:
        if self.purpose == VIEWPORT:
            return bool(obj.visible_get(view_layer=self.view_layer))
        return not obj.hide_render and any(c.name in self.collections for c in obj.users_collection)

    def instanced(self, obj) -> bool:
        """An object inside an instanced collection (no view layer base): its own toggle only."""
        return not (obj.hide_viewport if self.purpose == VIEWPORT else obj.hide_render)


def _transform(obj, parent) -> Transform:
    where = f"object '{obj.name}'"
    check_transform({"location": obj.location, "rotation_euler": obj.rotation_euler, "scale": obj.scale,
                     "matrix": _matrix(obj.matrix_world)}, where)
    if reads_directly(obj, parent):
        return Transform(f32v(obj.location), f32v(obj.rotation_euler), f32v(obj.scale))
    world = _matrix(obj.matrix_world)
    local = world if parent is None else affine_inverse(_matrix(parent.matrix_world)) @ world
    return _from_matrix(local)


def _from_matrix(local) -> Transform:
    loc, rot, scale = decompose_trs(local)
    if np.allclose(trs_matrix(loc, rot, scale), local, atol=1e-6 * max(1.0, float(np.abs(local).max()))):
        return Transform(f32v(loc), f32v(rot), f32v(scale))
    return Transform(matrix_override=tuple(float(v) for v in local.ravel()))


def _material(obj) -> Material:
    s = obj.sdf
    return check_material(Material(color=f32v(s.color), roughness=f32(s.roughness),
                                   checker_color=f32v(s.checker_color), checker_size=f32(s.checker_size)),
                          f"object '{obj.name}'")


GEOMETRY_TYPES = ("MESH", "CURVE", "SURFACE", "META", "FONT")


def mesh_source(obj):
    """The mesh object a node samples in place of its file (catalog's takes_mesh_object), or None."""
    spec = catalog.get(obj.sdf.kind)
    src = getattr(obj.sdf, "mesh_object", None) if spec.takes_mesh_object else None
    if src is not None and src.type not in GEOMETRY_TYPES:
        raise PresetError(f"object '{obj.name}': its mesh object '{src.name}' is a {src.type.lower()}, which has no "
                          f"faces; choose a mesh, curve, surface, metaball or text object")
    return src


def text_source(obj):
    """The text block a custom node reads its code from in place of its file, or None."""
    return getattr(obj.sdf, "text_block", None) if catalog.get(obj.sdf.kind).custom is not None else None


def custom_file(obj) -> str:
    """A custom node's code as its `file` names it: its text block's, held in memory, or its file."""
    from ..core import customglsl
    from .properties import param_group_name
    text = text_source(obj)
    if text is not None:
        return customglsl.remember_code(text.name, text.as_string())
    return getattr(obj.sdf, param_group_name(obj.sdf.kind)).file


def custom_function(obj):
    """A custom node's parsed function (raises SDFError with the line to fix)."""
    from ..core import customglsl
    return customglsl.function_of(custom_file(obj))


def evaluated_mesh(src):
    """A geometry object's evaluated mesh (modifiers applied) in its own coordinates, as triangles."""
    dg = bpy.context.evaluated_depsgraph_get()
    ob = src.evaluated_get(dg)
    me = ob.to_mesh()
    try:
        me.calc_loop_triangles()
        v = np.empty(len(me.vertices) * 3, np.float32)
        me.vertices.foreach_get("co", v)
        t = np.empty(len(me.loop_triangles) * 3, np.int32)
        me.loop_triangles.foreach_get("vertices", t)
    finally:
        ob.to_mesh_clear()
    return v.reshape(-1, 3), t.reshape(-1, 3)


def _params(obj) -> tuple:
    spec = catalog.get(obj.sdf.kind)
    values = param_values(obj)
    src = mesh_source(obj)
    if src is not None:
        from ..core import grids
        v, t = evaluated_mesh(src)
        if not len(t):
            raise PresetError(f"object '{obj.name}': its mesh object '{src.name}' has no faces")
        values["file"] = grids.remember_mesh(src.name, v, t)
    if text_source(obj) is not None:
        values["file"] = custom_file(obj)
    out = []
    for p in spec.params:
        v = p.validate(values[p.name], f"object '{obj.name}': '{p.name}'")     # the kind's own range, NaN refused
        if p.type in ("float",):
            v = f32(v)
        elif p.type == "vec3":
            v = f32v(v)
        out.append((p.name, v))
    return tuple(out)


def sdf_objects(scene, purpose: str = RENDER) -> list:
    shown = Visibility(scene, purpose)
    return [o for o in scene.objects if is_sdf(o) and shown(o)]


MAX_INSTANCE_DEPTH = 8      # collection instances inside instanced collections, this many deep


def instancers(scene, shown) -> list:
    """The shown empties that instance a collection holding SDF objects."""
    return [o for o in scene.objects if o.instance_type == "COLLECTION" and o.instance_collection is not None
            and shown(o) and _holds_sdf(o.instance_collection, 0)]


def _holds_sdf(col, depth) -> bool:
    if depth > MAX_INSTANCE_DEPTH:
        return False
    return any(is_sdf(o) or (o.instance_type == "COLLECTION" and o.instance_collection is not None
                             and _holds_sdf(o.instance_collection, depth + 1)) for o in col.all_objects)


def _effective_parent(obj, members: set[str]):
    """The SDF operator whose operand obj is, or None (a root: also under a primitive, which takes
    no operands, or under a parent that is not in the scene's SDF tree)."""
    parent = sdf_parent(obj)
    if parent is not None and (parent.name not in members or
                               catalog.get(parent.sdf.kind).category == catalog.PRIMITIVE):
        return None
    return parent


def _leaf(obj, parent) -> tuple:
    """What of an object its node holds besides its operands."""
    return _params(obj), _transform(obj, parent), _material(obj)


def _check_depth(children: dict) -> None:
    """Operators nested at most MAX_DEPTH deep (the preset's limit, the same walk)."""
    deep = too_deep(children)
    if deep is not None:
        c, n, d = deep
        raise PresetError(f"object '{c}': is nested under {d} SDF operators (below '{n}'); they nest at most "
                          f"{MAX_DEPTH} deep: flatten the chain (a union takes any number of operands)")


class SceneReader:
    """Reads the scene model again after an edit, touching only the objects the edit changed.

    `read(scene, changed)` with the names of the objects an edit changed (the depsgraph's
    updates) re-reads those objects' parameters, transforms and materials, and rebuilds the nodes
    on their paths to the roots; every other node is the same object as last time, so that
    core/incremental.py skips it. Anything that may change the tree (an object added, removed,
    renamed, re-parented, re-ordered, hidden, or its kind changed) or `changed=None` reads the
    whole scene."""

    # in `changed`: something other than objects changed (a collection, the view layer: what is shown)
    SHOWN = "\0shown"

    def __init__(self, purpose: str = RENDER):
        self.purpose = purpose
        self._shown: frozenset[str] = frozenset()     # the SDF objects shown, last read
        self._instance_sources: set[str] = set()    # instancers and the objects of their collections
        self._mesh_users: dict[str, set[str]] = {}   # a mesh object -> the mesh nodes that sample it
        self._text_users: dict[str, set[str]] = {}   # a text block -> the custom nodes that read it
        self._text_versions: dict[str, int] = {}     # and the hash of its code when last read
        self._instance_roots: tuple[Node, ...] = ()
        self._scene_ptr = None
        self._count = -1
        self._structure: dict[str, tuple] = {}     # name -> (kind, parent name, order)
        self._leaves: dict[str, tuple] = {}
        self._children: dict[str | None, list[str]] = {}
        self._nodes: dict[str, Node] = {}
        self._roots: tuple[Node, ...] = ()
        self._lights: list[str] = []                # every light object, in the preset's order
        self.last_read = "full"                     # "full" or the count of objects re-read

    # ---- the tree ----

    def mesh_users(self, meshes) -> set[str]:
        """The mesh nodes that sample these mesh objects (by name)."""
        return {u for m in meshes for u in self._mesh_users.get(m, ())}

    def text_edits(self) -> set[str]:
        """The custom nodes whose text block's code changed since it was last read (a text edit
        sends no depsgraph update: the preview's timer asks)."""
        out: set[str] = set()
        for name, users in self._text_users.items():
            text = bpy.data.texts.get(name)
            if text is None or hash(text.as_string()) != self._text_versions.get(name):
                out |= users
        return out

    def read_nodes(self, scene, changed=None) -> tuple[Node, ...]:
        if changed is None or not self._update(scene, changed):
            self._full(scene)
        return self._roots

    def _full(self, scene) -> None:
        shown = Visibility(scene, self.purpose)
        objs = [o for o in scene.objects if is_sdf(o) and shown(o)]
        members = {o.name for o in objs}
        self._shown = frozenset(members)
        self._scene_ptr, self._count = scene.as_pointer(), len(scene.objects)
        self._structure, self._leaves, self._nodes = {}, {}, {}
        entries: dict[str | None, list] = {}
        self._mesh_users, self._text_users, self._text_versions = {}, {}, {}
        for o in objs:
            parent = _effective_parent(o, members)
            src, text = mesh_source(o), text_source(o)
            self._structure[o.name] = (o.sdf.kind, parent.name if parent else None, o.sdf.order,
                                       src.name if src is not None else None, text.name if text is not None else None)
            if src is not None:
                self._mesh_users.setdefault(src.name, set()).add(o.name)
            if text is not None:
                self._text_users.setdefault(text.name, set()).add(o.name)
                self._text_versions[text.name] = hash(text.as_string())
            self._leaves[o.name] = _leaf(o, parent)
            entries.setdefault(parent.name if parent else None, []).append(o)
        self._children = {k: [o.name for o in sorted(v, key=operand_key)]
                          for k, v in entries.items()}
        _check_depth(self._children)
        self._instance_sources = set()
        self._instance_roots = tuple(r for inst in instancers(scene, shown)
                                     for r in self._expand(inst, _matrix(inst.matrix_world), inst.name, shown, 0))
        self._roots = tuple(self._build(name, None) for name in self._children.get(None, [])) + self._instance_roots
        self._lights = [o.name for o in sorted(scene.objects, key=lambda o: (o.get(ORDER_KEY, 1 << 30), o.name))
                        if o.type == "LIGHT"]
        self.last_read = "full"

    def _build(self, name: str, dirty: set[str] | None) -> Node:
        if dirty is not None and name not in dirty:
            return self._nodes[name]
        params, transform, material = self._leaves[name]
        node = Node(name=name, kind=self._structure[name][0], params=params, transform=transform,
                    material=material, children=tuple(self._build(c, dirty) for c in self._children.get(name, [])))
        self._nodes[name] = node
        return node

    def _expand(self, inst, world: np.ndarray, prefix: str, shown, depth: int) -> list[Node]:
        """The SDF trees of the collection `inst` instances, placed by `world` (the instancer's world
        matrix, less the collection's offset), named `prefix/object`; instances in it, nested."""
        col = inst.instance_collection
        self._instance_sources.add(inst.name)
        base = world.copy()
        base[:3, 3] -= base[:3, :3] @ np.asarray(col.instance_offset, dtype=np.float64)
        objs = list(col.all_objects)
        self._instance_sources.update(o.name for o in objs)
        sdf = [o for o in objs if is_sdf(o) and shown.instanced(o)]
        members = {o.name for o in sdf}
        kids: dict[str | None, list] = {}
        for o in sdf:
            p = _effective_parent(o, members)
            kids.setdefault(p.name if p else None, []).append(o)
        order = {k: sorted(v, key=operand_key) for k, v in kids.items()}
        _check_depth({k: [o.name for o in v] for k, v in order.items()})

        def build(o, parent) -> Node:
            params, transform, material = _leaf(o, parent)
            if parent is None:
                transform = _from_matrix(base @ _matrix(o.matrix_world))
            return Node(name=f"{prefix}/{o.name}", kind=o.sdf.kind, params=params, transform=transform,
                        material=material, children=tuple(build(c, o) for c in order.get(o.name, [])))
        out = [build(o, None) for o in order.get(None, [])]
        if depth < MAX_INSTANCE_DEPTH:
            for j in objs:
                if j.instance_type == "COLLECTION" and j.instance_collection is not None and shown.instanced(j) \
                        and _holds_sdf(j.instance_collection, depth + 1):
                    out += self._expand(j, base @ _matrix(j.matrix_world), f"{prefix}/{j.name}", shown, depth + 1)
        return out

    def _update(self, scene, changed) -> bool:
        """Re-read the changed objects; False when the tree may have changed (read it all)."""
        if scene.as_pointer() != self._scene_ptr or len(scene.objects) != self._count:
            return False
        shown = Visibility(scene, self.purpose)
        if self.SHOWN in changed:
            # a collection or the view layer changed: what is shown may have (H, the eye icon, exclude)
            if frozenset(o.name for o in scene.objects if is_sdf(o) and shown(o)) != self._shown:
                return False
            changed = set(changed) - {self.SHOWN}
        if any(n in self._instance_sources for n in changed):
            return False                             # an instancer or an instanced object: read it all
        # an edited mesh object: the mesh nodes that sample it are read again
        changed = set(changed) | {u for n in changed for u in self._mesh_users.get(n, ())}
        objects = scene.objects
        dirty: set[str] = set()
        for name in changed:
            obj = objects.get(name)
            known = name in self._structure
            if obj is None:
                if known:
                    return False                     # removed or renamed
                continue
            if not (is_sdf(obj) and shown(obj)):
                if known:
                    return False
                continue
            if not known:
                return False                         # became an SDF node, or shown again
            parent = sdf_parent(obj)
            if parent is not None and (parent.name not in self._structure or
                                       catalog.get(parent.sdf.kind).category == catalog.PRIMITIVE):
                parent = None
            src, text = mesh_source(obj), text_source(obj)
            if (obj.sdf.kind, parent.name if parent else None, obj.sdf.order, src.name if src is not None else None,
                    text.name if text is not None else None) != self._structure[name]:
                return False
            if text is not None:
                self._text_versions[text.name] = hash(text.as_string())
            self._leaves[name] = _leaf(obj, parent)
            dirty.add(name)
        if dirty:
            up = set()
            for name in dirty:
                while name is not None and name not in up:
                    up.add(name)
                    name = self._structure[name][1]
            self._roots = tuple(self._build(name, up) for name in self._children.get(None, [])) + \
                self._instance_roots
        self.last_read = len(dirty)
        return True

    # ---- the scene ----

    def read(self, scene=None, changed=None, view_matrix=None) -> Scene:
        scene = scene or bpy.context.scene
        objects = self.read_nodes(scene, changed)
        found = (scene.objects.get(n) for n in self._lights)
        shown = Visibility(scene, self.purpose)
        lights = tuple(_light(o) for o in found if o is not None and o.type == "LIGHT" and shown(o)
                       and o.data.type in ("SUN", "POINT", "SPOT", "AREA"))
        name = scene.get(PRESET_NAME_KEY, scene.name)
        return Scene(name=str(name), camera=_camera(scene, view_matrix), lights=lights, world=_world(scene),
                     render=_render(scene), objects=objects)


def _camera(scene, view_matrix=None) -> Camera:
    obj = scene.camera
    if obj is None or obj.type != "CAMERA":
        if view_matrix is not None:
            # the 3D viewport's view: its inverse view matrix is the camera frame
            m = affine_inverse(np.asarray(view_matrix, dtype=np.float64))
            return Camera(matrix_override=tuple(float(v) for v in m.ravel()))
        return Camera()
    c = obj.data
    if c.type not in ("PERSP", "ORTHO"):
        kind = str(getattr(c, "panorama_type", "") or c.type).replace("_", " ").title()
        raise PresetError(f"camera '{obj.name}': a panoramic camera ({kind}) cannot be traced by the preview (its "
                          f"head start's cones, tile lists and culling assume a pinhole or parallel projection); "
                          f"set the camera's Type to Perspective or Orthographic")
    kw = dict(type=c.type, lens=f32(c.lens),
              ortho_scale=f32(c.ortho_scale), sensor_width=f32(c.sensor_width), sensor_height=f32(c.sensor_height),
              sensor_fit=c.sensor_fit, shift_x=f32(c.shift_x), shift_y=f32(c.shift_y),
              clip_start=f32(c.clip_start), clip_end=f32(c.clip_end))
    if obj.parent is None and obj.rotation_mode == "XYZ" and not constrained(obj):
        return Camera(location=f32v(obj.location), rotation_euler=f32v(obj.rotation_euler), **kw)
    return Camera(matrix_override=tuple(float(v) for v in _matrix(obj.matrix_world).ravel()), **kw)


def _light(obj) -> Light:
    li = obj.data
    kw = {"type": li.type, "name": obj.name}
    for key in light_data_fields(li.type):
        v = getattr(li, BPY_LIGHT_PROPS.get(key, key))
        kw[key] = v if isinstance(v, (bool, str)) else f32(v) if isinstance(v, float) else f32v(v)
    if obj.parent is None and obj.rotation_mode == "XYZ" and not constrained(obj):
        kw.update(location=f32v(obj.location), rotation_euler=f32v(obj.rotation_euler))
    else:
        kw["matrix_override"] = tuple(float(v) for v in _matrix(obj.matrix_world).ravel())
    return check_light(Light(**kw), f"light '{obj.name}'")


def _world(scene) -> World:
    w = scene.world
    if w is None:
        return World(color=(0.0, 0.0, 0.0))
    bg = world_background(w)
    if bg is not None and not bg.inputs["Color"].is_linked:
        return check_world(World(color=f32v(bg.inputs["Color"].default_value[:3]),
                                 strength=f32(bg.inputs["Strength"].default_value)), f"world '{w.name}'")
    return check_world(World(color=f32v(w.color)), f"world '{w.name}'")


def _render(scene) -> RenderSettings:
    r = scene.render
    s = scene.sdf_preview
    panel = {}
    for name in SCENE_RENDER_VALUES:          # (an enum of numbers holds them as text)
        fd = RenderSettings.FIELDS[name]
        raw = getattr(s, name)
        panel[name] = {"int": int, "bool": bool, "float": f32}[fd.base](raw)
    return RenderSettings(resolution=(int(r.resolution_x), int(r.resolution_y)),
                          resolution_percentage=int(r.resolution_percentage), frame_start=int(scene.frame_start),
                          frame_end=int(scene.frame_end), **panel)


def viewport_view_matrix():
    """The first 3D viewport's view matrix (the camera when the scene has none), in the interface;
    None in background mode, which has no windows."""
    wm = bpy.context.window_manager
    for window in getattr(wm, "windows", []):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                rv3d = area.spaces.active.region_3d
                return [list(row) for row in rv3d.view_matrix]
    return None


def read_scene(scene=None, purpose: str = RENDER, frame: int | None = None, view: bool = False) -> Scene:
    """The scene model, read afresh (default: the context scene). `purpose`: what a render shows
    (RENDER: exports, bakes, frame ranges, presets) or what the viewport does (VIEWPORT: the
    preview). `frame`: the scene posed at that frame first (Blender evaluates its animation,
    drivers included); a driver Blender could not evaluate is then an error, as rendering on would
    show a pose the file does not have. `view`: a scene without a camera is seen from the first 3D
    viewport's view (in the interface: what the user looks at), else from the default camera
    (what a preset holds)."""
    scene = scene or bpy.context.scene
    if frame is not None:
        scene.frame_set(int(frame))
    matrix = viewport_view_matrix() if view and scene.camera is None and not bpy.app.background else None
    model = SceneReader(purpose).read(scene, view_matrix=matrix)
    if frame is not None:
        check_drivers(scene)
    return model


def check_drivers(scene) -> None:
    """Raise PresetError for a driver on what the scene model reads that Blender could not evaluate
    (an error in its expression, or Python an untrusted file may not run)."""
    seen, todo = set(), [*sdf_objects(scene), scene.camera, scene.world,
                         *(o for o in scene.objects if o.type == "LIGHT")]
    while todo:
        idb = todo.pop()
        if idb is None or idb.as_pointer() in seen:
            continue
        seen.add(idb.as_pointer())
        todo += [getattr(idb, "parent", None), getattr(idb, "data", None)]
        ad = getattr(idb, "animation_data", None)
        for fc in (ad.drivers if ad is not None else ()):
            if not fc.driver.is_valid:
                where = f"{bpy.data.filepath or scene.name}"
                raise PresetError(
                    f"{where}: the driver on '{idb.name}' {fc.data_path}[{fc.array_index}] cannot be evaluated: an "
                    f"error in its expression, or Python that Blender runs only for a trusted file; pass "
                    f"--enable-autoexec (Blender's -y) if you trust the file, or fix the driver")
