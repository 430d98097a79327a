"""Animation in Blender: a preset's keys as F-curves (build), the F-curves read back as a preset's
keys (save), and which SDF objects a frame change may move (the live preview).

The channels and their meaning are core/animation.py's; here is only where each lives in
Blender's data: `location` on the object, `params.radius` at `sdf.params_sphere.radius`, a light's
`energy` on its light data.
"""
from __future__ import annotations


from ..core.animation import CHANNELS, INTERPOLATIONS, Track
from ..core.animation import channels as animation_channels
from ..core.scene import Scene, f32
from .properties import param_group_name


def data_path(target: str, kind: str, path: str) -> tuple[bool, str]:
    """Where a channel lives: (on the object's data?, its RNA path there)."""
    head, _, tail = path.partition(".")
    if target == "object" and head == "params":
        return False, f"sdf.{param_group_name(kind)}.{tail}"
    _kind, rna = CHANNELS[target][path]
    on_data = rna.startswith("data.")
    return on_data, rna[5:] if on_data else rna


def fcurves(idb) -> list:
    """The F-curves of an ID's action: the action's own list up to 4.3; the slot's channel bag of a
    layered action (4.4 and later; 5.0 has no `Action.fcurves`)."""
    ad = getattr(idb, "animation_data", None)
    if ad is None or ad.action is None:
        return []
    act = ad.action
    if getattr(act, "layers", None):
        from bpy_extras.anim_utils import action_get_channelbag_for_slot
        bag = action_get_channelbag_for_slot(act, ad.action_slot)
        return list(bag.fcurves) if bag is not None else []
    return list(act.fcurves)


def apply_animation(model: Scene, scene, made: list, targets: dict | None = None) -> None:
    """Key every track's values at its frames (one F-curve per component) with its interpolation,
    then evaluate the scene at its current frame, so the objects show that frame's pose. Only
    what the build made is keyed: the camera's tracks only where the preset's camera was built,
    never a camera of the user's."""
    if targets is None:
        targets = {(("light" if o.type == "LIGHT" else "object"), o.name): o for o in made}
    kinds = {n.name: n.kind for n in model.walk()}
    for tr in model.animation:
        if tr.target == "camera" and scene.camera not in made:
            continue
        obj = scene.camera if tr.target == "camera" else targets[(tr.target, tr.name)]
        on_data, rna = data_path(tr.target, kinds.get(tr.name, "") if tr.target == "object" else "", tr.path)
        idb = obj.data if on_data else obj
        owner_path, _, attr = rna.rpartition(".")
        owner = idb.path_resolve(owner_path) if owner_path else idb
        for frame, value in tr.keys:
            setattr(owner, attr, value)
            idb.keyframe_insert(rna, frame=frame)
        for fc in fcurves(idb):
            if fc.data_path == rna:
                for kp in fc.keyframe_points:
                    kp.interpolation = tr.interpolation
    scene.frame_set(scene.frame_current)


def read_animation(scene, model: Scene) -> tuple[tuple[Track, ...], list[str]]:
    """The keys of the scene's SDF objects, camera and lights as a preset holds them, and a line for
    each thing a preset cannot hold (a driver, custom Bezier handles, mixed interpolations, F-curve
    modifiers, axes keyed on different frames), saying what was saved instead."""
    tracks: list[Track] = []
    notes: list[str] = []
    targets = [("object", n.name, scene.objects.get(n.name), n.kind) for n in model.walk()]
    if scene.camera is not None and scene.camera.type == "CAMERA":
        targets.append(("camera", "", scene.camera, ""))
    targets += [("light", li.name, scene.objects.get(li.name), "") for li in model.lights]
    for target, name, obj, kind in targets:
        if obj is None:
            continue
        who = obj.name
        channels = animation_channels(target, kind)
        for idb in (obj, obj.data):
            ad = getattr(idb, "animation_data", None) if idb is not None else None
            if ad is not None:
                notes += [f"{who}: the driver on {d.data_path} is not saved (a preset holds keys, not drivers)"
                          for d in ad.drivers]
        handled = {id(obj): set(), id(obj.data): set()}
        direct = _reads_directly(target, obj)
        for path, vkind in channels.items():
            if not direct and path in ("location", "rotation_euler", "scale"):
                continue        # its transform is resolved from world matrices: its own keys do not say it
            on_data, rna = data_path(target, kind, path)
            idb = obj.data if on_data else obj
            handled[id(idb)].add(rna)
            curves = sorted((fc for fc in fcurves(idb) if fc.data_path == rna), key=lambda fc: fc.array_index)
            if curves:
                track = _track(target, name, path, vkind, idb, rna, curves, f"{who}: {path}", notes)
                if track is not None:
                    tracks.append(track)
        for idb in (obj, obj.data):
            other = sorted({fc.data_path for fc in fcurves(idb)} - handled.get(id(idb), set())) if idb else []
            if other:
                notes.append(f"{who}: the keys on {', '.join(other)} are not saved (a preset animates "
                             f"{', '.join(sorted(channels))})")
        notes += _moved_by_others(target, obj)
    return tuple(tracks), notes


def _reads_directly(target: str, obj) -> bool:
    """Whether the scene reader takes this object's transform from its own channels (as the
    preset's keys would set them) rather than from its world matrix."""
    from .extract import reads_directly, sdf_parent
    if target == "object":
        return reads_directly(obj, sdf_parent(obj))
    return obj.parent is None and obj.rotation_mode == "XYZ"


def _moved_by_others(target: str, obj) -> list[str]:
    """What else moves an object, which a preset's keys of its own channels do not carry: an
    animated parent it is not read relative to, NLA strips, constraints."""
    notes = []
    direct = _reads_directly(target, obj)
    p = obj.parent
    while p is not None and not direct:
        if _animates(p):
            notes.append(f"{obj.name}: moves with the animated parent '{p.name}', which a preset cannot hold; "
                         f"saved as this frame's pose")
            break
        p = p.parent
    ad = obj.animation_data
    if ad is not None and len(ad.nla_tracks):
        notes.append(f"{obj.name}: NLA strips are not saved (only the active action's keys)")
    if len(obj.constraints):
        notes.append(f"{obj.name}: constraints are not saved (saved as this frame's pose)")
    return notes


def _track(target, name, path, vkind, idb, rna, curves, who, notes) -> Track | None:
    owner_path, _, attr = rna.rpartition(".")
    owner = idb.path_resolve(owner_path) if owner_path else idb
    static = getattr(owner, attr)
    frames = sorted({float(kp.co[0]) for fc in curves for kp in fc.keyframe_points})
    if not frames:
        return None
    points = [kp for fc in curves for kp in fc.keyframe_points]
    interps = sorted({kp.interpolation for kp in points})
    interp = interps[0] if len(interps) == 1 and interps[0] in INTERPOLATIONS else \
        ("BEZIER" if "BEZIER" in interps else "LINEAR")
    if interps != [interp]:
        notes.append(f"{who}: keys with {', '.join(interps)} interpolation saved as {interp}")
    if interp == "BEZIER" and any(kp.handle_left_type != "AUTO_CLAMPED" or kp.handle_right_type != "AUTO_CLAMPED"
                                  for kp in points):
        notes.append(f"{who}: custom Bezier handles saved as automatic ones")
    if any(len(fc.modifiers) for fc in curves):
        notes.append(f"{who}: F-curve modifiers are not saved")
    size = 3 if vkind == "vec3" else 1
    keyed = {fc.array_index for fc in curves}
    if size > 1 and any({float(kp.co[0]) for kp in fc.keyframe_points} != set(frames) for fc in curves):
        notes.append(f"{who}: axes keyed on different frames saved as keys on every keyed frame")
    by_index = {fc.array_index: fc for fc in curves}
    keys = []
    for f in frames:
        vals = [f32(by_index[i].evaluate(f)) if i in keyed else f32(static[i] if size > 1 else static)
                for i in range(size)]
        keys.append((f32(f), tuple(vals) if size > 1 else vals[0]))
    return Track(target, name, path, tuple(keys), interp, where=who)


def _animates(idb) -> bool:
    ad = getattr(idb, "animation_data", None)
    return ad is not None and (ad.action is not None or len(ad.drivers) > 0 or len(ad.nla_tracks) > 0)


def animated_objects(scene) -> set[str]:
    """The SDF objects a frame change may move or reshape: their own keys, NLA strips or drivers,
    a parent's, or a constraint (whose target may move)."""
    from .extract import sdf_objects
    out = set()
    for obj in sdf_objects(scene):
        p = obj
        while p is not None:
            if _animates(p) or len(p.constraints) > 0:
                out.add(obj.name)
                break
            p = p.parent
    return out
