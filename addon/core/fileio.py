"""Atomic, verified file writes: a per-process temporary file beside the target, flushed to the disk,
checked, and only then renamed over the target.

Libraries do not always say when the disk is full: OpenImageIO returns success from `write_image` and
`close()` when its last flush hits ENOSPC, so a file that was "written" can be short. Every write here
therefore (1) writes a temporary whose name carries the host and process that own it, (2) `fsync`s it,
(3) checks that it is not empty and, where the caller gives one, runs a verifier that reads it back, and
only then (4) renames it over the target and `fsync`s the folder. A failure at any step leaves the
target as it was and removes the temporary, with one line that says what happened.

Temporaries are per process, so two writers sharing a folder (two farm tasks given overlapping frame
ranges) never remove each other's: a sweep removes only temporaries whose process is known to be gone.
"""
from __future__ import annotations

import contextlib
import errno
import glob
import os
import re
import secrets
import socket
import time
from pathlib import Path
from typing import Callable, Optional

from .errors import OutputError

#: a temporary of another host is taken for abandoned after this long (its process cannot be asked)
FOREIGN_STALE_S = 24 * 3600.0
#: temporaries of the old, unowned naming (`.STEM.XXXXXXXX.tmpSUFFIX`) after this long
UNOWNED_STALE_S = 60.0


def host_name() -> str:
    """This host's name as it goes into temporary and lock names (no dots or separators)."""
    name = re.sub(r"[^A-Za-z0-9_-]", "_", socket.gethostname() or "host")
    return name[:40] or "host"


def process_alive(pid: int) -> bool:
    """Whether a process with this id runs on this host."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    return True


def temporary_name(path: Path) -> str:
    """`.STEM.HOST-PID.XXXXXXXX.tmpSUFFIX`: hidden, owned by this process, unique."""
    path = Path(path)
    return f".{path.stem}.{host_name()}-{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}"


def temporary_owner(path: Path, tmp: Path) -> Optional[tuple[str, int]]:
    """(host, pid) of an owned temporary of `path`, None for an unowned (old-style) one, or raises
    ValueError where `tmp` is not a temporary of `path`."""
    path, tmp = Path(path), Path(tmp)
    stem, suffix = re.escape(path.stem), re.escape(path.suffix)
    m = re.fullmatch(rf"\.{stem}\.([A-Za-z0-9_-]+)-(\d+)\.[0-9a-f]{{8}}\.tmp{suffix}", tmp.name)
    if m:
        return m.group(1), int(m.group(2))
    if re.fullmatch(rf"\.{stem}\.[A-Za-z0-9_]{{8}}\.tmp{suffix}", tmp.name):
        return None
    raise ValueError(f"{tmp} is not a temporary of {path}")


def owner_gone(host: str | None, pid: int, age_s: float, unowned_after_s: float = UNOWNED_STALE_S) -> bool:
    """Whether what a writer left (a temporary, a frame's claim) is abandoned: its process on this
    host is gone, another host's is older than a day, an unowned one (host None) older than
    `unowned_after_s`. This process's own is never abandoned."""
    if host is None:
        return age_s > unowned_after_s
    if host == host_name():
        return pid != os.getpid() and not process_alive(pid)
    return age_s > FOREIGN_STALE_S


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove the temporaries of `path` that a killed writer left (a SIGKILL runs no `finally`): those
    of a process of this host that is gone, another host's after a day, unowned ones after a minute.
    A temporary of a live writer is left alone. Returns what it removed."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    now = time.time()
    gone = []
    for tmp in parent.glob(f".{glob.escape(path.stem)}.*.tmp{glob.escape(path.suffix)}"):
        try:
            owner = temporary_owner(path, tmp)
        except ValueError:
            continue
        try:
            age = now - tmp.stat().st_mtime
        except OSError:
            continue
        if owner_gone(*(owner or (None, 0)), age):
            with contextlib.suppress(OSError):
                tmp.unlink()
                gone.append(tmp)
    return gone


def one_line(e: BaseException) -> str:
    """An exception as one line: its strerror for an OSError, else its first line."""
    if isinstance(e, OSError) and e.strerror:
        return e.strerror
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


@contextlib.contextmanager
def quiet_stderr():
    """Send file descriptor 2 to /dev/null for the block (C libraries that print their own errors)."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _fsync_path(p: Path, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(p, flags)
    except OSError:
        if directory:
            return  # some file systems cannot open a folder; the rename stands
        raise
    try:
        os.fsync(fd)
    except OSError as e:
        if not directory or e.errno not in (errno.EINVAL, errno.EBADF, errno.ENOTSUP):
            raise
    finally:
        os.close(fd)


def atomic_write(path: Path, write: Callable[[Path], None], verify: Optional[Callable[[Path], None]] = None,
                 create: bool = True, allow_empty: bool = False) -> Path:
    """Call write(tmp), fsync tmp, check it is not empty and run verify(tmp) (which raises on a bad
    file), then rename tmp over path and fsync the folder. On any failure path is untouched and the
    temporary is gone. create=False: the temporary is not created beforehand (for writers such as
    Blender's that refuse or back up an existing file)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{path}: cannot write: the folder {parent} does not exist")
    if path.is_dir():
        raise OutputError(f"{path}: cannot write: it is a folder")
    remove_stale_temporaries(path)
    tmp_path = parent / temporary_name(path)
    if create:
        try:
            fd = os.open(tmp_path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            os.close(fd)
        except OSError as e:
            raise OutputError(f"{path}: cannot write into {parent}: {one_line(e)}") from None
    try:
        try:
            write(tmp_path)
            if not tmp_path.is_file():
                raise OutputError(f"{path}: cannot write: the writer made no file")
            _fsync_path(tmp_path)
            if tmp_path.stat().st_size == 0 and not allow_empty:
                raise OutputError(f"{path}: cannot write: the file came out empty; is the disk full? "
                                  "(nothing was written, the old file is untouched)")
            if verify is not None:
                verify(tmp_path)
        except OutputError:
            raise
        except Exception as e:  # a verifier's or a library's error: the file is not what was meant
            raise OutputError(f"{path}: cannot write: {one_line(e)}; is the disk full? "
                              "(nothing was written, the old file is untouched)") from None
        try:
            os.chmod(tmp_path, path.stat().st_mode & 0o777 if path.exists() else _default_mode())
            os.replace(tmp_path, path)
        except OSError as e:
            raise OutputError(f"{path}: cannot write: {one_line(e)}") from None
        _fsync_path(parent, directory=True)
    finally:
        with contextlib.suppress(OSError):
            if tmp_path.exists():
                tmp_path.unlink()
    return path


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _same_bytes(data: bytes) -> Callable[[Path], None]:
    def verify(tmp: Path) -> None:
        if tmp.read_bytes() != data:
            raise ValueError("the file reads back different from what was written")
    return verify


def _write_all(tmp: Path, data: bytes) -> None:
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: _write_all(tmp, data), verify=_same_bytes(data), allow_empty=not data)


def atomic_write_text(path: Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def check_folder(folder: Path, flag: str = "--out") -> Path:
    """Make `folder` (and its parents) and prove it takes files, before any work is done for it: a
    read-only disk or a missing permission is one line now, not after minutes of rendering."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / temporary_name(folder / "probe")
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OutputError(f"{flag} {folder}: cannot write there: {one_line(e)}") from None
    return folder
