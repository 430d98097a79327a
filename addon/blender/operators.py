"""Operators of the contract (sdf.*). Heavy modules are imported inside execute.

In the interface every GL call runs on the GL thread (blender/glthread.py): the refresh while
the preview is off and the export are queued there and waited for modally (GLTask: a progress
bar, Esc cancels the export); in background mode (`blender -b`, the bpy module) they
run at once on the calling thread, which has no Blender GL context to disturb.
"""
from __future__ import annotations

from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper
from bpy_extras.object_utils import AddObjectHelper, add_object_align_init

from ..core import catalog
from ..core.errors import SDFError
from .glthread import GLTask
from .properties import BLEND_RELATIVE


def is_operator_object(obj) -> bool:
    return (obj is not None and obj.type == "EMPTY" and obj.sdf.kind != "NONE"
            and catalog.get(obj.sdf.kind).category != catalog.PRIMITIVE)


def _editable_scene(context) -> bool:
    return context.scene is not None and context.scene.library is None


def _cancel(op, message) -> set:
    """The operator's failure: one line in Blender's status bar and info log, and CANCELLED, so no
    undo step is pushed. Every action below validates in full before it changes the scene (and
    build_scene removes what it made if it fails half way), so the user's scene is as it was."""
    op.report({"ERROR"}, str(message))
    return {"CANCELLED"}


def _attempt(op, action, then) -> set:
    """`then(action())`, or, if the action raises an SDFError (a bad file, a shader error, an
    unwritable path), the error reported on the operator and CANCELLED."""
    try:
        result = action()
    except SDFError as e:
        return _cancel(op, e)
    return then(result)


def file_path_property(description: str):
    """A file browser's path (ImportHelper's, ExportHelper's): `//` stays relative to the .blend."""
    return StringProperty(subtype="FILE_PATH", options=BLEND_RELATIVE, name="File Path", description=description)


def file_filter_property(glob: str):
    """A file browser's filter: which files it lists (`*.json`, `*.exr;*.png`)."""
    return StringProperty(default=glob, options={"HIDDEN"})


class _NeedsScene:
    """Operators that read the scene (and write files, or the preview image), never its data."""

    @classmethod
    def poll(cls, context):
        return context.scene is not None


class SDF_OT_add_primitive(bpy.types.Operator, AddObjectHelper):
    """Add an SDF node (a primitive or an operator) as an empty at the 3D cursor; with an operator
    selected, the new node becomes its last operand"""
    bl_idname = "sdf.add_primitive"
    bl_label = "Add SDF Node"
    bl_options = {"REGISTER", "UNDO"}

    kind: EnumProperty(name="Kind", items=[(k.name, k.label, k.description) for k in catalog.kinds()],
                       description="The node to add")

    @classmethod
    def poll(cls, context):
        return _editable_scene(context) and (context.mode == "OBJECT" or bpy.app.background)

    def execute(self, context):
        from .build import new_sdf_empty
        spec = catalog.get(self.kind)
        parent = context.active_object
        if not (is_operator_object(parent) and parent.select_get()):
            parent = None
        coll = parent.users_collection[0] if parent is not None else context.collection
        obj = new_sdf_empty(spec.label, spec.name, collection=coll)
        obj.matrix_world = add_object_align_init(context, self)     # Align, Location, Rotation as for any object
        if parent is not None:
            world = obj.matrix_world.copy()
            obj.parent = parent
            obj.matrix_parent_inverse = parent.matrix_world.inverted()
            obj.matrix_world = world
            siblings = [c.sdf.order for c in parent.children if c is not obj]
            obj.sdf.order = max(siblings, default=-1) + 1
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {"FINISHED"}


class SDF_OT_move_operand(bpy.types.Operator):
    """Move the active node earlier or later among its operator's operands (for a subtraction the
    first operand is the one the others are cut from)"""
    bl_idname = "sdf.move_operand"
    bl_label = "Move Operand"
    bl_options = {"REGISTER", "UNDO"}

    direction: EnumProperty(items=[("UP", "Up", "Earlier"), ("DOWN", "Down", "Later")], name="Direction",
                            description="Earlier or later among the operands")
    name: StringProperty(name="Operand", description="The operand to move (default: the active object)")

    @classmethod
    def poll(cls, context):
        return _editable_scene(context)

    def execute(self, context):
        obj = bpy.data.objects.get(self.name) if self.name else context.active_object
        if obj is None or obj.parent is None or not is_operator_object(obj.parent):
            return _cancel(self, "The node to move must be an operand of an SDF operator: select an empty "
                                 "parented to an operator")
        from .extract import operand_key
        ordered = sorted(obj.parent.children, key=operand_key)
        i = ordered.index(obj)
        j = i - 1 if self.direction == "UP" else i + 1
        if 0 <= j < len(ordered):
            ordered[i], ordered[j] = ordered[j], ordered[i]
        for k, c in enumerate(ordered):
            c.sdf.order = k
        return {"FINISHED"}


class SDF_OT_custom_defaults(bpy.types.Operator):
    """Set the active Custom GLSL node's values to the defaults its code gives (the comment after each
    parameter: 'float radius /* 0.5 */'); values without one become 0"""
    bl_idname = "sdf.custom_defaults"
    bl_label = "Use the Code's Defaults"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return _editable_scene(context) and obj is not None and obj.type == "EMPTY" and \
            obj.sdf.kind != "NONE" and catalog.get(obj.sdf.kind).custom is not None

    def execute(self, context):
        from ..core import customglsl
        from .extract import custom_function
        from .properties import set_param_values
        obj = context.active_object
        spec = catalog.get(obj.sdf.kind)
        try:
            fn = custom_function(obj)
        except SDFError as e:
            return _cancel(self, e)
        values = {p.name: p.default for p in spec.params if p.name in customglsl.FLOAT_SLOTS + customglsl.VECTOR_SLOTS}
        set_param_values(obj, {**values, **dict(fn.defaults)})
        return {"FINISHED"}


class _PresetOptions:
    """What a preset replaces: the options of both Load Preset operators, in their redo panel."""

    use_camera: BoolProperty(name="Camera", default=True,
                             description="Use the preset's camera (off: keep the scene's, if it has one)")
    use_world: BoolProperty(name="World", default=True,
                            description="Use the preset's world colour and strength (off: keep the scene's)")
    use_render: BoolProperty(name="Render Settings", default=True,
                             description="Use the preset's resolution, samples, shadows, ambient occlusion and fog "
                                         "(off: keep the scene's)")

    @classmethod
    def poll(cls, context):
        return _editable_scene(context)

    def draw(self, context):
        col = self.layout.column(heading="Use the Preset's")
        col.prop(self, "use_camera")
        col.prop(self, "use_world")
        col.prop(self, "use_render")


def _load_preset(op, context, filepath):
    from ..core import preset
    from .build import build_scene

    def load():
        # (validated in full before anything is created; `//` is the .blend's folder, a bare name a preset's)
        model = preset.load(bpy.path.abspath(str(filepath)) if str(filepath).startswith("//") else filepath)
        build_scene(model, context.scene, camera=op.use_camera, world=op.use_world, render=op.use_render)
        return model

    def loaded(model):
        took = [w for w, on in (("camera", op.use_camera), ("world", op.use_world),
                                ("render settings", op.use_render)) if on]
        op.report({"INFO"}, f"Loaded preset '{model.name}': {model.node_count} nodes, {len(model.lights)} lights"
                            + (f"; the preset's {', '.join(took)}" if took else
                               "; the scene's camera, world and render settings kept"))
        return {"FINISHED"}
    return _attempt(op, load, loaded)


class SDF_OT_load_preset(_PresetOptions, bpy.types.Operator, ImportHelper):
    """Load an SDF preset (JSON) into the scene as empties, with its lights, and (unless kept) its
    camera, world and render settings"""
    bl_idname = "sdf.load_preset"
    bl_label = "Load SDF Preset"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".json"
    filter_glob: file_filter_property("*.json")
    filepath: file_path_property("The preset to load")

    def execute(self, context):
        return _load_preset(self, context, self.filepath)


class SDF_OT_save_preset(_NeedsScene, bpy.types.Operator, ExportHelper):
    """Save the scene's SDF nodes, camera, lights and world as a preset (JSON)"""
    bl_idname = "sdf.save_preset"
    bl_label = "Save SDF Preset"
    filename_ext = ".json"
    filter_glob: file_filter_property("*.json")
    filepath: file_path_property("Where to write the preset")

    def execute(self, context):
        import dataclasses

        from ..core import preset
        from .animation import read_animation
        from .extract import read_scene

        def save():
            model = read_scene(context.scene)      # (no camera: the default one, not the viewport's view)
            tracks, notes = read_animation(context.scene, model)
            model = dataclasses.replace(model, animation=tracks)
            preset.save(model, bpy.path.abspath(self.filepath))
            return model, notes

        def saved(result):
            model, notes = result
            keyed = f", {len(model.animation)} animated channels" if model.animation else ""
            self.report({"INFO"}, f"Saved {model.node_count} nodes{keyed} to {self.filepath}")
            if notes:
                self.report({"WARNING"}, "Not all of the animation fits a preset: " + "; ".join(notes))
            return {"FINISHED"}
        return _attempt(self, save, saved)


def _report_frame(op, stats):
    op.report({"INFO"}, f"SDF preview {stats.width}x{stats.height} ({stats.method}): "
                        f"{stats.frame_ms:.0f} ms, {stats.steps_per_pixel:.1f} evaluations/px")
    return {"FINISHED"}


def _render_now(op, scene):
    """Background mode: render at once on this thread and report the frame."""
    from . import preview
    return _attempt(op, lambda: preview.render_now(scene), lambda stats: _report_frame(op, stats))


class SDF_OT_preview_toggle(_NeedsScene, bpy.types.Operator):
    """Turn the live SDF preview on or off; it is shown in an Image Editor as "SDF Preview\""""
    bl_idname = "sdf.preview_toggle"
    bl_label = "Toggle SDF Preview"

    def execute(self, context):
        from . import preview
        scene = context.scene
        if bpy.app.background:
            # no interface and no running timers: render now, at the scene's resolution
            on = not preview.is_live()
            preview.set_background_live(on)
            return _render_now(self, scene) if on else {"FINISHED"}
        if preview.is_live():
            preview.stop_live(wait=False)         # a frame in flight finishes on the GL thread alone
            return {"FINISHED"}
        w, h = preview.preview_size(scene)
        preview.preview_image(w, h)
        preview.show_in_image_editor(context)
        preview.start_live()
        return {"FINISHED"}


class SDF_OT_viewport_preview_toggle(_NeedsScene, bpy.types.Operator):
    """Draw the SDF preview in this 3D viewport, from its own view (each viewport has its own
    toggle; off by default), interleaved with meshes and overlays by depth"""
    bl_idname = "sdf.viewport_preview_toggle"
    bl_label = "SDF Preview in This Viewport"

    def execute(self, context):
        from . import viewport
        space = getattr(context, "space_data", None)
        if bpy.app.background:
            self.report({"ERROR"}, "the 3D viewport preview draws in Blender's interface; in background mode "
                                   "use the preview image (sdf.preview_toggle) or the command line")
            return {"CANCELLED"}
        if space is None or space.type != "VIEW_3D":
            self.report({"ERROR"}, "run it from a 3D viewport (its SDF tab or header): it draws in that viewport")
            return {"CANCELLED"}
        if viewport.is_on(space):
            viewport.turn_off(space)
        else:
            viewport.turn_on(space)
        for area in context.screen.areas if context.screen else ():
            if area.type == "VIEW_3D":
                area.tag_redraw()
        return {"FINISHED"}


class SDF_OT_preview_refresh(_NeedsScene, GLTask, bpy.types.Operator):
    """Render the SDF preview again now"""
    bl_idname = "sdf.preview_refresh"
    bl_label = "Refresh SDF Preview"

    def execute(self, context):
        from . import preview
        scene = context.scene
        if bpy.app.background:
            return _render_now(self, scene)
        if preview.is_live():
            preview.live.edit(None)
            preview.live.tick()
            return {"FINISHED"}
        return _attempt(self, lambda: preview.refresh_task(scene), lambda task: self.wait_modal(context, task))

    def finished(self, context, task):
        from . import preview
        if task.error is not None:
            preview.set_error(context.scene, str(task.error))
            return _cancel(self, task.error)
        preview.set_error(context.scene, "")
        preview.show_frame(task.result)
        return _report_frame(self, task.result.stats)


FORMATS = {"OPEN_EXR": ".exr", "PNG": ".png"}


class SDF_OT_export_render(_NeedsScene, GLTask, bpy.types.Operator, ExportHelper):
    """Render the SDF scene with the preview's settings and write EXR (R G B A Z steps) or PNG; with
    Compare, also the ground truth, a FLIP error map and a metrics JSON beside it"""
    bl_idname = "sdf.export_render"
    bl_label = "Export SDF Render"
    filename_ext = ".exr"
    filter_glob: file_filter_property("*.exr;*.png")
    filepath: file_path_property("Where to write the render")
    file_format: EnumProperty(
        name="File Format", default="OPEN_EXR", description="What to write; the file name's extension follows",
        items=[("OPEN_EXR", "OpenEXR", "Linear half-float R G B A, with Z and the steps per pixel"),
               ("PNG", "PNG", "8-bit sRGB RGBA, as the preview looks")])
    checked_format: StringProperty(default="OPEN_EXR", options={"HIDDEN", "SKIP_SAVE"})
    compare: BoolProperty(name="Compare with Ground Truth", default=False,
                          description="Also write the sphere-traced ground truth, a FLIP error map and metrics")

    def check(self, context):
        """The file browser's check: a typed .png or .exr chooses the format; choosing the format
        changes the extension. True when something changed (the browser redraws)."""
        path = self.filepath
        if not path:
            return False
        stem, ext = _split_ext(path)
        by_ext = {v: k for k, v in FORMATS.items()}
        changed = False
        if self.file_format != self.checked_format or ext.lower() not in by_ext:
            want = FORMATS[self.file_format]
            if ext != want:
                self.filepath = (stem if ext.lower() in by_ext else path) + want
                changed = True
        elif by_ext[ext.lower()] != self.file_format:
            self.file_format = by_ext[ext.lower()]
            changed = True
        self.checked_format = self.file_format
        return changed

    def draw(self, context):
        self.layout.prop(self, "file_format")
        self.layout.prop(self, "compare")

    def execute(self, context):
        from . import export
        if bpy.app.background:
            return _attempt(self, lambda: export.export_render(context.scene, self.filepath, compare=self.compare),
                            self._wrote)

        def started(task):
            self.report({"INFO"}, "Exporting (Esc cancels)")
            return self.wait_modal(context, task, steps=4 if self.compare else 1)
        return _attempt(self, lambda: export.export_task(context.scene, self.filepath, compare=self.compare), started)

    def finished(self, context, task):
        return _cancel(self, task.error) if task.error is not None else self._wrote(task.result)

    def _wrote(self, written):
        self.report({"INFO"}, "Wrote " + ", ".join(str(p) for p in written))
        return {"FINISHED"}


def _split_ext(path: str) -> tuple[str, str]:
    p = Path(path)
    return (path[:-len(p.suffix)], p.suffix) if p.suffix else (path, "")


def _method_choices() -> list:
    """The Render Frames dialog's methods: the panel's, then each method."""
    from .properties import METHOD_ITEMS
    return [("PANEL", "The Panel's", "The method the SDF panel uses"), *METHOD_ITEMS]


class SDF_OT_render_frames(_NeedsScene, bpy.types.Operator):
    """Render a frame range of the SDF scene, one EXR or PNG per frame (#### is the frame number) with
    each frame's stats JSON beside it; frames whose image exists are skipped unless Overwrite is on"""
    bl_idname = "sdf.render_frames"
    bl_label = "Render SDF Frames"
    filepath: StringProperty(name="Output", subtype="FILE_PATH", options=BLEND_RELATIVE,
                             default="//sdf/frame_####.exr",
                             description="Where the frames go: .exr or .png, #### is the frame number, // the "
                                         ".blend's folder")
    frames: StringProperty(name="Frames", default="",
                           description="START-END[:STEP], or frames and ranges separated by commas; empty: "
                                       "the scene's frame range and step")
    # (scripts and the farm pass `method` by name; the dialog shows the choice as a list)
    method: StringProperty(name="Method", default="", description="sphere, enhanced, relaxed, ipr or skipping; "
                                                                    "empty: the panel's", options={"SKIP_SAVE"})
    method_choice: EnumProperty(name="Method", description="How the frames trace their rays",
                                items=_method_choices(), default="PANEL")
    spp: IntProperty(name="Samples", default=0, min=0, max=16, description="1, 4 or 16; 0: the scene's")
    overwrite: BoolProperty(name="Overwrite", default=False, description="Render frames whose image exists again")

    _run = None
    _timer = None

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def draw(self, context):
        col = self.layout.column()
        col.use_property_split = True
        for prop in ("filepath", "frames", "method_choice", "spp", "overwrite"):
            col.prop(self, prop)

    def chosen_method(self) -> str:
        """The method by name (a script's), else the dialog's choice ("" for the panel's)."""
        if self.method:
            return self.method
        return "" if self.method_choice in ("", "PANEL") else self.method_choice

    def execute(self, context):
        from . import glthread, preview, render_frames
        method = self.chosen_method()

        def job():
            return render_frames.FrameRange(context.scene, self.filepath, self.frames, method, self.spp,
                                            self.overwrite)
        if bpy.app.background:
            return _attempt(self, lambda: job().run(glthread.renderer()), self._report_done)
        return _attempt(self, job, lambda j: self._start(context, render_frames.FrameRangeTask(j, preview.gl_worker())))

    def _report_done(self, seq):
        self.report({"INFO"}, seq.summary()[:1].upper() + seq.summary()[1:])
        return {"FINISHED"}

    def _start(self, context, run):
        self._run = run
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, max(1, len(run.queue)))
        self.report({"INFO"}, f"Rendering {len(run.queue)} frames (Esc stops after the frame in hand)")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        run = self._run
        if event.type == "ESC" and event.value == "PRESS":
            run.stop()
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if not run.step():
            context.window_manager.progress_update(len(run.done))
            return {"RUNNING_MODAL"}
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        if run.error is not None:
            return _cancel(self, run.summary())
        self.report({"INFO"}, run.summary())
        return {"FINISHED"}

    def cancel(self, context):
        """Blender ended the operator (a file loaded, the window closed): the frame in hand finishes on
        the GL thread, nothing more starts; the preview and the scene's frame are put back."""
        if self._run is not None:
            self._run.stop()
            self._run.end()
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
        wm.progress_end()


class SDF_OT_load_bundled_preset(_PresetOptions, bpy.types.Operator):
    """Load one of the presets that come with the add-on (the paper's scenes)"""
    bl_idname = "sdf.load_bundled_preset"
    bl_label = "Load Bundled Preset"
    bl_options = {"REGISTER", "UNDO"}

    preset: StringProperty(name="Preset", description="The bundled preset's name (presets/<name>.json)")

    def execute(self, context):
        from ..core import preset
        return _attempt(self, lambda: preset.resolve(self.preset), lambda path: _load_preset(self, context, path))


CLASSES = (SDF_OT_add_primitive, SDF_OT_move_operand, SDF_OT_custom_defaults, SDF_OT_load_preset, SDF_OT_save_preset,
           SDF_OT_preview_toggle, SDF_OT_viewport_preview_toggle, SDF_OT_preview_refresh, SDF_OT_export_render,
           SDF_OT_render_frames,
           SDF_OT_load_bundled_preset)
