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


class Clock:
    """A driven clock: the test sets `t`, the code under test calls it for the time."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class DrivenWorker:
    """A stand-in for the live preview's GL worker: one job at a time, each done `frame_time`
    seconds of the driven clock after it was submitted; `render(job)` (the test's) makes the frame
    or the exception that the worker hands back for it."""

    def __init__(self, clock, frame_time):
        self.clock, self.frame_time = clock, frame_time
        self.job, self.done_at, self.submitted = None, None, []

    @property
    def idle(self):
        return self.job is None

    def submit(self, job):
        assert self.job is None, "never more than one frame in flight"
        self.job, self.done_at = job, self.clock() + self.frame_time
        self.submitted.append((self.clock(), job))

    def poll(self):
        if self.job is None or self.clock() < self.done_at - 1e-9:
            return []
        job, self.job = self.job, None
        return [(job, self.render(job))]

    def render(self, job):
        raise NotImplementedError
