"""What the commands share: the parser that makes a bad argument one line, the argument types,
the output checks, the tracer's flags and where a command's scene comes from."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..core.errors import SDFError
from ..core.fields import number_text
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


def add_field_flag(group, fd, default_text: str, both_ways: bool = False) -> None:
    """One described value (core/fields.py) as a flag: its type, choices, help, default, unit,
    range and when it applies, all from its description. A true-or-false value is `--x` (or
    `--no-x` where it is on by default); with `both_ways` (a preset's value overridden) both."""
    flag = "--" + fd.name.replace("_", "-")
    when = f" (with --{fd.applies.name.replace('_', '-')} {'/'.join(map(str, fd.applies.values))})" if fd.applies else ""
    if fd.base == "bool":
        if both_ways:
            pair = group.add_mutually_exclusive_group()
            pair.add_argument(flag, dest=fd.name, action="store_true", default=None, help=f"{fd.description}: on{when}")
            pair.add_argument("--no-" + flag[2:], dest=fd.name, action="store_false", help=f"{fd.description}: off{when}")
        elif fd.default:
            group.add_argument("--no-" + flag[2:], dest=fd.name, action="store_false", default=None,
                               help=f"turn off {fd.description}{when}")
        else:
            group.add_argument(flag, dest=fd.name, action="store_true", default=None, help=f"{fd.description}{when}")
        return
    rng = fd.range_text() if not fd.choices else ""
    unit = f" {fd.unit}" if fd.unit and not rng and fd.unit not in ("path", "color") else ""
    group.add_argument(flag, dest=fd.name, type={"int": int, "float": float, "str": str}[fd.base],
                       choices=fd.offered or None,
                       help=f"{fd.description}{when} (default {default_text}{unit}{', ' + rng if rng else ''})")


def render_flags() -> tuple:
    """The scene's render settings the command line overrides (their description says which)."""
    from ..core.scene import RenderSettings
    return tuple(fd for fd in RenderSettings.FIELDS.values() if fd.cli)


def add_trace_options(ap: argparse.ArgumentParser) -> None:
    from ..gpu.settings import TraceSettings
    ap.add_argument("--method", default=DEFAULT_METHOD, choices=methods.available(),
                    help=f"{TraceSettings.spec('method').description} (default: {DEFAULT_METHOD})")
    for fd in render_flags():
        add_field_flag(ap, fd, "from the preset", both_ways=True)
    groups = {"main": ap, "skipping": ap.add_argument_group("skipping (the paper's method)")}
    for name in cli_settings():
        fd = TraceSettings.spec(name)
        add_field_flag(groups[fd.cli], fd, number_text(fd.default))


def cli_settings() -> tuple[str, ...]:
    """The tracer settings the command line offers (their description says where)."""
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
    """The render settings the flags override, each checked by its description."""
    changes = {fd.name: fd.validate(getattr(args, fd.name), "--" + fd.name.replace("_", "-"), UsageError)
               for fd in render_flags() if getattr(args, fd.name, None) is not None}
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
