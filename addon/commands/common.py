"""What the commands share: the parser that makes a bad argument one line, the argument types,
the output checks, the tracer's flags and where a command's scene comes from."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..core.errors import SDFError
from ..gpu import methods

EXIT_USAGE = 2
DEFAULT_METHOD = methods.DEFAULT


class Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (no usage dump) and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_USAGE)


class UsageError(SDFError):
    pass


def frame_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, e.g. 960x540, got '{text[:40]}'") from None
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise argparse.ArgumentTypeError(f"size {text[:40]}{'...' if len(text) > 40 else ''} is outside "
                                         f"1x1 .. 16384x16384")
    return w, h


def yes_no(text: str) -> bool:
    v = text.strip().lower()
    if v in ("true", "yes", "1", "on"):
        return True
    if v in ("false", "no", "0", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got '{text}'")


def check_output(path: str | None, exts: tuple[str, ...], what: str, folder_made: bool = False) -> Path | None:
    """A path to write: its extension, and a writable folder (with `folder_made`, a missing folder
    is fine where it can be made: its nearest existing ancestor is checked)."""
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in exts:
        raise UsageError(f"{what} {p}: unsupported extension '{p.suffix}'; use {' or '.join(exts)}")
    parent = p.parent if str(p.parent) else Path(".")
    if folder_made:
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"{what} {p}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise UsageError(f"{what} {p}: the folder {parent} is not writable")
    if p.is_dir():
        raise UsageError(f"{what} {p}: is a folder")
    return p


def add_trace_options(ap: argparse.ArgumentParser) -> None:
    from ..gpu.settings import TraceSettings
    ap.add_argument("--method", default=DEFAULT_METHOD, choices=methods.available(),
                    help=f"{TraceSettings.spec('method').help} (default: {DEFAULT_METHOD})")
    ap.add_argument("--spp", type=int, choices=(1, 4, 16), help="samples per pixel (default: the preset's)")
    sh = ap.add_mutually_exclusive_group()
    sh.add_argument("--shadows", dest="shadows", action="store_true", default=None, help="soft shadows on")
    sh.add_argument("--no-shadows", dest="shadows", action="store_false", help="soft shadows off")
    groups = {"main": ap, "skipping": ap.add_argument_group("skipping (the paper's method)")}
    for name in cli_settings():
        spec, kind = TraceSettings.spec(name), TraceSettings.type_of(name)
        flag = "--" + name.replace("_", "-")
        default = getattr(TraceSettings(), name)
        if kind is bool and default:
            groups[spec.cli].add_argument("--no-" + flag[2:], dest=name, action="store_false", default=None,
                                          help=f"turn off {spec.help}")
        elif kind is bool:
            groups[spec.cli].add_argument(flag, dest=name, action="store_true", default=None, help=spec.help)
        else:
            unit = f" {spec.unit}" if spec.unit else ""
            num = lambda v: str(int(v)) if float(v).is_integer() and abs(v) < 1e7 else f"{v:g}"  # noqa: E731
            rng = f", {num(spec.min)} to {num(spec.max)}" if spec.min is not None and spec.max is not None else ""
            groups[spec.cli].add_argument(flag, dest=name, type=kind, choices=spec.choices or None,
                                          help=f"{spec.help} (default {default}{unit}{rng})")


def cli_settings() -> tuple[str, ...]:
    """The tracer settings the command line offers (their Spec says where)."""
    from ..gpu.settings import TraceSettings
    return tuple(n for n in TraceSettings.field_names() if TraceSettings.spec(n).cli)


def trace_settings(args, blend=None):
    """--method's defaults (or, for a .blend, its panel's settings with --method), then the flags."""
    from ..gpu.settings import method_defaults
    if blend is not None:
        from ..blender.preview import trace_settings_for
        base = trace_settings_for(blend, args.method)
    else:
        base = method_defaults(args.method)
    changes = {}
    for key in cli_settings():
        v = getattr(args, key, None)
        if v is not None:
            changes[key] = v
    return base.with_(**changes) if changes else base.validated()


def require_bpy():
    try:
        from ..blender import headless  # noqa: F401  (imports bpy)
    except ImportError as e:
        raise UsageError(f"Blender's bpy module is not importable ({e}); run `make venv`") from None


def load_scene(args):
    """The scene model at its current frame (the frame a preset starts at, a .blend's current frame)."""
    source = scene_source(args)
    return source.pose(source.current)


class Source:
    """Where frames come from: `pose(frame)` gives the scene model at a frame; `current` is the
    scene's current frame; `blend` the Blender scene, when there is one."""

    def __init__(self, pose, current: int, blend=None):
        self.pose, self.current, self.blend = pose, current, blend


def scene_source(args) -> Source:
    from ..core import animation, preset
    is_blend = str(args.preset).lower().endswith(".blend")
    if args.no_blender:
        if is_blend:
            raise UsageError(f"--preset {args.preset}: a .blend file needs Blender; drop --no-blender")
        model = preset.load(args.preset)
        return Source(lambda f: animation.pose(model, f), model.render.frame_start)
    try:
        from ..blender import headless
        from ..blender.extract import read_scene
    except ImportError as e:
        raise UsageError(f"Blender's bpy module is not importable ({e}); run `make venv`, or pass --no-blender") from None
    scene = headless.open_scene(args.preset, trust_python=getattr(args, "enable_autoexec", False))
    if args.blend:
        headless.save_blend(args.blend)
    return Source(lambda f: read_scene(scene, frame=f), int(scene.frame_current), scene if is_blend else None)


def apply_overrides(scene, args):
    changes = {}
    if args.spp is not None:
        changes["spp"] = args.spp
    if args.shadows is not None:
        changes["shadows"] = args.shadows
    return scene.with_render(**changes) if changes else scene


def make_folders(*paths) -> None:
    for path in paths:
        if path is not None and not path.parent.exists():
            try:
                path.parent.mkdir(parents=True)
            except OSError as e:
                raise UsageError(f"{path}: cannot make the folder {path.parent}: {e.strerror}") from None


def check_pages(pages, sections: str) -> None:
    """--readme's pages exist: a wrong page is one line now, not after the run. `sections`: what
    the page should hold ("bench sections")."""
    for page in pages or ():
        if not Path(page).is_file():
            raise UsageError(f"--readme {page}: no such file (give the README or a docs page with {sections})")


def out_folder(path: str) -> Path:
    """--out, a folder to make: its parent must exist."""
    out = Path(path)
    if not out.parent.is_dir():
        raise UsageError(f"--out {out}: the folder {out.parent} does not exist")
    return out
