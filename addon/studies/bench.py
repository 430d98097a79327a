"""The benchmark: run time against error for every method, side by side in one run.

For each scene, samples-per-pixel and shadow setting the ground truth (`sphere` at a
tight threshold) is rendered first; every configuration is then rendered on the same
frame, timed as the median of several runs after a warm-up (compile time excluded and
reported apart), and compared with the ground truth (PSNR, SSIM, FLIP, missed-surface
pixels). Step counts are the machine-independent cost; times are the device's.
"""
from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..core import preset
from ..core.constants import FAR
from ..core.errors import SDFError
from ..core.fileio import atomic_write_bytes, atomic_write_text
from ..core.preset import PAPER_SCENES
from ..eval import metrics
from ..gpu import methods
from ..gpu.renderer import Renderer, program_compiles
from ..gpu.settings import TraceSettings, ground_truth, method_defaults
from . import gpu_model


@dataclass(frozen=True)
class Config:
    """One benchmarked configuration: a label, the method and its settings."""
    label: str
    settings: TraceSettings
    group: str = "method"          # method (everywhere), variant and ablation (first spp), sweep (first spp
                                   # and shadow setting)
    note: str = ""

    @property
    def method(self) -> str:
        return self.settings.method


def method_config(name: str) -> Config:
    if methods.entry(name).role is methods.Role.GROUND_TRUTH:
        return Config(name, ground_truth(), note="ground truth")
    return Config(name, method_defaults(name))


FIXED_LABEL = "fixed cost"


def fixed_cost_config() -> Config:
    """The frame with the trace cut to one step and shading as usual: every ray starts at the ground
    truth's hit (the oracle with no margin) and takes one evaluation. What a frame costs whatever
    the tracer: the floor under every speed-up (Amdahl's)."""
    return Config(FIXED_LABEL, method_defaults("oracle").with_(oracle_margin=0.0, max_steps=1), "fixed",
                  "the trace cut to one step, shading as usual")


def ablation_configs() -> list[Config]:
    """The paper's Table 2: its method with both parts, without scaling, without early termination."""
    paper = method_defaults("skipping").with_(head_start="paper", full_trace="sphere")
    return [
        Config("ET & SC", paper, "ablation", "the paper's method: early termination and scaling"),
        Config("W/O SC", paper.with_(scaling=False), "ablation", "without SDF scaling"),
        Config("W/O ET", paper.with_(early_termination=False), "ablation", "without early termination"),
    ]


@dataclass
class Progress:
    total: int
    stream: object = field(default_factory=lambda: sys.stderr)
    done: int = 0
    start: float = field(default_factory=time.perf_counter)

    def step(self, what: str) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        width = 28
        fill = int(width * self.done / max(self.total, 1))
        line = f"\r[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} {what[:48]:48s} ETA {eta:5.0f}s"
        if getattr(self.stream, "isatty", lambda: False)():
            self.stream.write(line)
        else:
            self.stream.write(line.strip("\r") + "\n")
        self.stream.flush()

    def close(self):
        if getattr(self.stream, "isatty", lambda: False)():
            self.stream.write("\n")


def oracle_inputs(scene, ref) -> dict:
    """The oracle's input: the ground truth's t along each pixel's centre ray (FAR where it missed)."""
    from ..core.camera import pixel_rays
    h, w = ref.depth.shape
    ys, xs = np.mgrid[0:h, 0:w]
    _ro, _rd, _tmin, zscale = pixel_rays(scene.camera, w, h, np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], -1))
    t = np.where(ref.hit, ref.depth / zscale.reshape(h, w), FAR)
    return {"oracle_t": np.stack([t, np.zeros_like(t)], axis=-1).astype(np.float32)}


def timed_renders(renderer: Renderer, scene, jobs: list[tuple[TraceSettings, dict | None]], size, repeats: int,
                  warmup: int, inputs_for=None) -> list:
    """Warm frames of several settings of one scene, timed side by side: each is first rendered
    once, untimed, at the full size (after a compile on a small frame the first full-size run of
    every method that samples a texture took up to 3x the next one: llvmpipe builds its shader
    variants for the texture state it meets), then `warmup` more runs of each, then `repeats`
    rounds in which every setting renders once in turn, and each gets the fastest of its rounds
    (on a shared CPU the fastest run is the least disturbed: another process's burst made one
    round of a frame 1.8x its others, which a median of three still takes when it hits two).
    Timing in rounds keeps a slow drift of the machine (another process, a clock change) out of
    the ratios between methods: timed one after the other, a baseline measured in a slow minute
    made every method of its frame look up to 40 % faster. `inputs_for(i, firsts)` gives job i's
    inputs from the first frames of the jobs before it (the oracle's come from sphere's). The
    frames returned are each job's last, with `frame_ms` the fastest, `frame_ms_runs` the rounds
    and `compile_ms` the first run's."""
    if repeats < 1:
        raise SDFError(f"repeats: {repeats}; give 1 or more timed runs")
    jobs = list(jobs)
    compile_ms, compiles = [], []
    firsts = []
    for i, (settings, inputs) in enumerate(jobs):
        if inputs_for is not None:
            inputs = inputs_for(i, firsts) or inputs
            jobs[i] = (settings, inputs)
        c0 = program_compiles()
        firsts.append(renderer.render(scene, settings, size=size, inputs=inputs))
        compile_ms.append(firsts[-1].stats.compile_ms)
        compiles.append(program_compiles() - c0)
    for _ in range(warmup):
        for settings, inputs in jobs:
            renderer.render(scene, settings, size=size, inputs=inputs)
    times = [[] for _ in jobs]
    frames = [None] * len(jobs)
    for _ in range(repeats):
        for i, (settings, inputs) in enumerate(jobs):
            frames[i] = renderer.render(scene, settings, size=size, inputs=inputs)
            times[i].append(frames[i].stats.frame_ms)
    for i, (settings, inputs) in enumerate(jobs):
        frame = frames[i]
        frame.stats.frame_ms_runs = times[i]
        frame.stats.frame_ms = min(times[i])
        frame.stats.compile_ms = compile_ms[i]
        # one more render of the instrumented build (not timed): primitive evaluations per pixel
        c0 = program_compiles()
        counted = renderer.render(scene, settings.with_(count_primitives=True), size=size, inputs=inputs)
        frame.stats.primitive_evaluations = counted.stats.primitive_evaluations
        frame.stats.gpu_model = gpu_model.frame_model(counted)
        frame.stats.compiles = compiles[i] + program_compiles() - c0
    return frames


def reference_problem(ref) -> str:
    """Why a reference frame cannot be compared with ("" when it can): rays its loops stopped at the
    iteration budget (short of llvmpipe's loop cap) or at the step limit without converging."""
    st = ref.stats
    if st.capped_pixels or st.capped_texels:
        return f"the reference stopped {st.capped_pixels + st.capped_texels} pixels at the iteration budget"
    if st.step_limit_samples:
        return f"{st.step_limit_samples} of the reference's samples reached the step limit"
    return ""


def _row(scene_name, scene, cfg: Config, frame, ref, spp, shadows, converged_rgba=None) -> dict:
    px = frame.width * frame.height
    st = frame.stats
    invalid = reference_problem(ref)
    m = metrics.compare_frames(ref, frame)
    if invalid:          # a wrong reference makes every figure beside it wrong: not compared
        m = {k: (float("nan") if isinstance(v, float) else None) for k, v in m.items()}
        m["psnr"] = float("nan")
    evaluations = st.steps.total
    conv = {}
    if converged_rgba is not None:
        from ..eval.converged import against
        c = against(converged_rgba, frame.rgba)
        conv = {"psnr_converged": None if math.isinf(c["psnr"]) else c["psnr"], "ssim_converged": c["ssim"],
                "flip_converged": c["flip"]}
    return {**conv,
        "scene": scene_name, "scene_title": scene.name, "label": cfg.label, "group": cfg.group,
        "method": cfg.method, "note": cfg.note, "width": frame.width, "height": frame.height, "spp": spp,
        "shadows": shadows, "frame_ms": st.frame_ms, "frame_ms_runs": st.frame_ms_runs or [],
        "compile_ms": st.compile_ms, "device": st.device, "program_compiles": st.program_compiles,
        "steps": asdict(st.steps), "prepass_steps": asdict(st.prepass_steps),
        "steps_per_pixel": st.steps_per_pixel,
        "ms_per_million_evaluations": st.frame_ms / (evaluations / 1e6) if evaluations > 0 else None,
        "primary_per_pixel": st.steps.primary / px, "shadow_per_pixel": st.steps.shadow / px,
        "prepass_per_pixel": st.steps.prepass / px,
        "valid": not invalid, "invalid_reason": invalid,
        "psnr": None if (math.isinf(m["psnr"]) or math.isnan(m["psnr"])) else m["psnr"],
        "psnr_infinite": math.isinf(m["psnr"]),
        "ssim": m["ssim"], "flip": m["flip"], "missed_pixels": m["missed_pixels"],
        "missed_fraction": m["missed_fraction"], "depth_max_rel": m["depth_max_rel"],
        "step_limit_samples": st.step_limit_samples, "nan_pixels": st.nan_pixels,
        "primitive_per_pixel": st.primitive_evaluations.per_pixel if st.primitive_evaluations else None,
        "untraced_fraction": st.untraced_fraction, "bounds": st.bounds,
        # what a GPU pays: per pixel, the evaluations and steps of each warp's slowest lane (studies/gpu_model.py)
        "gpu_warp_evaluations_per_pixel": st.gpu_model["evaluations"]["warp_8x4"] if st.gpu_model else None,
        "gpu_warp_steps_per_pixel": st.gpu_model["steps"]["warp_8x4"] if st.gpu_model else None,
        "llvmpipe_group_evaluations_per_pixel": st.gpu_model["evaluations"]["llvmpipe_4x2"] if st.gpu_model else None,
        "capped_pixels": st.capped_pixels + st.capped_texels, "layout": st.layout,
        # what the frame ran with: the configuration's settings with what "auto" left to the device decided
        "settings": (st.settings if st.settings is not None else cfg.settings).to_dict(),
    }


def scene_key(name: str) -> str:
    """A preset name as it stands, a preset path as its file's stem: the name of its rows and plots."""
    return Path(name).stem if ("/" in name or name.endswith(".json")) else name


def row_key(r: dict) -> tuple:
    return (r["scene"], r["spp"], r["shadows"], r["label"], r["width"], r["height"])


def run(configs: list[Config], scenes=PAPER_SCENES, size=(960, 540), spps=(1,), shadow_modes=(False, True),
        repeats: int = 3, warmup: int = 1, renderer: Renderer | None = None,
        on_frame: Callable | None = None, progress: Progress | None = None,
        on_row: Callable[[list[dict]], None] | None = None, done: list[dict] | None = None,
        fixed: bool = True, converged_cache=None) -> list[dict]:
    """Rows of results; `on_frame(scene, config, frame, ref, spp, shadows)` sees every frame and
    `on_row(rows)` every new row (to write them as they come). Rows in `done` (an interrupted
    run's) are kept and their configurations not rendered again. Sweep configurations run at the
    first spp and shadow setting only; with `fixed`, each frame also gets its fixed-cost row. With a
    `converged_cache` (eval/converged.py) every row is also measured against the converged image of
    its frame, and the error it adds over sphere tracing at the same sample count."""
    renderer = renderer or Renderer()
    rows = list(done or [])
    have = {row_key(r) for r in rows}
    for scene_name in scenes:
        base = preset.load(scene_name)
        key = scene_key(scene_name)
        for spp in spps:
            for shadows in shadow_modes:
                scene = base.with_render(spp=spp, shadows=shadows)
                gt_cfg = method_config("sphere")
                todo = [cfg for cfg in [gt_cfg, *configs, *([fixed_cost_config()] if fixed else [])]
                        if _runs_at(cfg, spp, shadows, spps, shadow_modes)
                        and (key, spp, shadows, cfg.label, size[0], size[1]) not in have
                        and (cfg.label != "sphere" or cfg is gt_cfg)]
                if not todo:
                    continue
                cfgs = [gt_cfg] + [c for c in todo if c is not gt_cfg]

                def inputs_for(i, firsts, cfgs=cfgs, scene=scene):
                    # the oracle starts from the ground truth's depth: sphere's first frame, job 0
                    external = methods.get(cfgs[i].method, cfgs[i].settings).external_inputs
                    return oracle_inputs(scene, firsts[0]) if external else None
                timed = timed_renders(renderer, scene, [(c.settings, None) for c in cfgs], size, repeats, warmup,
                                      inputs_for=inputs_for)
                ref = timed[0]
                conv = converged_cache.rgba(renderer, scene, size, key) if converged_cache is not None else None
                frames = {"sphere": ref}
                for cfg, frame in zip(cfgs, timed):
                    if cfg not in todo:
                        continue                 # the ground truth of rows already measured: the reference only
                    rows.append(_row(key, base, cfg, frame, ref, spp, shadows, conv))
                    add_converged_deltas(rows)
                    frames[cfg.label] = frame
                    twin = cfg.label.replace(":bounds=true", "") if cfg.label.endswith(":bounds=true") else None
                    if twin in frames:       # the same method without bounding volumes: the same image?
                        a, b2 = metrics.display(frames[twin].rgba), metrics.display(frame.rgba)
                        p = metrics.psnr(a, b2)
                        rows[-1]["psnr_vs_bounded"] = None if math.isinf(p) else p
                    if on_frame:
                        on_frame(key, cfg, frame, ref, spp, shadows)
                    if on_row:
                        on_row(rows)
                    if progress:
                        progress.step(f"{key} spp{spp} {'sh' if shadows else 'no-sh'} {cfg.label}")
    return rows


def add_converged_deltas(rows: list[dict]) -> None:
    """The error each row adds over sphere tracing at the same sample count, both measured against the
    converged image: dB of PSNR lost (`added_psnr_db`) and the relative rise of FLIP (`added_flip`)."""
    spheres = {(r["scene"], r["spp"], r["shadows"], r["width"], r["height"]): r for r in rows if r["label"] == "sphere"}
    for r in rows:
        g = spheres.get((r["scene"], r["spp"], r["shadows"], r["width"], r["height"]))
        if g is None or r.get("psnr_converged") is None or g.get("psnr_converged") is None:
            continue
        r["added_psnr_db"] = g["psnr_converged"] - r["psnr_converged"]
        r["added_flip"] = (r["flip_converged"] - g["flip_converged"]) / max(g["flip_converged"], 1e-12)


def _runs_at(cfg: Config, spp, shadows, spps, shadow_modes) -> bool:
    if cfg.group in ("variant", "ablation") and spp != spps[0]:
        return False
    if cfg.group == "sweep" and (spp != spps[0] or shadows != shadow_modes[0]):
        return False
    return True


def count_frames(configs, scenes, spps, shadow_modes, fixed: bool = True) -> int:
    n = sum(1 for c in configs if c.label != "sphere" and c.group == "method") + 1 + int(fixed)
    first_spp = sum(1 for c in configs if c.group in ("variant", "ablation"))
    sweeps = sum(1 for c in configs if c.group == "sweep")
    return len(scenes) * (n * len(spps) * len(shadow_modes) + first_spp * len(shadow_modes) + sweeps)


def save_json(rows: list[dict], path: Path, meta: dict) -> None:
    atomic_write_text(Path(path), json.dumps({"meta": meta, "rows": rows}, indent=1, default=_json_default) + "\n")


def load_json(path: Path) -> tuple[list[dict], dict]:
    """The rows and meta of an earlier run's results.json (for `bench --tables-from`)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SDFError(f"--tables-from {path}: no such file (give the results.json of a `bench` run)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SDFError(f"--tables-from {path}: not a readable results.json ({e})") from None
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list) or not data["rows"] \
            or not isinstance(data.get("meta"), dict) or "command" not in data["meta"]:
        raise SDFError(f"--tables-from {path}: expected the results.json of a `bench` run "
                         f"(an object with 'meta' and a non-empty 'rows' list)")
    meta = dict(data["meta"])
    meta.setdefault("repeats", 0)
    meta.setdefault("warmup", 0)
    rows = data["rows"]
    if meta.get("compile_run") != "full size" and meta["warmup"] == 0:
        # runs made while the programs compiled on a small frame: the first timed run of a
        # texture-sampling method carried a second JIT compile; the fastest run is the clean one
        for r in rows:
            if r.get("frame_ms_runs"):
                r["frame_ms"] = min(r["frame_ms_runs"])
        meta["timing"] = (f"the faster of {meta['repeats']} runs after a compile on a small frame (the first "
                          f"full-size run of a texture-sampling method also builds llvmpipe's shader variants)")
    if meta.get("rounds") and meta.get("statistic") != "fastest":
        # timed in rounds but reported as their median: the fastest round is the least disturbed
        for r in rows:
            runs = r.get("frame_ms_runs")
            if runs:
                fastest = min(runs)
                if r.get("ms_per_million_evaluations"):
                    r["ms_per_million_evaluations"] *= fastest / r["frame_ms"]
                r["frame_ms"] = fastest
        meta["statistic"] = "fastest"
    return rows, meta


def timing_note(meta: dict) -> str:
    """How a run's frame times were taken, for the tables' headers."""
    if meta.get("timing"):
        note = meta["timing"]
    elif meta.get("rounds"):
        note = (f"the fastest of {meta['repeats']} rounds in which every method of a frame renders once in turn, "
                f"after each one's compiling run" + (f" and {meta['warmup']} more warm-up runs" if meta["warmup"] else ""))
    else:
        note = (f"the median of {meta['repeats']} runs after the compiling run"
                + (f" and {meta['warmup']} more warm-up runs" if meta["warmup"] else ""))
    if meta.get("resumed"):
        note += " (a resumed run: some rows were timed in an earlier process)"
    return note


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o).__name__)


def parse_config(spec: str) -> Config:
    """'skipping' or 'skipping:head_start=paper,lowres_factor=8': a method and setting overrides."""
    from ..core.errors import SDFError
    name, _, overrides = spec.partition(":")
    cfg = method_config(name)
    if not overrides:
        return cfg
    names = [n for n in TraceSettings.field_names() if n != "method"]
    changes = {}
    for item in overrides.split(","):
        key, eq, raw = item.partition("=")
        key = key.strip()
        if not eq or key not in names:
            raise SDFError(f"--methods {spec}: '{item}' is not SETTING=VALUE with a known setting "
                           f"(settings: {', '.join(names)})")
        try:
            changes[key] = TraceSettings.parse(key, raw)
        except ValueError:
            raise SDFError(f"--methods {spec}: {key} must be a {TraceSettings.type_of(key).__name__}, "
                           f"got '{raw}'") from None
    return Config(spec, cfg.settings.with_(**changes), "variant")


def sweep_configs() -> list[Config]:
    """Parameter sweeps: skipping's scale factor and epsilon (paper mode) and low-res factor,
    enhanced's omega, auto-relaxation's b."""
    skipping = method_defaults("skipping")
    paper = skipping.with_(head_start="paper")
    out = [Config(f"skipping:lowres_factor={f}", skipping.with_(lowres_factor=f), "sweep") for f in (2, 8)]
    out += [Config(f"skipping:head_start=paper,scale_factor={s}", paper.with_(scale_factor=s), "sweep")
            for s in (1.0, 1.02, 1.1)]
    out += [Config(f"skipping:head_start=paper,early_eps={e}", paper.with_(early_eps=e), "sweep")
            for e in (0.01, 0.2)]
    out += [Config(f"enhanced:omega={w}", method_defaults("enhanced").with_(omega=w), "sweep") for w in (1.2, 1.8)]
    out += [Config(f"relaxed:relax_b={b}", method_defaults("relaxed").with_(relax_b=b), "sweep") for b in (0.1, 0.6)]
    return out


class FigureCollector:
    """Keeps, per scene, the step-count image and FLIP map of each method (spp 1, no shadows).

    With a `store` folder each frame's images are also saved there (`NAME.npz`, per scene, size and
    method), so that a resumed run draws its figures from every row's images, the earlier
    process's included, not only from the frames it rendered itself."""

    def __init__(self, spp: int = 1, shadows: bool = False, store: Path | None = None, size=None):
        self.spp, self.shadows = spp, shadows
        self.store, self.size = (Path(store) if store is not None else None), size
        self.steps: dict[str, dict] = {}
        self.flips: dict[str, dict] = {}

    def _file(self, scene_name: str, label: str) -> Path:
        safe = "".join(c if c.isalnum() or c in "-_=" else "_" for c in label)
        w, h = self.size or (0, 0)
        return self.store / f"{scene_name}_{w}x{h}_{safe}.npz"

    def __call__(self, scene_name, cfg: Config, frame, ref, spp, shadows):
        if spp != self.spp or shadows != self.shadows or cfg.group in ("sweep", "fixed"):
            return
        steps = frame.steps / max(spp, 1)
        self.steps.setdefault(scene_name, {})[cfg.label] = steps
        flip = None
        if cfg.label != "sphere":
            a, b = metrics.display(ref.rgba), metrics.display(frame.rgba)
            img = metrics.flip_error_image(np.ascontiguousarray(a[::-1]), np.ascontiguousarray(b[::-1]))
            flip = (img, metrics.flip(a, b))
            self.flips.setdefault(scene_name, {})[cfg.label] = flip
        if self.store is not None:
            import io
            self.store.mkdir(parents=True, exist_ok=True)
            buf = io.BytesIO()
            extra = {"flip_image": flip[0], "flip": np.float64(flip[1])} if flip is not None else {}
            np.savez_compressed(buf, scene=scene_name, label=cfg.label, steps=steps, **extra)
            atomic_write_bytes(self._file(scene_name, cfg.label), buf.getvalue())

    def load_earlier(self, rows: list[dict]) -> None:
        """The images of `rows` (an earlier process's) from the store, where they were saved."""
        if self.store is None:
            return
        for r in rows:
            if r.get("spp") != self.spp or bool(r.get("shadows")) != self.shadows or r.get("group") in ("sweep", "fixed"):
                continue
            f = self._file(r["scene"], r["label"])
            if r["label"] in self.steps.get(r["scene"], {}) or not f.is_file():
                continue
            try:
                with np.load(f) as z:
                    self.steps.setdefault(r["scene"], {})[r["label"]] = z["steps"]
                    if "flip_image" in z:
                        self.flips.setdefault(r["scene"], {})[r["label"]] = (z["flip_image"], float(z["flip"]))
            except (OSError, ValueError, KeyError):
                continue                     # a damaged image file: that figure goes without it

    def write(self, out: Path, rows: list[dict] | None = None) -> list[Path]:
        """The figures, in the order the rows have them (every row's where `rows` is given)."""
        from . import plots
        if rows:
            self.load_earlier(rows)
            order = {}
            for r in rows:
                order.setdefault(r["scene"], []).append(r["label"])
            for d in (self.steps, self.flips):
                for scene, images in d.items():
                    rank = {lab: i for i, lab in enumerate(order.get(scene, []))}
                    d[scene] = dict(sorted(images.items(), key=lambda kv: rank.get(kv[0], len(rank))))
        written = []
        for scene, images in self.steps.items():
            p = out / f"steps_{scene}.png"
            plots.heat_maps(images, p, f"{scene}: primary-ray SDF evaluations per pixel")
            written.append(p)
        for scene, maps in self.flips.items():
            p = out / f"flip_{scene}.png"
            plots.flip_maps(maps, p, f"{scene}: FLIP error against sphere tracing")
            written.append(p)
        return written
