"""Helpers shared by test modules (fixtures live in conftest.py)."""
import contextlib
import io


def run_main(*argv):
    """`python -m addon ARGV` in this process: (exit code, stdout, stderr)."""
    from addon.__main__ import main
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as e:
            code = e.code
    return code, out.getvalue(), err.getvalue()
