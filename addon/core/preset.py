"""Presets: the JSON scene format of the contract, validated, loaded into and saved from Scene.

Every error names the file, the key and the value. Unknown keys are errors, so are
out-of-range and non-finite numbers. Writing goes to a temporary file that is renamed
over the target, so a failure never leaves a half-written preset.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from . import animation, catalog, customglsl
from .errors import PresetError
from .fields import Field, short, validate_record
from .fileio import atomic_write_text
from .held import MEMORY
from .mathutil import decompose_trs
from .scene import (LIGHT_COMMON, LIGHT_FIELDS, LIGHT_TYPES, MAX_FRAME, MAX_RESOLUTION, SPP_CHOICES, Camera,  # noqa: F401
                    Light, Material, Node, RenderSettings, Scene, Transform, World, f32_value)

FORMAT = "sdf-preview-preset"
VERSION = 1
PRESET_DIR = Path(__file__).resolve().parents[2] / "presets"
# the paper's four scenes, in the order of its tables: what the benchmark, the gallery and the studies
# render by default (presets/NAME.json each)
PAPER_SCENES = ("primitives", "columns", "temple", "sponza")

_TOP_KEYS = {"format", "version", "name", "description", "camera", "render", "world", "lights", "objects"}
# a record's keys are its described fields (core/scene.py)
_CAMERA_KEYS = {*Camera.FIELDS, "animation"}
_RENDER_KEYS = set(RenderSettings.FIELDS)
_WORLD_KEYS = set(World.FIELDS)
# a sun may give a location too (unsaved: a sun has only a direction)
_LIGHT_KEYS = {t: {"type", "name", "animation", *LIGHT_COMMON, *fields, *(("location",) if t == "SUN" else ())}
               for t, fields in LIGHT_FIELDS.items()}
_OBJECT_KEYS = {"name", "kind", "params", "location", "rotation_euler", "scale", "material", "parent", "animation"}
_CHANNEL_KEYS = {"keys", "interpolation"}
_MATERIAL_KEYS = set(Material.FIELDS)
# the numbers a preset holds that are no record's field: an animation key's frame, a matrix entry
_KEY_FRAME = Field("frame", "float", 0.0, -MAX_FRAME, MAX_FRAME, description="a key's frame")
_MATRIX_ENTRY = Field("matrix", "float", 0.0, description="an entry of a 4x4 matrix")
#: bytes of UTF-8 an object or light name may have: Blender 4.2 keeps 63 (5.0: 255); more are cut
MAX_NAME_BYTES = 63
#: operators nested deeper than this are refused (the GLSL compiler, flatten and the loaders recurse)
MAX_DEPTH = 100


def resolve(name_or_path: str | os.PathLike) -> Path:
    """A path to an existing file, or the name of a preset in presets/ (with or without .json)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    for cand in (PRESET_DIR / f"{name_or_path}.json", PRESET_DIR / str(name_or_path)):
        if cand.is_file():
            return cand
    known = ", ".join(sorted(q.stem for q in PRESET_DIR.glob("*.json")))
    raise PresetError(f"preset {str(name_or_path)!r} not found: no such file, and no presets/{p.stem}.json "
                      f"(built-in presets: {known})")


def load(name_or_path: str | os.PathLike) -> Scene:
    path = resolve(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise PresetError(f"{path}: cannot read the preset: {e.strerror}") from None
    except UnicodeDecodeError:
        raise PresetError(f"{path}: not a UTF-8 text file; a preset is JSON") from None
    return loads(text, str(path))


def loads(text: str, source: str = "<preset>") -> Scene:
    try:
        data = json.loads(text, parse_constant=float, parse_int=_parse_int)  # NaN, +-Infinity: found below
    except json.JSONDecodeError as e:
        what = "truncated JSON" if e.pos >= len(text.rstrip()) else "malformed JSON"
        raise PresetError(f"{source}:{e.lineno}:{e.colno}: {what}: {e.msg}") from None
    except RecursionError:
        raise PresetError(f"{source}: the JSON is nested too deep to read (lists or objects inside each other "
                          f"thousands of levels deep); a preset nests a few levels") from None
    except ValueError as e:                                   # _parse_int's
        raise PresetError(f"{source}: {e}") from None
    _reject_nonfinite(data, source)
    return from_dict(data, source)


def _parse_int(text: str):
    """A JSON integer. One of more than 20 digits is no count, size or coordinate a preset holds
    (and Python refuses to read more than 4,300): an error that says so, not a traceback or inf."""
    digits = text.lstrip("-")
    if len(digits) > 20:
        raise ValueError(f"an integer of {len(digits)} digits ({text[:12]}...); write a number of a sensible size")
    return int(text)


_JSON_CONSTANT = {"nan": "NaN", "inf": "Infinity", "-inf": "-Infinity"}


def _reject_nonfinite(data, source: str) -> None:
    """The first NaN, Infinity or -Infinity of the parsed preset as an error that says where it is,
    written as validation writes places (`objects[0] 'Ball'.params.radius`, `lights[1].energy`)."""
    def walk(value, where):
        if isinstance(value, float) and not math.isfinite(value):
            raise PresetError(f"{source}: {where or 'the whole file'}: non-finite number {_JSON_CONSTANT[repr(value)]} is not "
                              f"allowed in a preset; write a finite number")
        if isinstance(value, dict):
            for key, item in value.items():
                walk(item, f"{where}.{key}" if where else str(key))
        elif isinstance(value, list):
            for i, item in enumerate(value):
                name = item.get("name") if where == "objects" and isinstance(item, dict) else None
                walk(item, f"{where}[{i}]" + (f" {name!r}" if isinstance(name, str) and name else ""))
    walk(data, "")


# ---- validation helpers -----------------------------------------------------------

class _V:
    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, msg: str):
        raise PresetError(f"{self.source}: {where}: {msg}")

    def obj(self, value, where, allowed: set[str], required=()):
        if not isinstance(value, dict):
            self.fail(where, f"must be an object, got {short(value)}")
        unknown = sorted(set(value) - allowed)
        if unknown:
            self.fail(where, f"unknown key {unknown[0]!r} (allowed: {', '.join(sorted(allowed))})")
        for r in required:
            if r not in value:
                self.fail(where, f"missing key '{r}'")
        return value

    def field(self, fd, value, where):
        """A described value (core/fields.py), rounded to float32 as the scene stores it."""
        try:
            return f32_value(fd.validate(value, where))
        except PresetError as e:
            raise PresetError(f"{self.source}: {e}") from None

    def record(self, cls, raw: dict, where: str, keys=None) -> dict:
        """The described fields of a record (camera, render, world, light, material) that `raw`
        gives, validated and rounded to float32: keyword arguments for `cls`."""
        try:
            return {name: f32_value(v) for name, v in validate_record(cls, raw, where, keys).items()}
        except PresetError as e:
            raise PresetError(f"{self.source}: {e}") from None

    def name(self, value, where):
        """A name Blender can hold as it is: an ID name of at most MAX_NAME_BYTES bytes of UTF-8
        (Blender 4.2's limit; longer names it cuts, and the cut name no longer matches), no control
        characters (a NUL ends it), no lone surrogates (not UTF-8)."""
        self.string(value, where)
        try:
            size = len(value.encode("utf-8"))
        except UnicodeEncodeError:
            self.fail(where, f"{short(value)} is not valid Unicode (a lone surrogate); write the name in UTF-8")
        if size > MAX_NAME_BYTES:
            self.fail(where, f"is {size} bytes of UTF-8; Blender keeps at most {MAX_NAME_BYTES}: use a shorter name")
        bad = next((c for c in value if ord(c) < 32 or ord(c) == 127), None)
        if bad is not None:
            self.fail(where, f"holds the control character U+{ord(bad):04X}; Blender names cannot: remove it")
        return value

    def string(self, value, where, choices=None):
        if not isinstance(value, str) or not value:
            self.fail(where, f"must be a non-empty string, got {short(value)}")
        if choices is not None and value not in choices:
            self.fail(where, f"is {value!r}, expected one of {', '.join(choices)}")
        return value


def too_deep(children: dict) -> tuple | None:
    """(node, its parent, the operators above it) of the first node under more than MAX_DEPTH
    operators, or None; `children` maps a parent's name (None: the roots) to its operands' names.
    Without recursion: a chain thousands deep is one line, not a RecursionError."""
    depth = {n: 0 for n in children.get(None, [])}
    todo = list(depth)
    while todo:
        n = todo.pop()
        for c in children.get(n, []):
            if c not in depth:
                depth[c] = depth[n] + 1
                if depth[c] > MAX_DEPTH:
                    return c, n, depth[c]
                todo.append(c)
    return None


def _default_name(stem: str) -> str:
    """A file's stem as a scene name Blender keeps: control characters and surrogates dropped, cut
    to MAX_NAME_BYTES of UTF-8 at a character boundary."""
    clean = "".join(c for c in stem if ord(c) >= 32 and ord(c) != 127 and not 0xD800 <= ord(c) <= 0xDFFF)
    return clean.encode("utf-8")[:MAX_NAME_BYTES].decode("utf-8", "ignore") or "Untitled"


def from_dict(data: Any, source: str = "<preset>") -> Scene:
    v = _V(source)
    v.obj(data, "top level", _TOP_KEYS, required=("format", "version", "camera", "objects"))
    if data["format"] != FORMAT:
        v.fail("format", f"is {short(data['format'])}, expected \"{FORMAT}\"")
    if data["version"] != VERSION:
        v.fail("version", f"is {short(data['version'])}; this add-on reads version {VERSION}")
    name = v.name(data["name"], "name") if "name" in data else _default_name(Path(source).stem)
    camera = _camera(v, data["camera"])
    render = _render(v, data.get("render", {}))
    world = _world(v, data.get("world", {}))
    lights_raw = data.get("lights", [])
    if not isinstance(lights_raw, list):
        v.fail("lights", f"must be a list, got {short(lights_raw)}")
    lights = tuple(_light(v, raw, i) for i, raw in enumerate(lights_raw))
    objects = _objects(v, data["objects"])
    lights = _unique_light_names(v, lights_raw, lights, objects)
    tracks = _scene_tracks(v, data, lights, objects)
    return Scene(name=name, camera=camera, lights=lights, world=world, render=render, objects=objects,
                 animation=tracks)


# ---- animation ----------------------------------------------------------------------

def _scene_tracks(v: _V, data: dict, lights, objects) -> tuple:
    tracks: list = []
    cam = data["camera"]

    def channel(fd):
        return lambda x, w: v.field(fd, x, w)
    placement = {name: channel(Transform.FIELDS[name]) for name in ("location", "rotation_euler")}
    if "animation" in cam:
        tracks += _tracks(v, cam["animation"], "camera.animation", "camera", "", {
            **placement, "lens": channel(Camera.FIELDS["lens"])})
    for i, (raw, li) in enumerate(zip(data.get("lights", []), lights)):
        if "animation" in raw:
            tracks += _tracks(v, raw["animation"], f"lights[{i}].animation", "light", li.name, {
                **placement, "color": channel(Light.FIELDS["color"]), "energy": channel(Light.FIELDS["energy"])})
    nodes = {n.name: n for root in objects for n in root.walk()}
    for i, raw in enumerate(data["objects"]):
        if "animation" not in raw:
            continue
        node = nodes[raw["name"]]
        spec = node.spec
        channels = {**placement, "scale": channel(Transform.FIELDS["scale"]),
                    "material.color": channel(Material.FIELDS["color"]),
                    "material.roughness": channel(Material.FIELDS["roughness"])}
        for path in animation.channels("object", spec.name):
            if path.startswith("params."):
                channels[path] = (lambda name: lambda x, w: _param_value(spec, name, x, w))(path[7:])
        tracks += _tracks(v, raw["animation"], f"objects[{i}] {node.name!r}.animation", "object", node.name, channels)
    return tuple(tracks)


def _param_value(spec, name, value, where):
    out = spec.validate_params({name: value}, where)[name]
    return tuple(out) if isinstance(out, (list, tuple)) else out


def _tracks(v: _V, raw, where: str, target: str, name: str, channels: dict) -> list:
    if not isinstance(raw, dict):
        v.fail(where, f"must be an object of channels ({', '.join(channels)}), got {short(raw)}")
    out = []
    for path, chan in raw.items():
        w = f"{where}.{path}"
        if path not in channels:
            v.fail(where, f"unknown channel {path!r} (animatable: {', '.join(channels)})")
        v.obj(chan, w, _CHANNEL_KEYS, required=("keys",))
        interpolation = v.string(chan.get("interpolation", animation.DEFAULT_INTERPOLATION), f"{w}.interpolation",
                                 animation.INTERPOLATIONS)
        keys = chan["keys"]
        if not isinstance(keys, list) or not keys:
            v.fail(f"{w}.keys", f"must be a non-empty list of [frame, value], got {short(keys)}")
        parsed, last = [], None
        for k, key in enumerate(keys):
            if not isinstance(key, list) or len(key) != 2:
                v.fail(f"{w}.keys[{k}]", f"must be [frame, value], got {short(key)}")
            frame = v.field(_KEY_FRAME, key[0], f"{w}.keys[{k}][0]")
            if last is not None and frame <= last:
                v.fail(f"{w}.keys[{k}][0]", f"frame {frame:g} is not after the key before it ({last:g}); "
                                            f"list keys in frame order, one per frame")
            last = frame
            try:
                value = channels[path](key[1], f"{w}.keys[{k}][1]")
            except PresetError as e:
                msg = str(e)
                raise PresetError(msg if msg.startswith(v.source) else f"{v.source}: {msg}") from None
            parsed.append((frame, value))
        out.append(animation.Track(target, name, path, tuple(parsed), interpolation, where=f"{v.source}: {w}"))
    return out


def _camera(v: _V, raw) -> Camera:
    v.obj(raw, "camera", _CAMERA_KEYS)
    cam = Camera(**v.record(Camera, raw, "camera"))
    if cam.clip_end <= cam.clip_start:
        v.fail("camera.clip_end", f"is {cam.clip_end}, must be greater than clip_start {cam.clip_start}")
    return cam


def _render(v: _V, raw) -> RenderSettings:
    v.obj(raw, "render", _RENDER_KEYS)
    r = RenderSettings(**v.record(RenderSettings, raw, "render"))
    if r.frame_end < r.frame_start:
        v.fail("render.frame_end", f"is {r.frame_end}, before frame_start {r.frame_start}")
    return r


def _world(v: _V, raw) -> World:
    v.obj(raw, "world", _WORLD_KEYS)
    return World(**v.record(World, raw, "world"))


def _unique_light_names(v: _V, lights_raw, lights, objects) -> tuple:
    """In Blender lights and SDF empties are objects, one per name: a light named like an object or
    another light would take its name with a suffix, and its keys or energy would land on the
    other. A name given twice is an error; a default name (`Point0`) that is taken gets a suffix."""
    import dataclasses
    taken = {n.name: f"objects '{n.name}'" for root in objects for n in root.walk()}
    for i, raw in enumerate(lights_raw):
        if isinstance(raw, dict) and "name" in raw:
            name = lights[i].name
            if name in taken:
                v.fail(f"lights[{i}].name", f"{name!r} is also the name of {taken[name]}; Blender keeps one "
                                            f"object per name: rename one of them")
            taken[name] = f"lights[{i}]"
    out = []
    for i, (raw, li) in enumerate(zip(lights_raw, lights)):
        if isinstance(raw, dict) and "name" not in raw and li.name in taken:
            base, k = li.name, 1
            while f"{base}.{k:03d}" in taken:
                k += 1
            li = dataclasses.replace(li, name=f"{base}.{k:03d}")
        if not (isinstance(raw, dict) and "name" in raw):
            taken[li.name] = f"lights[{i}]"
        out.append(li)
    return tuple(out)


def _light(v: _V, raw, i: int) -> Light:
    where = f"lights[{i}]"
    if not isinstance(raw, dict):
        v.fail(where, f"must be an object, got {short(raw)}")
    if "type" not in raw:
        v.fail(where, "missing key 'type'")
    ltype = v.field(Light.FIELDS["type"], raw["type"], f"{where}.type")
    v.obj(raw, f"{where} ({ltype})", _LIGHT_KEYS[ltype])
    kw: dict[str, Any] = {"name": raw.get("name", f"{ltype.title()}{i}")}
    if "name" in raw:
        v.name(raw["name"], f"{where}.name")
    return Light(**kw, **v.record(Light, raw, where))


def _material(v: _V, raw, where) -> Material:
    v.obj(raw, where, _MATERIAL_KEYS)
    return Material(**v.record(Material, raw, where))


def _objects(v: _V, raw) -> tuple[Node, ...]:
    if not isinstance(raw, list):
        v.fail("objects", f"must be a list, got {short(raw)}")
    entries = []
    names: dict[str, int] = {}
    for i, o in enumerate(raw):
        where = f"objects[{i}]"
        v.obj(o, where, _OBJECT_KEYS, required=("name", "kind"))
        name = v.name(o["name"], f"{where}.name")
        where = f"objects[{i}] {name!r}"
        if name in names:
            v.fail(where, f"duplicate name (also objects[{names[name]}])")
        names[name] = i
        try:
            spec = catalog.get(v.string(o["kind"], f"{where}.kind"))
        except PresetError as e:
            v.fail(f"{where}.kind", str(e))
        raw = o.get("params", {})
        if isinstance(raw, dict):             # a file a node reads: relative to the preset's folder
            raw = {k: (_resolve_path(x, v.source) if k in _path_params(spec) and isinstance(x, str) and x.strip()
                       else x) for k, x in raw.items()}
        try:
            params = spec.validate_params(raw, f"{where}.params")
        except PresetError as e:
            raise PresetError(f"{v.source}: {e}") from None
        for p in spec.params:
            if p.unit == "path" and p.name not in raw:       # (a default is absolute already)
                params[p.name] = _resolve_path(params[p.name], v.source)
        transform = Transform(
            location=v.field(Transform.FIELDS["location"], o.get("location", [0, 0, 0]), f"{where}.location"),
            rotation_euler=v.field(Transform.FIELDS["rotation_euler"], o.get("rotation_euler", [0, 0, 0]),
                                   f"{where}.rotation_euler"),
            scale=v.field(Transform.FIELDS["scale"], o.get("scale", [1, 1, 1]), f"{where}.scale"))
        material = _material(v, o.get("material", {}), f"{where}.material")
        parent = o.get("parent")
        if parent is not None:
            v.string(parent, f"{where}.parent")
        entries.append((name, spec, params, transform, material, parent, where))

    children: dict[str | None, list[str]] = {}
    for name, spec, params, transform, material, parent, where in entries:
        if parent is not None and parent not in names:
            v.fail(f"{where}.parent", f"names {parent!r}, which is not an object of this preset")
        if parent == name:
            v.fail(f"{where}.parent", "an object cannot be its own parent")
        children.setdefault(parent, []).append(name)
    by_name = {e[0]: e for e in entries}

    for name, spec, *_rest in entries:
        kids = children.get(name, [])
        where = by_name[name][6]
        if spec.category == catalog.PRIMITIVE and kids:
            v.fail(where, f"is a primitive ('{spec.name}') but has children ({', '.join(kids)}); "
                          f"only operators take operands")

    deep = too_deep(children)
    if deep is not None:
        c, n, d = deep
        v.fail(by_name[c][6], f"is nested under {d} operators (below {n!r}); operators nest at most {MAX_DEPTH} "
                              f"deep here: flatten the chain (a union takes any number of operands)")

    def build(name: str, stack: tuple[str, ...]) -> Node:
        if name in stack:
            v.fail(by_name[name][6], f"parent cycle: {' -> '.join(stack + (name,))}")
        _, spec, params, transform, material, _parent, _where = by_name[name]
        kids = tuple(build(c, stack + (name,)) for c in children.get(name, []))
        return Node(name=name, kind=spec.name,
                    params=tuple((p.name, params[p.name]) for p in spec.params),
                    transform=transform, material=material, children=kids)

    roots = tuple(build(n, ()) for n in children.get(None, []))
    reached = {n.name for r in roots for n in r.walk()}
    missing = [e[0] for e in entries if e[0] not in reached]
    if missing:
        v.fail(by_name[missing[0]][6], "is part of a parent cycle and never reached from a root")
    return roots


# ---- writing ------------------------------------------------------------------------

def _clean(x):
    """Shortest decimal that round-trips through float32: what the user typed, not 0.1000000015."""
    if isinstance(x, bool) or isinstance(x, int):
        return x
    if isinstance(x, float):
        val = float(str(np.float32(x)))
        return int(val) if val.is_integer() and abs(val) < 1e15 else val
    if isinstance(x, (list, tuple)):
        return [_clean(e) for e in x]
    if isinstance(x, dict):
        return {k: _clean(e) for k, e in x.items()}
    return x


_CUSTOM_SLOTS = set(customglsl.FLOAT_SLOTS + customglsl.VECTOR_SLOTS)


def _path_params(spec) -> set[str]:
    return {p.name for p in spec.params if p.unit == "path"}


def _resolve_path(value: str, source: str) -> str:
    """A path in a preset, relative to the preset's folder (to the working folder for a preset that
    is not a file)."""
    path = Path(value).expanduser()
    if path.is_absolute():
        return str(path)
    src = Path(source)
    # (a preset about to be written, as save checks it, is a path too: its folder exists)
    near = src.is_file() or (src.suffix.lower() == ".json" and src.parent.is_dir())
    return str((src.parent / path).resolve()) if near else str(path.resolve())


def to_dict(scene: Scene, folder: Path | None = None) -> dict:
    """The preset's JSON object; `folder`: where it will lie (its nodes' relative files are there)."""
    cam = scene.camera
    camera = {"location": list(cam.location), "rotation_euler": list(cam.rotation_euler), "type": cam.type,
              "lens": cam.lens, "ortho_scale": cam.ortho_scale, "sensor_width": cam.sensor_width,
              "sensor_height": cam.sensor_height, "sensor_fit": cam.sensor_fit, "shift_x": cam.shift_x,
              "shift_y": cam.shift_y, "clip_start": cam.clip_start, "clip_end": cam.clip_end}
    if cam.matrix_override is not None:
        loc, rot, _ = decompose_trs(cam.matrix())
        camera["location"], camera["rotation_euler"] = list(loc), list(rot)
    r = scene.render
    # every render setting (a still's default range left out)
    render = {name: list(v) if isinstance(v, tuple) else v for name in RenderSettings.FIELDS
              if name not in ("frame_start", "frame_end") for v in [getattr(r, name)]}
    if not r.default_range:
        render.update(frame_start=r.frame_start, frame_end=r.frame_end)
    world = {"color": list(scene.world.color), "strength": scene.world.strength}
    lights = [_light_dict(li) for li in scene.lights]
    tracks: dict[tuple[str, str], dict] = {}
    for tr in scene.animation:
        chan = {"keys": [[f, list(val) if isinstance(val, tuple) else val] for f, val in tr.keys]}
        if tr.interpolation != animation.DEFAULT_INTERPOLATION:
            chan["interpolation"] = tr.interpolation
        tracks.setdefault((tr.target, tr.name), {})[tr.path] = chan
    if ("camera", "") in tracks:
        camera["animation"] = tracks[("camera", "")]
    for d in lights:
        if ("light", d["name"]) in tracks:
            d["animation"] = tracks[("light", d["name"])]
    objects: list[dict] = []

    def emit(node: Node, parent: str | None):
        spec = node.spec
        t = node.transform
        loc, rot, scale = (t.location, t.rotation_euler, t.scale) if t.matrix_override is None \
            else decompose_trs(t.matrix())
        o = {"name": node.name, "kind": node.kind}
        if parent is not None:
            o["parent"] = parent
        if spec.params:
            o["params"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in node.params}
            file = o["params"].get("file")
            if isinstance(file, str) and folder is not None and not Path(file).is_absolute() and \
                    not file.startswith(MEMORY):
                file = str(folder / file)
            fn = spec.custom_function({**o["params"], "file": file}) if spec.custom is not None else None
            if fn is not None:                # a custom node's values under its function's names
                slots = {slot: name for name, slot in fn.aliases.items()}
                o["params"] = {slots.get(k, k): x for k, x in o["params"].items()
                               if k in slots or k not in _CUSTOM_SLOTS}
        o.update({"location": list(loc), "rotation_euler": list(rot), "scale": list(scale)})
        if spec.category == catalog.PRIMITIVE:
            m = node.material
            o["material"] = {"color": list(m.color), "roughness": m.roughness}
            if m.has_checker:
                o["material"].update(checker_color=list(m.checker_color), checker_size=m.checker_size)
        if ("object", node.name) in tracks:
            o["animation"] = tracks[("object", node.name)]
        objects.append(o)
        for c in node.children:
            emit(c, node.name)

    for root in scene.objects:
        emit(root, None)
    return _clean({"format": FORMAT, "version": VERSION, "name": scene.name, "camera": camera,
                   "render": render, "world": world, "lights": lights, "objects": objects})


def _light_dict(li: Light) -> dict:
    loc, rot = li.location, li.rotation_euler
    if li.matrix_override is not None:
        loc, rot, _ = decompose_trs(li.matrix())
    values = {"location": loc, "rotation_euler": rot, "color": li.color}
    d = {"type": li.type, "name": li.name}
    for key in LIGHT_COMMON + LIGHT_FIELDS[li.type]:
        d[key] = list(values[key]) if key in values else getattr(li, key)
    return d


# ---- the same checks for values that come from elsewhere (Blender's properties) ----------------

def check_material(m: Material, where: str) -> Material:
    """A material's values through the preset's own check; `where` names the object."""
    raw = {"color": list(m.color), "roughness": m.roughness, "checker_color": list(m.checker_color),
           "checker_size": m.checker_size}
    return _material(_V(where), raw, "material")


def check_light(li: Light, where: str) -> Light:
    """A light's values (energy, colour, size, angle, placement) through the preset's own check;
    the light itself is returned (a sun keeps the location a preset does not save)."""
    _light(_V(where), {k: v for k, v in _light_dict(li).items() if k != "name"}, 0)
    if li.matrix_override is not None:
        check_transform({"matrix": li.matrix_override}, where)
    return li


def check_world(w: World, where: str) -> World:
    return _world(_V(where), {"color": list(w.color), "strength": w.strength})


def check_transform(values: dict, where: str) -> None:
    """Location, rotation and scale (and a matrix, if given) finite and within float32."""
    v = _V(where)
    for key in ("location", "rotation_euler", "scale"):
        if key in values:
            v.field(Transform.FIELDS[key], list(values[key]), key)
    if "matrix" in values:
        for i, x in enumerate(np.asarray(values["matrix"], dtype=np.float64).ravel()):
            v.field(_MATRIX_ENTRY, float(x), f"matrix[{i}]")


def dumps(scene: Scene, folder: Path | None = None) -> str:
    return json.dumps(to_dict(scene, folder), indent=2) + "\n"


def _relative_to(file: str, folder: Path) -> str:
    """A node's file as a preset names it: relative to the preset's folder where the file lies in it,
    below it, or beside it (under the folder's parent: `../assets/rock.ply`), so that the folder moves
    to a farm whole; absolute otherwise (a file elsewhere on this machine, another drive)."""
    path = Path(file)
    if not path.is_absolute():
        return file
    folder = folder.resolve()
    try:
        path.relative_to(folder.parent)
        return Path(os.path.relpath(path, folder)).as_posix()
    except ValueError:
        return file


def _paths_beside(scene: Scene, path: Path) -> Scene:
    """The files the nodes read, as the preset at `path` names them: mesh nodes whose geometry is held
    in memory (a Blender object's) get it written as a PLY beside the preset, custom nodes whose code
    is (a text block's) as a .glsl, each named after the preset and the node; every file is named
    relative to the preset where it lies near it (_relative_to)."""
    import dataclasses

    from . import catalog, grids, meshfile
    from .scene import Node

    def fix(node: Node) -> Node:
        kids = tuple(fix(c) for c in node.children)
        params = dict(node.params)
        file = params.get("file") if isinstance(params.get("file"), str) else ""
        held = grids.remembered_mesh(file)
        code = customglsl.remembered_code(file)
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in node.name)
        if held is not None:
            ply = path.with_name(f"{path.stem}_{safe}.ply")
            meshfile.write_mesh_ply(ply, *held)
            params["file"] = ply.name
        elif code is not None:                # a text block's code: a .glsl beside the preset
            glsl = path.with_name(f"{path.stem}_{safe}.glsl")
            atomic_write_text(glsl, code)
            params["file"] = glsl.name
        else:
            for prm in catalog.get(node.kind).params:
                if prm.unit == "path" and isinstance(params.get(prm.name), str):
                    params[prm.name] = _relative_to(params[prm.name], path.parent)
        if kids == node.children and params == dict(node.params):
            return node
        return dataclasses.replace(node, params=tuple((k, params[k]) for k, _ in node.params), children=kids)
    return dataclasses.replace(scene, objects=tuple(fix(n) for n in scene.objects))


def save(scene: Scene, path: str | os.PathLike) -> Path:
    """Write the preset, once it is known to load again: a scene holding a value the loader
    refuses (a NaN from Blender, a name Blender cut) is not saved, with the loader's line."""
    scene = _paths_beside(scene, Path(path))
    text = dumps(scene, Path(path).parent)
    try:
        loads(text, str(path))
    except PresetError as e:
        msg = str(e).split(": ", 1)[-1]
        raise PresetError(f"{path}: not saved, the preset would not load: {msg}") from None
    return atomic_write_text(Path(path), text)
