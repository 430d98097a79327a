"""The renderer: program cache keyed by topology, data upload, pass execution, read-back, stats.

Moving an empty or changing a value re-packs and uploads the data texture; a program is
compiled only for a (pass, defines, topology) it has not seen. Large passes are drawn in
tiles so that no single draw call runs long enough to trip a GPU driver's watchdog.
"""
from __future__ import annotations

import hashlib
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..core import codegen
from ..core.camera import camera_frame, view_plane
from ..core.errors import RenderError
from ..core.flatten import DATA_WIDTH
from ..core.constants import (CONE_MARGIN, DRIVER_LOOP_CAP, PIXEL_HALF_DIAGONAL, RAY_CELLS_AFTER, ListMode, MapVariant,
                              list_defines)
from ..core.incremental import InstancedCache, NodeCounter, Regions, SceneCache
from ..core.scene import Scene
from . import methods
from .context import create_context, gl_finish, is_software, renderer_string
from .frame import Frame, FrameStats, PrepassSteps, PrimitiveEvaluations, Steps
from .passes import FrameInfo, Method, Output, Pass
from .settings import INSTANCED_FROM, INSTANCED_MAX_DEPTH, TraceSettings
from .shaders import build_source, compile_program

_PROGRAM_COMPILES = 0          # programs compiled so far in this process (the contract's counter)


def program_compiles() -> int:
    return _PROGRAM_COMPILES


def _set(prog, name: str, value) -> None:
    """Set a uniform if the program still has it (the compiler drops unused ones)."""
    try:
        u = prog[name]
    except KeyError:
        return
    if isinstance(value, np.ndarray):
        value = tuple(value.astype(np.float32).ravel(order="F")) if value.ndim == 2 else tuple(value.tolist())
    u.value = value


LISTS_UNIT = 12          # texture units of an instanced program's lists (after every pass's own inputs)
GRIDS_UNIT = LISTS_UNIT + 3   # the sampled kinds' grid atlas (core/grids.py, shaders/lib/grids.glsl)
GRIDS_UNIT = LISTS_UNIT + 3   # the sampled kinds' grid atlas (core/grids.py, shaders/lib/grids.glsl)
TILE_PIXELS = 8          # an instanced frame's tiles: about 8 x 8 pixels (two GPU warps of 8 x 4, eight llvmpipe groups)


def _pot_rows(rows: int) -> int:
    """Data textures are allocated a power of two rows high: llvmpipe builds a shader variant per
    texture state it meets, whether a size is a power of two included, and a texture that grew by a
    row (an object added) cost a first draw of 1.6 s in an instanced frame of 120 ms."""
    return 1 << max(0, int(rows - 1).bit_length())


@dataclass
class _Program:
    program: object
    vao: object
    compile_ms: float
    drawn: bool = False          # llvmpipe builds a program's code at its first draw (seconds for a large one)


class Renderer:
    """Owns one GL context and everything allocated in it. Not thread-safe: one per thread."""

    def __init__(self, ctx=None, device_index: int = 0, finish=None):
        self.ctx = ctx if ctx is not None else create_context(device_index)
        # how the renderer waits for the GPU: glFinish through ctypes, which lets go of the GIL
        # (`python -m addon micro` measures moderngl's own ctx.finish() against it)
        self._finish = finish or gl_finish
        self.device = renderer_string(self.ctx)
        # on a software rasteriser a uniform read costs several times the arithmetic it feeds, so
        # node data is read once per invocation into globals (README: where the time goes)
        self.software = is_software(self.device)
        self.preload_nodes = self.software
        # the iterations after which an instanced program's primary rays leave their tile's lists for the
        # cells' (core/constants.py; studies/grazing_horizon.py sets it out of reach to show the tile's alone)
        self.ray_cells_after = RAY_CELLS_AFTER
        self._programs: dict[tuple, _Program] = {}
        self._data_tex = None
        self._data_ubo = None
        # uniform blocks hold at most this many vec4 (64 KiB on most drivers)
        self.max_ubo_texels = int(self.ctx.info.get("GL_MAX_UNIFORM_BLOCK_SIZE", 16384)) // 16
        self._targets: dict[tuple, tuple] = {}     # (pass, size) -> (fbo, {name: texture})
        self.last_compile_ms = 0.0
        self._general_frames: set[str] = set()
        self._reshaped: set[str] = set()        # nodes seen traced as another kind (flatten._absorb_scale)
        self._last_key = None
        self._scene_cache = SceneCache()        # the last scene's code and data, updated per edit
        self._instanced_cache = InstancedCache()     # the same for instanced programs (core/instanced.py)
        self._node_counter = NodeCounter()
        self._instanced_last = False            # the last frame's layout (auto: switch with hysteresis) ...
        self._instanced_scene = None            # ... while the same scene (by name) is edited
        self._instanced_ubo = True              # an instanced program's data in the uniform block
        self.instanced_ubo_allowed = True       # (studies/micro.py measures the block against the texture)
        self._lists_tex = None
        self._grids_tex = None                   # (atlas key, texture3d)
        self._table_tex: dict[str, object] = {}
        self.last_prepared = None
        # what the renderer is compiling now ("" when nothing): a program's pass while it compiles and
        # while its first draw builds it (the interface shows "Compiling" from another thread)
        self.compiling = ""
        self.compiling_since = 0.0
        self.compile_log: list[tuple[str, float]] = []      # the last compiles: (pass, seconds), newest last

    # ---- resources -----------------------------------------------------------------

    def forget_scene(self) -> None:
        """Generate the next frame's code and data from scratch (compiled programs stay cached)."""
        self._scene_cache = SceneCache()
        self._instanced_cache.forget()
        self._last_key = None

    def uses_instanced(self, scene: Scene, settings: TraceSettings) -> bool:
        """Whether this scene is rendered by an instanced program: the setting, or with "auto" from
        INSTANCED_FROM nodes on (and back to written below three quarters of it, so that an edit at
        the edge does not compile twice)."""
        if settings.layout != "auto":
            return settings.layout == "instanced"
        n = self._node_counter.count(scene.objects)
        same = scene.name == self._instanced_scene
        # an instanced program nests a shape's code in its operator's: compile time grows exponentially
        # with the operator depth (the stress case deep_tree: 0.6 s at 3 levels, 8.4 s at 9, 109 s at
        # 12), while a written program compiles a deep tree in a fraction of a second
        shallow = self._node_counter.depth(scene.objects) <= INSTANCED_MAX_DEPTH
        self._instanced_last = shallow and n >= ((3 * INSTANCED_FROM) // 4 if (self._instanced_last and same)
                                                 else INSTANCED_FROM)
        self._instanced_scene = scene.name
        return self._instanced_last

    @staticmethod
    def tile_geometry(settings: TraceSettings, passes) -> tuple[int, float]:
        """An instanced frame's tile size (pixels; a multiple of the pre-pass's texel, so that each
        texel lies in one tile) and the margin its frustum is widened by: a pixel for the normals'
        samples, and what the pre-pass's cone around a texel reaches beyond the texel."""
        low = [p.divisor(settings) for p in passes if p.tiles and p.divisor(settings) > 1]
        f = low[0] if low else 1
        size = f * -(-TILE_PIXELS // f)
        overhang = max(0.0, f * (PIXEL_HALF_DIAGONAL * CONE_MARGIN - 0.5)) if low else 0.0
        return size, 1.5 + overhang

    def _regions_for(self, scene: Scene, settings: TraceSettings, passes, width: int, height: int):
        """The region lists an instanced frame reads (a function of its laid-out scene)."""
        from ..core import lists
        use_tiles = settings.lists in ("both", "tiles") and any(p.tiles for p in passes)
        size, margin = self.tile_geometry(settings, passes)
        tiles = lists.TileSpec(scene.camera, width, height, size, margin) if use_tiles else None

        def regions(gen):
            tmax = self._shadow_tmax(scene, gen)
            reach = lists.shadow_reach(scene, tmax, settings.shadow_hardness_max, settings.ao_distance)
            return Regions(settings.lists, tiles, reach)
        return regions

    @staticmethod
    def _shadow_tmax(scene: Scene, gen) -> float:
        """How far a shadow ray toward a sun travels: across the scene's bound (its clip end where a
        part is unbounded)."""
        bound = gen.flat.bound
        if bound is not None:
            return float(np.linalg.norm(bound[1] - bound[0])) * 1.01 + 1e-3
        return float(scene.camera.clip_end)

    def _ray_modes(self, p: Pass, settings: TraceSettings, gen) -> tuple[ListMode, ListMode]:
        """Where an instanced program's ranges come from in this pass: primary rays from the tile's
        lists where the pass's invocations each lie in one tile, else (and for shadows, occlusion) the
        cells' lists, or every member."""
        if not getattr(gen, "instanced", False):
            return ListMode.ALL, ListMode.ALL
        cells = settings.lists in ("both", "cells")
        tiles = settings.lists in ("both", "tiles") and p.tiles
        if tiles:
            ray = ListMode.TILE_THEN_CELL if cells else ListMode.TILE
        else:
            ray = ListMode.CELL if cells else ListMode.ALL
        return ray, (ListMode.CELL if cells else ListMode.ALL)

    def release(self) -> None:
        with self.ctx:
            self._release_all()
        self.ctx.release()

    def _release_all(self) -> None:
        for p in self._programs.values():
            p.vao.release()
            p.program.release()
        self._programs.clear()
        self._release_targets()
        if self._data_tex is not None:
            self._data_tex.release()
            self._data_tex = None
        if self._data_ubo is not None:
            self._data_ubo.release()
            self._data_ubo = None
        if self._lists_tex is not None:
            self._lists_tex.release()
            self._lists_tex = None
        if self._grids_tex is not None:
            self._grids_tex[1].release()
            self._grids_tex = None
        for tex in self._table_tex.values():
            tex.release()
        self._table_tex = {}

    def _release_targets(self):
        for fbo, texs in self._targets.values():
            fbo.release()
            for t in texs.values():
                t.release()
        self._targets.clear()

    def gl_object_count(self) -> int:
        """Programs, textures and framebuffers this renderer holds (for leak checks)."""
        n = 2 * len(self._programs) + (self._data_tex is not None) + (self._data_ubo is not None) + \
            (self._lists_tex is not None) + len(self._table_tex) + (self._grids_tex is not None)
        for _fbo, texs in self._targets.values():
            n += 1 + len(texs)
        return n

    def program_source(self, p: Pass, settings: TraceSettings, gen: codegen.GeneratedScene) -> str:
        """The fragment source a pass compiles for this scene and settings, after the preprocessor
        (what the program contains: features the scene does not use are not in it)."""
        from .shaders import active_source
        defines = {**self._defines(p, settings, gen), "DATA_WIDTH_LOG2": DATA_WIDTH.bit_length() - 1}
        src = build_source(p.fragment, defines,
                           virtual={"generated/map.glsl": gen.source(p.map_variants, *self._ray_modes(p, settings, gen)),
                                    **gen.virtual},
                           aliases=p.aliases(settings))
        return active_source(src, defines)

    def _defines(self, p: Pass, settings: TraceSettings, gen: codegen.GeneratedScene, spp: int = 1) -> dict:
        ray, sec = self._ray_modes(p, settings, gen)
        lists = list_defines(ray, sec) if getattr(gen, "instanced", False) else {}
        return {**gen.defines, "DATA_UBO": self.ubo_texels(gen), "COUNT_PRIMITIVES": int(settings.count_primitives),
                "PRELOAD_NODES": int(self.preload_nodes), "CULL": int(settings.cull), "CULL_TILE": methods.CULL_TILE,
                "ITER_GUARD": int(self.needs_iteration_guard(settings, gen, spp)),
                **({"RAY_CELLS_AFTER": int(self.ray_cells_after)} if ray is ListMode.TILE_THEN_CELL else {}),
                **lists, **p.defines(settings, gen.defines)}

    @staticmethod
    def needs_iteration_guard(settings: TraceSettings, gen, spp: int) -> bool:
        """Whether an invocation's loops can add up to llvmpipe's cap: always for an instanced program
        (its loops' trip counts are data); for a written one, by the steps of every loop a pass runs
        times the loop iterations of an evaluation, with room to spare."""
        if getattr(gen, "instanced", False):
            return True
        lights = int(gen.defines.get("NUM_LIGHTS", 0))
        steps = max(settings.max_steps, settings.prepass_max_steps) + 64 + 8 * settings.project_hits + 16
        per_sample = steps + lights * (settings.shadow_max_steps + 8) + 16
        return spp * per_sample * (gen.loop_iterations + 1) + 1000 > DRIVER_LOOP_CAP // 2

    def ubo_texels(self, gen: codegen.GeneratedScene) -> int:
        """Size of the uniform block for this scene's data, or 0 when it must go to a texture (always for an
        instanced program, whose data grows with the scene while its code does not)."""
        if getattr(gen, "instanced", False):
            # the largest block the driver has, while the data fit it (a fixed size: growing the scene
            # compiles nothing), and a texture from when they do not until they shrink to 3/4 of it
            # (so a scene at the edge does not compile twice); llvmpipe reads the block a quarter faster
            limit = self.max_ubo_texels if self._instanced_ubo else (3 * self.max_ubo_texels) // 4
            self._instanced_ubo = gen.texels <= limit and self.instanced_ubo_allowed
            return self.max_ubo_texels if self._instanced_ubo else 0
        n = max(64, -(-gen.texels // 64) * 64)
        return n if n <= self.max_ubo_texels else 0

    def _program(self, p: Pass, settings: TraceSettings, gen: codegen.GeneratedScene, spp: int = 1) -> _Program:
        global _PROGRAM_COMPILES
        defines = self._defines(p, settings, gen, spp)
        aliases = p.aliases(settings)
        key = (p.fragment, tuple(sorted(defines.items())), tuple(sorted(aliases.items())), p.map_variants,
               gen.topology)
        prog = self._programs.get(key)
        if prog is not None:
            return prog
        defines.setdefault("DATA_WIDTH_LOG2", DATA_WIDTH.bit_length() - 1)
        virtual = {"generated/map.glsl": gen.source(p.map_variants, *self._ray_modes(p, settings, gen)), **gen.virtual}
        vert = build_source("passes/fullscreen.vert", defines)
        frag = build_source(p.fragment, defines, virtual=virtual, aliases=aliases)
        t0 = time.perf_counter()
        self._set_compiling(p.name)
        try:
            program = compile_program(self.ctx, vert, frag)
        finally:
            self._set_compiling("")
        ms = (time.perf_counter() - t0) * 1e3
        _PROGRAM_COMPILES += 1
        prog = _Program(program, self.ctx.vertex_array(program, []), ms)
        self._programs[key] = prog
        self.last_compile_ms += ms
        return prog

    def _upload(self, data: np.ndarray, ubo_texels: int) -> None:
        if ubo_texels:
            flat = np.zeros((ubo_texels, 4), dtype=np.float32)
            n = min(ubo_texels, data.shape[0] * data.shape[1])
            flat[:n] = data.reshape(-1, 4)[:n]
            if self._data_ubo is None or self._data_ubo.size != flat.nbytes:
                if self._data_ubo is not None:
                    self._data_ubo.release()
                self._data_ubo = self.ctx.buffer(reserve=flat.nbytes)
            self._data_ubo.write(flat.tobytes())
            return
        self._data_tex, _ = self._sized_texture(self._data_tex, (DATA_WIDTH, _pot_rows(data.shape[0])), 4, "f4")
        self._data_tex.write(np.ascontiguousarray(data, dtype=np.float32).tobytes(),
                             viewport=(0, 0, DATA_WIDTH, data.shape[0]))

    def _sized_texture(self, current, size, components: int, dtype: str):
        """(`current`, False) while it has this size, else (a new nearest-filtered texture, True),
        the old one released: the scene's data and the instanced lists grow in powers of two."""
        if current is not None and current.size == size:
            return current, False
        if current is not None:
            current.release()
        tex = self.ctx.texture(size, components, dtype=dtype)
        tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        return tex, True

    def _set_compiling(self, what: str) -> None:
        if what and not self.compiling:
            self.compiling_since = time.perf_counter()
        elif not what and self.compiling:
            self.compile_log = (self.compile_log + [(self.compiling, time.perf_counter() - self.compiling_since)])[-32:]
        self.compiling = what

    def _upload_grids(self, atlas) -> None:
        """The scene's grid atlas as a linear-filtered R32F 3D texture, uploaded when its grids change."""
        if atlas is None or (self._grids_tex is not None and self._grids_tex[0] == atlas.key):
            return
        if self._grids_tex is not None:
            self._grids_tex[1].release()
        tex = self.ctx.texture3d(atlas.size, 1, atlas.texels().tobytes(), dtype="f4")
        tex.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        tex.repeat_x = tex.repeat_y = tex.repeat_z = False
        self._grids_tex = (atlas.key, tex)

    def _upload_lists(self, lists: np.ndarray, changed: bool = True, rows_written=()) -> None:
        """An instanced program's member and region lists: an int32 texture, DATA_WIDTH per row (all
        of it when `changed`, else the rows an update wrote)."""
        self._lists_tex, new = self._sized_texture(self._lists_tex, (DATA_WIDTH, _pot_rows(lists.shape[0])), 1, "i4")
        if changed or new:
            self._lists_tex.write(np.ascontiguousarray(lists, dtype=np.int32).tobytes(),
                                  viewport=(0, 0, DATA_WIDTH, lists.shape[0]))
            return
        for r0, r1 in rows_written:
            self._lists_tex.write(np.ascontiguousarray(lists[r0:r1], dtype=np.int32).tobytes(),
                                  viewport=(0, r0, DATA_WIDTH, r1 - r0))

    def _upload_tables(self, tables: dict[str, np.ndarray], changed: bool = True, rows_written=None) -> None:
        """The region lists' tables (first, count, lex, tightness per region and slot): float textures
        (whole when `changed`, else the rows an update wrote)."""
        for name, arr in tables.items():
            rows = _pot_rows(arr.shape[0])
            tex = self._table_tex.get(name)
            if tex is None or tex.size != (DATA_WIDTH, rows):
                if tex is not None:
                    tex.release()
                tex = self._table_tex[name] = self.ctx.texture((DATA_WIDTH, rows), 4, dtype="f4")
                tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
                changed = True
            if changed:
                tex.write(np.ascontiguousarray(arr, dtype=np.float32).tobytes(), viewport=(0, 0, DATA_WIDTH, arr.shape[0]))
            elif rows_written and name in rows_written:
                r0, r1 = rows_written[name]
                tex.write(np.ascontiguousarray(arr[r0:r1], dtype=np.float32).tobytes(),
                          viewport=(0, r0, DATA_WIDTH, r1 - r0))

    def _target(self, p: Pass, size: tuple[int, int]):
        key = (p.name, tuple(o.name for o in p.outputs), size)
        if key not in self._targets:
            # frames of another size are not coming back soon: keep the cache small
            stale = [k for k in self._targets if k[0] == p.name and k[2] != size]
            for k in stale:
                fbo, texs = self._targets.pop(k)
                fbo.release()
                for t in texs.values():
                    t.release()
            texs = {o.name: self.ctx.texture(size, o.components, dtype=o.dtype) for o in p.outputs}
            for t in texs.values():
                t.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
            fbo = self.ctx.framebuffer(color_attachments=list(texs.values()))
            self._targets[key] = (fbo, texs)
        return self._targets[key]

    # ---- rendering -----------------------------------------------------------------

    def render(self, scene: Scene, settings: TraceSettings | None = None,
               size: tuple[int, int] | None = None, method: Method | None = None,
               inputs: dict[str, np.ndarray] | None = None, sample_center=(0.5, 0.5), filter_side=None,
               reuse_passes: bool = False) -> Frame:
        """Render a frame. `inputs` are the external textures a method needs ((H, W, C) float
        arrays, bottom row first), such as the oracle's ground-truth t. `sample_center` places each
        sample in its cell of the pixel's grid and `filter_side` says how many samples per axis the
        checker's filter shares the pixel between (progressive refinement: one sample per pass, at
        the grid's positions in turn); with `reuse_passes` the passes before the full one are not run
        again when the last frame had the same scene, settings and size (their targets hold them)."""
        # several renderers (contexts) may live in one thread: make this one current
        with self.ctx:
            return self._render(scene, settings, size, method, inputs, sample_center, filter_side, reuse_passes)

    #: llvmpipe refuses a texture of more than 1 GiB (Mesa's LP_MAX_TEXTURE_SIZE), and then reports
    #: only an incomplete framebuffer
    SOFTWARE_TEXTURE_BYTES = 1 << 30
    #: the widest render target a frame uses: RGBA float32
    TARGET_TEXEL_BYTES = 16

    def check_frame_size(self, size) -> None:
        """A frame the driver can hold, said before any work: its texture and viewport limits, and on
        llvmpipe its 1 GiB per texture."""
        width, height = (int(v) for v in size)
        if width < 1 or height < 1:
            raise RenderError(f"frame size {width}x{height} is empty")
        info = self.ctx.info
        tex = int(info.get("GL_MAX_TEXTURE_SIZE", 16384))
        vw, vh = info.get("GL_MAX_VIEWPORT_DIMS", (tex, tex))
        limit = min(tex, int(vw)), min(tex, int(vh))
        if width > limit[0] or height > limit[1]:
            raise RenderError(f"frame size {width}x{height} is larger than this driver's {limit[0]}x{limit[1]}; "
                              f"render smaller (--size, or the resolution percentage)")
        if self.software and width * height * self.TARGET_TEXEL_BYTES > self.SOFTWARE_TEXTURE_BYTES:
            side = int((self.SOFTWARE_TEXTURE_BYTES / self.TARGET_TEXEL_BYTES) ** 0.5)
            raise RenderError(f"frame size {width}x{height} needs render targets of "
                              f"{width * height * self.TARGET_TEXEL_BYTES / (1 << 30):.1f} GiB; the software "
                              f"renderer holds 1 GiB per target (about {side}x{side}): render smaller (--size)")

    def resolved(self, settings: TraceSettings) -> TraceSettings:
        """The settings with what "auto" leaves to the device decided (the frame's stats say which)."""
        if settings.shadow_prepass == "auto":
            # on llvmpipe the pre-pass's shadow rays cost more than the full pass's steps they save in 5
            # of the 6 scenes measured (the paper's four at 960x540, two small ones: docs/benchmark.md);
            # a GPU reads a light's record from cache for far less than a step
            settings = replace(settings, shadow_prepass="off" if self.software else "on")
        return settings

    def _render(self, scene, settings, size, method, inputs, sample_center=(0.5, 0.5), filter_side=None,
                reuse_passes=False) -> Frame:
        settings = self.resolved((settings or TraceSettings()).validated())
        method = method or methods.get(settings.method, settings)
        missing = [n for n in method.external_inputs if n not in (inputs or {})]
        if missing:
            raise RenderError(f"method {method.name} needs the inputs {', '.join(missing)}")
        passes = [p for p in method.passes if p.enabled(settings)]
        width, height = size or scene.render.size
        self.check_frame_size((width, height))
        prep = method.prepare
        if self.uses_instanced(scene, settings):
            # lists take the place of culling and bounds in an instanced program
            settings = replace(settings, cull=False, bounds=False)
            passes = [p for p in method.passes if p.enabled(settings)]
            prepared = self._instanced_cache.prepare(scene, (lambda sc, g: prep(sc, g, settings)) if prep else None,
                                                     self._regions_for(scene, settings, passes, width, height),
                                                     reshaped=frozenset(self._reshaped))
        else:
            prepared = self._scene_cache.prepare(scene, settings.bounds, frozenset(self._general_frames),
                                                 (lambda sc, g: prep(sc, g, settings)) if prep else None,
                                                 cull=settings.cull, reshaped=frozenset(self._reshaped))
        gen, data = prepared.gen, prepared.data
        if prepared.rebuilt:
            # a sphere seen scaled unevenly stays an ellipsoid: scaled evenly again it compiles nothing
            self._reshaped |= {fn.node.name for fn in gen.flat.nodes if fn.spec.name != fn.node.kind}
        if prepared.rebuilt and not getattr(gen, "instanced", False):
            # a node seen rotated or scaled keeps a full frame from now on: editing it compiles once
            self._general_frames |= {fn.node.name for fn in gen.flat.nodes
                                     if fn.spec.has_space and not fn.translation_only}
        self.last_prepared = prepared

        self.last_compile_ms = 0.0
        compiles_before = _PROGRAM_COMPILES
        try:
            programs = [self._program(p, settings, gen, scene.render.spp) for p in passes]
        except Exception:
            self.forget_scene()       # the next frame generates its code afresh, not from this one
            raise
        compile_ms = self.last_compile_ms

        common = self._common_uniforms(scene, settings, gen, width, height)
        common["uSampleCenter"] = tuple(float(v) for v in sample_center)
        common["uFilterSide"] = float(filter_side or common["uSppSide"])
        # the passes before the full one depend on the data, settings and size, not on where samples lie
        key = (hashlib.sha1(data.tobytes()).hexdigest(), repr(settings), (width, height), gen.topology, method.name)
        reuse = reuse_passes and key == self._last_key and not inputs
        self._last_key = key
        info = FrameInfo(width, height, view_plane(scene.camera, width, height), gen.defines)
        self._finish(self.ctx)
        t0 = time.perf_counter()
        ubo_texels = self.ubo_texels(gen)
        self._upload(data, ubo_texels)
        self._upload_grids(gen.flat.atlas)
        if prepared.lists is not None:
            self._upload_lists(prepared.lists, prepared.lists_changed, prepared.lists_dirty)
            self._upload_tables(prepared.tables, prepared.lists_changed, prepared.tables_dirty)
            common.update(prepared.region_uniforms)
        externals = {}
        try:
            for name, arr in (inputs or {}).items():
                a = np.ascontiguousarray(arr, dtype=np.float32)
                a = a[..., None] if a.ndim == 2 else a
                externals[name] = self.ctx.texture((a.shape[1], a.shape[0]), a.shape[2], a.tobytes(), dtype="f4")
            textures: dict[str, object] = dict(externals)
            pass_ms: dict[str, float] = {}
            for p, prog in zip(passes, programs):
                tp = time.perf_counter()
                if reuse and p.name != method.final:
                    textures.update(self._target(p, (-(-width // p.divisor(settings)),
                                                     -(-height // p.divisor(settings))))[1])
                    pass_ms[p.name] = 0.0
                    continue
                self._execute(p, prog, settings, common, textures, width, height, info)
                self._finish(self.ctx)
                pass_ms[p.name] = (time.perf_counter() - tp) * 1e3
            frame_ms = (time.perf_counter() - t0) * 1e3
            return self._read_frame(scene, settings, method, passes, textures, width, height, frame_ms, pass_ms,
                                    compile_ms, _PROGRAM_COMPILES - compiles_before, gen)
        finally:
            for t in externals.values():
                t.release()

    def _common_uniforms(self, scene: Scene, s: TraceSettings, gen, width: int, height: int) -> dict:
        cam = scene.camera
        vp = view_plane(cam, width, height)
        w = scene.world
        shadow_tmax = self._shadow_tmax(scene, gen)
        return {
            "uCamToWorld": camera_frame(cam).astype(np.float32),
            "uViewplane": vp.as_uniform(),
            "uFrameSize": (float(width), float(height)),
            "uOrtho": int(vp.ortho),
            "uClip": (float(cam.clip_start), float(cam.clip_end)),
            "uWorldColor": tuple(float(c) * w.strength for c in w.color),
            "uFogDensity": float(scene.render.fog_density),
            "uShadowMaxSteps": int(s.shadow_max_steps),
            "uShadowTMax": shadow_tmax,
            "uShadowHardnessMax": float(s.shadow_hardness_max),
            "uAODistance": float(s.ao_distance),
            "uSppSide": math.isqrt(scene.render.spp),
            "uZero": 0,
        }

    def _execute(self, p: Pass, prog: _Program, s: TraceSettings, common: dict, textures: dict,
                 width: int, height: int, info: FrameInfo | None = None) -> None:
        div = p.divisor(s)
        size = (-(-width // div), -(-height // div))
        fbo, outs = self._target(p, size)
        program = prog.program
        for k, v in {**common, **(p.uniforms(s, info) if info is not None else {})}.items():
            _set(program, k, v)
        if "SceneData" in program:
            program["SceneData"].binding = 0
            self._data_ubo.bind_to_uniform_block(0)
        else:
            self._data_tex.use(location=0)
            _set(program, "uData", 0)
        if "uLists" in program:
            self._lists_tex.use(location=LISTS_UNIT)
            _set(program, "uLists", LISTS_UNIT)
        if "uGrids" in program:
            self._grids_tex[1].use(location=GRIDS_UNIT)
            _set(program, "uGrids", GRIDS_UNIT)
        for unit, name in ((LISTS_UNIT + 1, "uTileTable"), (LISTS_UNIT + 2, "uCellTable")):
            if name in program:
                self._table_tex[name].use(location=unit)
                _set(program, name, unit)
        for unit, (name, uniform) in enumerate(p.input_bindings(s), start=1):
            textures[name].use(location=unit)
            _set(program, uniform, unit)
        fbo.use()
        tile = s.tile_size
        tiles = [(x, y, min(tile, size[0] - x), min(tile, size[1] - y))
                 for y in range(0, size[1], tile) for x in range(0, size[0], tile)]
        first_draw = not prog.drawn
        if first_draw:
            self._set_compiling(p.name)          # (the driver builds the program's code at its first draw)
        try:
            for i, rect in enumerate(tiles):
                self.ctx.viewport = rect
                prog.vao.render(mode=self.ctx.TRIANGLES, vertices=3)
                if len(tiles) > 1 or first_draw:
                    self._finish(self.ctx)
        finally:
            if first_draw:
                prog.drawn = True
                self._set_compiling("")
        textures.update(outs)

    def evaluate(self, scene: Scene, points: np.ndarray, variant: str = "map",
                 inflation: dict[int, float] | None = None, settings: TraceSettings | None = None) -> np.ndarray:
        """The generated GLSL field at (N, 3) points: (N,) distances, or (N, 4) d+rgb for mapMat. With
        `settings`, in the program layout they choose (written by default) and its lists."""
        with self.ctx:
            return self._evaluate(scene, points, variant, inflation, settings or TraceSettings(layout="written"))

    def _evaluate(self, scene, points, variant, inflation, settings) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        n = len(pts)
        width = min(n, 1024)
        rows = -(-n // width)
        buf = np.zeros((rows * width, 4), dtype=np.float32)
        buf[:n, :3] = pts
        probe = Pass(name="probe", fragment="passes/probe.frag", inputs=("points",),
                     outputs=(Output("value", 4),), map_variants=codegen.MAP_VARIANTS)
        settings = settings.validated()
        if self.uses_instanced(scene, settings):
            settings = replace(settings, cull=False, bounds=False)
            prepared = self._instanced_cache.prepare(scene, (lambda sc, g: inflation) if inflation else None,
                                                     self._regions_for(scene, settings, [probe], 1, 1))
            gen = prepared.gen
            self._upload(prepared.data, self.ubo_texels(gen))
            self._upload_grids(gen.flat.atlas)
            self._upload_lists(prepared.lists, True)
            self._upload_tables(prepared.tables, True)
            region_uniforms = prepared.region_uniforms
        else:
            gen = codegen.generate(scene)
            self._upload(gen.pack(scene, inflation), self.ubo_texels(gen))
            self._upload_grids(gen.flat.atlas)
            region_uniforms = {}
        prog = self._program(probe, settings, gen)   # (the probe evaluates the bounded map())
        points_tex = self.ctx.texture((width, rows), 4, buf.tobytes(), dtype="f4")
        try:
            textures = {"points": points_tex}
            common = {"uVariant": int(MapVariant.of(variant)), "uZero": 0, **region_uniforms}
            self._execute(probe, prog, settings, common, textures, width, rows)
            out = self._read(textures["value"]).reshape(-1, 4)[:n]
        finally:
            points_tex.release()
        return out if MapVariant.of(variant) is MapVariant.MAP_MAT else out[:, 0].copy()

    @staticmethod
    def _read(tex) -> np.ndarray:
        w, h = tex.size
        dtype = np.uint32 if tex.dtype == "u4" else np.float32
        return np.frombuffer(tex.read(), dtype=dtype).reshape(h, w, tex.components).copy()

    def _read_frame(self, scene, s, method, passes, textures, width, height, frame_ms, pass_ms, compile_ms,
                    compiles, gen) -> Frame:
        color = self._read(textures["color"])
        aux = self._read(textures["aux"])
        counts = self._read(textures["counts"])
        low: dict[str, np.ndarray] = {}
        for p in passes:
            if p.name == method.final:
                continue
            for o in p.outputs:
                arr = self._read(textures[o.name])
                low[o.name] = arr
        # what the passes before the full one counted (a disabled level of the pyramid wrote nothing)
        counted = {"primary": 0.0, "shadow": 0.0, "primitives": 0.0}
        for c in method.counters:
            if c.texture in low:
                counted[c.counts] += float(low[c.texture][..., c.channel].astype(np.float64).sum())
        prepass_steps = counted["primary"] + counted["shadow"]
        prepass_prims = counted["primitives"]
        primary = float(aux[..., 1].astype(np.float64).sum())
        shadow = float(aux[..., 2].astype(np.float64).sum())
        total = prepass_steps + primary + shadow
        pixels = width * height
        rgba = color
        prep = self.last_prepared
        stats = FrameStats(
            method=method.name, width=width, height=height, spp=scene.render.spp, frame_ms=round(frame_ms, 3),
            steps=Steps(prepass_steps, primary, shadow, total),
            prepass_steps=PrepassSteps(counted["primary"], counted["shadow"]),
            steps_per_pixel=total / pixels, program_compiles=_PROGRAM_COMPILES, device=self.device,
            compiles_this_frame=compiles, compile_ms=round(compile_ms, 3),
            pass_ms={k: round(v, 3) for k, v in pass_ms.items()},
            step_limit_samples=int(aux[..., 3].sum()), untraced_samples=int(counts[..., 1].sum()),
            untraced_fraction=float(counts[..., 1].sum()) / (pixels * scene.render.spp), bounds=bool(s.bounds),
            nan_pixels=int(np.count_nonzero(~np.isfinite(rgba).all(axis=-1))), node_count=len(gen.flat.nodes),
            topology=gen.topology, settings=s, shadows=bool(gen.defines["SHADOWS"]),
            # the CPU work before any GL call: code and data brought up to date (core/incremental.py)
            prepare_ms=round(prep.ms, 3) if prep else 0.0, prepare_cpu_ms=round(prep.cpu_ms, 3) if prep else 0.0,
            code_generated=bool(prep.rebuilt) if prep else True,
            nodes_repacked=int(prep.repacked) if prep else len(gen.flat.nodes))
        if s.count_primitives:
            full = float(counts[..., 0].astype(np.float64).sum())
            stats.primitive_evaluations = PrimitiveEvaluations(prepass_prims, full, prepass_prims + full,
                                                               (prepass_prims + full) / pixels)
        capped = counts[..., 2] > 0.5
        stats.capped_pixels = int(np.count_nonzero(capped))
        stats.capped_texels = int(sum(np.count_nonzero(low[c.texture][..., 3] > 0.5) for c in method.counters
                                      if c.counts == "primary" and c.texture in low and c.texture == "prepass_steps"))
        if getattr(gen, "instanced", False):
            stats.layout = "instanced"
            stats.shapes = len(gen.shape_set.defs)
            stats.lists = {name: {"build_ms": round(reg.build_ms, 3), "entries": int(len(reg.entries)),
                                  "slots": int(reg.slots), "pairs": int(reg.pairs)}
                           for name, reg in (("tiles", prep.tiles), ("cells", prep.cells)) if reg is not None}
        return Frame(rgba=rgba, depth=aux[..., 0].copy(), steps=aux[..., 1].copy(),
                     shadow_steps=aux[..., 2].copy(), step_limit=aux[..., 3].copy(), stats=stats, low=low,
                     primitive_counts=counts[..., 0].copy() if s.count_primitives else None, capped=capped)
