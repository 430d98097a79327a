"""The command line: python -m addon {render,compare,mesh,preview,demo,bench,profile,micro,latency,stress,gallery} ...

A registry: each command is a module with `add_parser(sub)` and `run(args) -> int`; those that
ship are addon/commands/, the studies' are addon/studies/commands/. Every user error is one line
on stderr and exit code 2; outputs are written to a temporary file and renamed, so a failure
never leaves a half-written file.
"""
from __future__ import annotations

import importlib
import sys

from .commands.common import EXIT_USAGE, Parser
from .core.errors import SceneError, SDFError

# in the order `--help` lists them
COMMANDS = ("commands.render", "commands.compare", "commands.mesh", "commands.preview", "studies.commands.demo",
            "studies.commands.bench", "studies.commands.profile", "studies.commands.micro",
            "studies.commands.latency", "studies.commands.stress", "studies.commands.gallery")


def build_parser() -> Parser:
    ap = Parser(prog="python -m addon", description="Fast SDF Preview: render, compare, benchmark, stress.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in COMMANDS:
        module = importlib.import_module(f".{name}", __package__)
        module.add_parser(sub).set_defaults(func=module.run)
    return ap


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
