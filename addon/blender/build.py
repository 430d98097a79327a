"""Scene model -> Blender data: SDF empties (the hierarchy is the operator tree), camera, lights, world."""
from __future__ import annotations

import bpy

from ..core import catalog
from ..core.errors import SDFError
from ..core.scene import Node, RenderSettings, Scene
from .names import BPY_LIGHT_PROPS, ORDER_KEY, PRESET_NAME_KEY, light_data_fields, world_background
from .properties import SCENE_RENDER_VALUES, set_param_values


def _collection(name: str, scene) -> bpy.types.Collection:
    coll = bpy.data.collections.new(name)
    scene.collection.children.link(coll)
    return coll


def display_for(node_kind: str, params: dict) -> tuple[str, float]:
    spec = catalog.get(node_kind)
    dtype, size_fn = spec.display
    try:
        size = float(size_fn(params))
    except (KeyError, TypeError, ValueError, SDFError):      # (a sampled kind whose file is not there yet)
        size = 1.0
    return dtype, max(size, 1e-3)


def sync_display(obj) -> bool:
    """An empty's display follows its node: kind and size from the catalog's display rule. True
    when it changed."""
    if obj is None or obj.type != "EMPTY" or obj.sdf.kind == "NONE":
        return False
    from .properties import param_values
    dtype, size = display_for(obj.sdf.kind, param_values(obj))
    changed = False
    if obj.empty_display_type != dtype:
        obj.empty_display_type = dtype
        changed = True
    if abs(obj.empty_display_size - size) > 1e-6 * max(size, 1.0):
        obj.empty_display_size = size
        changed = True
    return changed


def new_sdf_empty(name: str, kind: str, params: dict | None = None, collection=None) -> bpy.types.Object:
    """An empty that is an SDF node of `kind`, drawn with a display type that matches its shape."""
    spec = catalog.get(kind)
    values = spec.validate_params(params or {}, f"object '{name}'")
    obj = bpy.data.objects.new(name, None)
    obj.sdf.kind = kind
    set_param_values(obj, values)
    obj.empty_display_type, obj.empty_display_size = display_for(kind, values)
    if collection is not None:
        collection.objects.link(obj)
    return obj


def _apply_transform(obj, t):
    if t.matrix_override is not None:
        import mathutils
        obj.matrix_basis = mathutils.Matrix([t.matrix_override[i * 4:i * 4 + 4] for i in range(4)])
    else:
        obj.rotation_mode = "XYZ"
        obj.location = t.location
        obj.rotation_euler = t.rotation_euler
        obj.scale = t.scale


def _build_node(node: Node, parent, order: int, coll, made: list, targets: dict) -> None:
    obj = new_sdf_empty(node.name, node.kind, node.param_dict, coll)
    made.append(obj)
    targets[("object", node.name)] = obj    # Blender may have suffixed the name (one taken in the file)
    if parent is not None:
        obj.parent = parent                 # matrix_parent_inverse stays identity: local = TRS
    obj.sdf.order = order
    _apply_transform(obj, node.transform)
    m = node.material
    obj.sdf.color = m.color
    obj.sdf.roughness = m.roughness
    obj.sdf.checker_color = m.checker_color
    obj.sdf.checker_size = m.checker_size
    for i, child in enumerate(node.children):
        _build_node(child, obj, i, coll, made, targets)


def build_scene(model: Scene, scene=None, collection_name: str | None = None, camera: bool = True,
                world: bool = True, render: bool = True) -> list:
    """Create the model's objects in `scene` (default: the context scene). Returns the new objects.

    With `camera`, `world` and `render` (the defaults) the scene's camera, world and render
    settings (resolution, samples, shadows, ambient occlusion, fog) are the preset's; without,
    the scene keeps its own. Lights always come with the preset. On an error half way,
    everything created so far is removed again: the scene is untouched.
    """
    scene = scene or bpy.context.scene
    made: list = []
    targets: dict = {}                       # (target, the preset's name) -> the object made for it
    coll = None
    try:
        coll = _collection(collection_name or model.name, scene)
        for i, root in enumerate(model.objects):
            _build_node(root, None, i, coll, made, targets)
        if camera or scene.camera is None:
            made.append(_build_camera(model, scene, coll))
        for i, li in enumerate(model.lights):
            obj = _build_light(li, coll)
            obj[ORDER_KEY] = i
            made.append(obj)
            targets[("light", li.name)] = obj
        if world or scene.world is None:
            _apply_world(model, scene)
        if render:
            _apply_render(model, scene)
        if model.animation:
            from .animation import apply_animation
            apply_animation(model, scene, made, targets)
        scene[PRESET_NAME_KEY] = model.name
    except Exception:
        for obj in made:
            for idb in (obj, obj.data):
                ad = getattr(idb, "animation_data", None) if idb is not None else None
                if ad is not None and ad.action is not None and ad.action.users <= 1:
                    bpy.data.actions.remove(ad.action)
            data = obj.data
            bpy.data.objects.remove(obj)
            if data is not None and data.users == 0:
                (bpy.data.cameras if isinstance(data, bpy.types.Camera) else bpy.data.lights).remove(data)
        if coll is not None:
            bpy.data.collections.remove(coll)
        raise
    return made


def _build_camera(model: Scene, scene, coll):
    c = model.camera
    cam = bpy.data.cameras.new(f"{model.name} Camera")
    cam.type = c.type
    cam.lens = c.lens
    cam.ortho_scale = c.ortho_scale
    cam.sensor_width = c.sensor_width
    cam.sensor_height = c.sensor_height
    cam.sensor_fit = c.sensor_fit
    cam.shift_x = c.shift_x
    cam.shift_y = c.shift_y
    cam.clip_start = c.clip_start
    cam.clip_end = c.clip_end
    obj = bpy.data.objects.new(f"{model.name} Camera", cam)
    obj.rotation_mode = "XYZ"
    obj.location = c.location
    obj.rotation_euler = c.rotation_euler
    coll.objects.link(obj)
    scene.camera = obj
    return obj


def _build_light(li, coll):
    light = bpy.data.lights.new(li.name, li.type)
    for key in light_data_fields(li.type):
        setattr(light, BPY_LIGHT_PROPS.get(key, key), getattr(li, key))
    obj = bpy.data.objects.new(li.name, light)
    obj.rotation_mode = "XYZ"
    obj.location = li.location
    obj.rotation_euler = li.rotation_euler
    coll.objects.link(obj)
    return obj


def ensure_world_nodes(world):
    """The world's Background node, made if it has none: on 4.2 and 4.5 `worlds.new` gives a world
    without a node tree, which renders its plain colour at strength 1 (5.0 always has nodes)."""
    bg = world_background(world)
    if bg is not None:
        return bg
    if getattr(world, "node_tree", None) is None and hasattr(world, "use_nodes"):
        world.use_nodes = True          # the default tree: Background -> World Output
        bg = world_background(world)
        if bg is not None:
            return bg
    tree = getattr(world, "node_tree", None)
    if tree is None:
        return None
    bg = tree.nodes.new("ShaderNodeBackground")
    out = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputWorld"), None) \
        or tree.nodes.new("ShaderNodeOutputWorld")
    tree.links.new(bg.outputs["Background"], out.inputs["Surface"])
    return bg


def _apply_world(model: Scene, scene):
    if scene.world is None:
        scene.world = bpy.data.worlds.new("World")
    w = scene.world
    w.color = model.world.color
    bg = ensure_world_nodes(w)
    if bg is not None:
        bg.inputs["Color"].default_value = (*model.world.color, 1.0)
        bg.inputs["Strength"].default_value = model.world.strength


def _apply_render(model: Scene, scene):
    r = model.render
    scene.render.resolution_x, scene.render.resolution_y = r.resolution
    scene.render.resolution_percentage = r.resolution_percentage
    if model.animation or not r.default_range:
        # a preset that animates, or names its range (a still keeps the scene's own range and frame);
        # start, end, start: Blender moves the other end when one passes it
        scene.frame_start = r.frame_start
        scene.frame_end = r.frame_end
        scene.frame_start = r.frame_start
        scene.frame_current = r.frame_start
    s = scene.sdf_preview
    for name in SCENE_RENDER_VALUES:          # (an enum of numbers holds them as text)
        setattr(s, name, str(getattr(r, name)) if RenderSettings.FIELDS[name].choices else getattr(r, name))
