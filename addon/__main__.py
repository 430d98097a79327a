"""The command line: python -m addon {render,compare,mesh,preview} ..., and the studies' commands
(python -m addon bench ..., python -m addon filtering ...; `--help` lists them apart).

A registry: each command is a module with `add_parser(sub)` and `run(args) -> int`; those that
ship are addon/commands/, the studies' are addon/studies/commands/ (a study's command is its
module's name with `-` for `_`: studies/commands/bake_bench.py is `bake-bench`). Every user error
is one line on stderr and exit code 2; outputs are written to a temporary file and renamed, so a
failure never leaves a half-written file.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .commands.common import EXIT_USAGE, Parser
from .core.errors import SceneError, SDFError

# in the order `--help` lists them: what ships, then the studies (run from the source tree only)
SHIPPED = ("commands.render", "commands.compare", "commands.mesh", "commands.preview")
STUDIES = tuple(f"studies.commands.{name}" for name in (
    "demo", "bench", "profile", "micro", "latency", "stress", "gallery", "bake_bench", "frames_bench", "filtering",
    "shadow_budget", "small_scenes", "instanced_choices", "list_costs", "grazing_horizon", "warp_rates",
    "scale_ratio", "sample_assets"))
COMMANDS = SHIPPED + STUDIES


class _Unlisted:
    """`sub` as a study's module sees it: its parser is made as a shipped command's is, but its help
    line is kept for the studies' own list below the commands (argparse lists one group of them)."""

    def __init__(self, sub):
        self.sub, self.helps = sub, {}

    def add_parser(self, name, **kwargs):
        self.helps[name] = kwargs.pop("help", "")
        return self.sub.add_parser(name, **kwargs)


def build_parser() -> Parser:
    ap = Parser(prog="python -m addon", description="Fast SDF Preview: render, compare, mesh, preview.",
                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser,
                            title="commands")
    studies = _Unlisted(sub)
    for name in COMMANDS:
        module = importlib.import_module(f".{name}", __package__)
        module.add_parser(studies if name in STUDIES else sub).set_defaults(func=module.run)
    ap.epilog = _listing("studies (benchmarks and measurements, run from the source tree; not in the extension)",
                         studies.helps)
    return ap


def _listing(title: str, helps: dict[str, str]) -> str:
    """`title:` and a line per command with its help, wrapped to the terminal as argparse wraps its own."""
    import shutil
    import textwrap
    indent = 2 + max(map(len, helps)) + 2
    width = max(shutil.get_terminal_size().columns - 2, indent + 20)
    return f"{title}:\n" + "\n".join(
        textwrap.fill(help, width, initial_indent=f"  {name:<{indent - 2}}", subsequent_indent=" " * indent)
        for name, help in helps.items())


class Terminated(BaseException):
    """SIGTERM (a farm's cancel, `kill`): unwinds like Ctrl+C so that every `finally` runs and no
    temporary or frame claim is left behind."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    args.argv = [str(a) for a in (sys.argv[1:] if argv is None else argv)]
    import signal
    import threading
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    else:
        previous = None
    try:
        return args.func(args)
    except Terminated:
        sys.stderr.write("terminated\n")
        return 143
    except SDFError as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if isinstance(e, SceneError) and getattr(args, "preset", None):
            msg = f"{args.preset}: {msg}"            # which scene's object
        sys.stderr.write(f"error: {msg}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _unregister_blender() -> None:
    """A clean end of the process where a command went through Blender (blender.shutdown)."""
    blender = sys.modules.get(f"{__package__}.blender")
    if blender is not None:
        blender.shutdown()


if __name__ == "__main__":
    try:
        code = main()
    finally:
        _unregister_blender()
    sys.exit(code)
